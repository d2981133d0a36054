# The small map and jamming studies after their case fixes (see progress.log), as run.sh.
cd /work/main
R=bench/results/studies-small-20261225
echo "start $(date) rev $(git rev-parse --short HEAD)" >> $R/progress.log
for s in letter-map-small jamming-small; do
  t0=$(date +%s)
  rm -rf /tmp/small-$s
  ./build/release/granwave run cases/studies/small/$s.toml --out /tmp/small-$s --packing-cache /tmp/small-cache \
    > $R/$s.log 2>&1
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
