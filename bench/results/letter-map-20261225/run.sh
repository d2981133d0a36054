#!/usr/bin/env bash
# The full letter-map study (issue 36) at 728c230, niced so that foreground work keeps its cores.
cd /work/main
export GRANWAVE_REPORT_SCRIPT=/work/studies/scripts-728c230/report.py
date
nice -n 15 /work/studies/granwave-728c230 run cases/studies/letter-map.toml \
  --out /work/studies/letter-map --packing-cache /work/studies/cache \
  --jobs 2 --threads 2 --drop-fields --no-report --resume
echo "exit $? $(date)"
