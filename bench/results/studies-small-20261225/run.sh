# The small studies, one after another, release build, two threads, one shared cache.
# Each study's output goes to /tmp/small-<study>; its study.json, each run's fit.json,
# run.json and analysis.json, and the log come here as each study ends.
cd /work/main
R=bench/results/studies-small-20261225
echo "start $(date) rev $(git rev-parse --short HEAD)" >> $R/progress.log
for s in amplitude-small letter-map-small jamming-small; do
  t0=$(date +%s)
  ./build/release/granwave run cases/studies/small/$s.toml --out /tmp/small-$s --packing-cache /tmp/small-cache \
    --no-report > $R/$s.log 2>&1
  rc=$?
  echo "$s rc=$rc $(( $(date +%s) - t0 )) s $(date)" >> $R/progress.log
  mkdir -p $R/$s
  cp /tmp/small-$s/study.json $R/$s/ 2>/dev/null
  for d in /tmp/small-$s/p*_s*; do
    mkdir -p $R/$s/$(basename $d)
    cp $d/fit/fit.json $d/run.json $d/analysis/analysis.json $R/$s/$(basename $d)/ 2>/dev/null
  done
done
echo "all done $(date)" >> $R/progress.log
