#!/usr/bin/env bash
# fig3 through LAMMPS on the own engine's packings (issue 38), two one-rank runs at once.
cd /work/main
date
/work/studies/granwave-8b56370 run cases/studies/engines-fig3.toml --out /work/studies/engines-fig3 \
  --packing-cache /work/studies/cache --jobs 2 --threads 2 --drop-fields --no-report --resume
echo "exit $? $(date)"
