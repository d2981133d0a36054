#!/usr/bin/env bash
# fig3 on its seeds 1-4 packings with granwave's engine at this revision's default step (t_col/25),
# to pair with engines-fig3's LAMMPS runs on the same packings.
cd /work/main
date
/work/studies/granwave-own run cases/studies/seeds-fig3.toml --out /work/studies/seeds-fig3-own \
  --packing-cache /work/studies/cache --jobs 1 --threads 2 --drop-fields --no-report --resume
echo "exit $? $(date)"
