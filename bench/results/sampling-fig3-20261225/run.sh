#!/usr/bin/env bash
# fig3 at dem.sample_interval 4, 8, 16 over seeds 1-4 (issue 37), the letter map stopped meanwhile.
cd /work/main
export GRANWAVE_REPORT_SCRIPT=/work/studies/scripts-c3f7fee/report.py
date
/work/studies/granwave-c3f7fee run cases/studies/sampling-fig3.toml --out /work/studies/sampling-fig3 \
  --packing-cache /work/studies/cache --jobs 2 --threads 2 --drop-fields --no-report --resume
echo "exit $? $(date)"
