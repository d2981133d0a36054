#!/usr/bin/env bash
# The quick case with its relaxation at t_col/25 over seeds 7-14 (issue 37), the letter map stopped.
cd /work/main
while pgrep -f granwave-ab786ae > /dev/null; do sleep 10; done
pgrep -f granwave-728c230 | xargs -r kill -STOP
date
/work/studies/granwave-16aec86 run cases/studies/relaxdt-quick.toml --out /work/studies/relaxdt-quick \
  --packing-cache /work/studies/cache-quick --jobs 2 --threads 2 --drop-fields --no-report --resume
echo "exit $? $(date)"
pgrep -f granwave-728c230 | xargs -r kill -CONT
