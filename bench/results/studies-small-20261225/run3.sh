# The small map again at A = 0.2 d (map-base.toml after the amplitude study), as run.sh.
cd /work/main
R=bench/results/studies-small-20261225
while pgrep -f "bash $R/run2.sh" > /dev/null; do sleep 10; done
echo "start $(date) rev $(git rev-parse --short HEAD)" >> $R/progress.log
s=letter-map-small
t0=$(date +%s)
rm -rf /tmp/small-$s
./build/release/granwave run cases/studies/small/$s.toml --out /tmp/small-$s --packing-cache /tmp/small-cache > $R/$s.log 2>&1
echo "$s (A = 0.2 d) rc=$? $(( $(date +%s) - t0 )) s $(date)" >> $R/progress.log
mkdir -p $R/$s/figures
cp /tmp/small-$s/study.json $R/$s/
cp /tmp/small-$s/figures/dispersion_map.png $R/$s/figures/ 2>/dev/null
for d in /tmp/small-$s/p*_s*; do
  mkdir -p $R/$s/$(basename $d)
  cp $d/fit/fit.json $d/run.json $d/analysis/analysis.json $R/$s/$(basename $d)/ 2>/dev/null
done
echo "all done $(date)" >> $R/progress.log
