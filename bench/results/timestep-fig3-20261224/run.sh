cd /work/main
R=bench/results/timestep-fig3-20261224
echo "start $(date)" > $R/progress.log
./build/release/granwave run cases/studies/seeds-fig3.toml --out /tmp/seeds-fig3 --packing-cache /tmp/fig3-cache --no-report > $R/seeds-run.log 2>&1
echo "seeds done rc=$? $(date)" >> $R/progress.log
cp /tmp/seeds-fig3/study.json $R/seeds-study.json
for d in /tmp/seeds-fig3/p00_s*; do mkdir -p $R/$(basename $d); cp $d/fit/fit.json $d/run.json $d/dem/dem.json $R/$(basename $d)/ 2>/dev/null; done
bench/timestep_same_packing.sh /tmp/seeds-fig3 cases/letter/fig3.toml "35 25 20" /tmp/fig3-same > $R/same-packing.md 2>> $R/progress.log
echo "same-packing done rc=$? $(date)" >> $R/progress.log
