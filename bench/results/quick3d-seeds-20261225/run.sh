#!/usr/bin/env bash
cd /work/main
date
/work/studies/granwave-3d run cases/studies/quick3d-seeds.toml --out /work/studies/quick3d-seeds --packing-cache /work/studies/cache3d --jobs 1 --threads 1 --no-report --resume
echo "exit $? $(date)"
