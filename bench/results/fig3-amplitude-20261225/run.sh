# fig3 driven at A = 0.2 d on the packings of seeds 1-3 that bench/results/timestep-fig3-20261224/
# drove at the letter's 0.6 d: the same packing at two amplitudes, paired by seed.
cd /work/main
R=bench/results/fig3-amplitude-20261225
echo "start $(date) rev $(git rev-parse --short HEAD)" >> $R/progress.log
for s in 1 2 3; do
  c=/tmp/fig3-a02/s$s.toml
  mkdir -p /tmp/fig3-a02
  sed -e "s/^seed = 1$/seed = $s/" -e "s/^amplitude_d = 0.6$/amplitude_d = 0.2/" cases/letter/fig3.toml > $c
  t0=$(date +%s)
  ./build/release/granwave run $c --packing /tmp/seeds-fig3/p00_s$s/dem/packing.gwp --out /tmp/fig3-a02/s$s \
    --threads 2 --no-report > $R/s$s.log 2>&1
  echo "seed $s rc=$? $(( $(date +%s) - t0 )) s $(date)" >> $R/progress.log
  mkdir -p $R/s$s
  cp /tmp/fig3-a02/s$s/fit/fit.json /tmp/fig3-a02/s$s/run.json /tmp/fig3-a02/s$s/analysis/analysis.json \
     /tmp/fig3-a02/s$s/analysis/profile_E.csv /tmp/fig3-a02/s$s/dem/dem.json $R/s$s/ 2>/dev/null
done
echo "all done $(date)" >> $R/progress.log
