#!/usr/bin/env bash
cd /work/main
date
/work/studies/granwave-8b56370 run cases/studies/quick3d-nu.toml --out /work/studies/quick3d-nu --packing-cache /work/studies/cache3d --jobs 1 --threads 1 --no-report --resume
echo "exit $? $(date)"
