#!/usr/bin/env bash
# fig3 with its relaxation at t_col/25 over seeds 1-4 (issue 37), after the sampling study;
# then the letter map goes on (it was stopped with SIGSTOP meanwhile).
cd /work/main
while pgrep -f granwave-c3f7fee > /dev/null; do sleep 20; done
export GRANWAVE_REPORT_SCRIPT=/work/studies/scripts-c3f7fee/report.py
date
/work/studies/granwave-ab786ae run cases/studies/relaxdt-fig3.toml --out /work/studies/relaxdt-fig3 \
  --packing-cache /work/studies/cache --jobs 2 --threads 2 --drop-fields --no-report --resume
echo "exit $? $(date)"
pgrep -f granwave-728c230 | xargs -r kill -CONT
