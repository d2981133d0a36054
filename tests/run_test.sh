#!/usr/bin/env bash
# `granwave run` and `granwave report` end to end on a tiny case (seconds): every output file,
# the report's figures, the continuum loop returning its input c, D within 0.5 %, finished
# stages kept on a second run, a study of two cases sharing one cached packing, runs from a
# given packing (.gwp and LAMMPS data) and what run.json records of it, and bad input.
set -u
gw=$1
src=$2
source "$(dirname "$0")/check_lib.sh"
py=/usr/bin/python3
case_file=$src/tests/data/tiny_run.toml
out=$tmp/run
cache=$tmp/cache

"$gw" run "$case_file" --out "$out" --packing-cache "$cache" --threads 2 > "$tmp/run.out" 2> "$tmp/run.err"
rc=$?
check "run exits 0" test $rc -eq 0
[ $rc -eq 0 ] || tail -20 "$tmp/run.err"
for f in case.resolved.toml run.json loop.json report.html dem/fields.nc dem/dem.json dem/packing.gwp dem/final.gwp \
         analysis/profile_E.csv analysis/profile_T.csv analysis/spectrum.nc analysis/analysis.json fit/fit.json \
         continuum/fields.nc continuum/profile_E.csv continuum/analysis/profile_E.csv \
         figures/fig1_packing.png figures/fig2_energy.png figures/fig3_profiles.png figures/spectrum.png; do
  check "run wrote $f" test -s "$out/$f"
done
check "no checkpoint or frames left behind" test ! -e "$out/dem/checkpoint.bin" -a ! -e "$out/dem/frames.bin"
check "the packing went to the cache" test "$(ls "$cache"/*.gwp 2>/dev/null | wc -l)" -eq 1
check "figures are PNG images" "$py" -c "
import glob,sys
fs=glob.glob('$out/figures/*.png'); sys.exit(0 if len(fs)==4 and all(open(f,'rb').read(8)==b'\x89PNG\r\n\x1a\n' for f in fs) else 1)"
check "report.html shows every figure, the letter's values and the jackknife errors" "$py" -c "
import sys; h=open('$out/report.html').read()
need=['figures/fig1_packing.png','figures/fig2_energy.png','figures/fig3_profiles.png','figures/spectrum.png','0.025','0.01','[± ','jackknife']
sys.exit(0 if all(n in h for n in need) else 1)"
# The report's numbers follow granwave's one rule (core/format.hpp): the cases of its C++ test,
# and the primary c in report.html as with_error prints it from fit.json.
check "report.py's with_error is the C++ rule, and report.html uses it" "$py" -c "
import json, sys; sys.path.insert(0, '$src/scripts'); import report as r
cases = [((0.5400645231078186, 0.00106), '0.5401 ± 0.0011'), ((0.78001, 0.0074), '0.7800 ± 0.0074'),
         ((1.0689882, 0.0788), '1.069 ± 0.079'), ((0.0996, 0.0996), '0.10 ± 0.10'), ((-1.868, 0.25), '-1.87 ± 0.25'),
         ((12345.6, 123), '12350 ± 120'), ((5.4012e-5, 1.1e-7), '(5.401 ± 0.011)e-05'),
         ((3.2e7, 4.1e5), '(3.200 ± 0.041)e+07'), ((0.041, 0.0), '0.041'), ((0.041, float('nan')), '0.041')]
bad = [(a, r.with_error(*a), w) for a, w in cases if r.with_error(*a) != w]
j = json.load(open('$out/fit/fit.json')); p = j['E'][j['primary']['model']]
shown = r.with_error(p['c'], p['c_err']) in open('$out/report.html').read()
print(bad, shown); sys.exit(0 if not bad and shown else 1)"
check "fit.json: E and T, plane and two-wave, a converged primary with c, D and errors" "$py" -c "
import json,sys; j=json.load(open('$out/fit/fit.json'))
p=j['E'][j['primary']['model']]
ok=all(m in j[f] for f in ('E','T') for m in ('plane','two-wave')) and p['status']=='converged' and p['c']>0 and p['D']>0 and p['c_err']>0 and p['D_err']>0
sys.exit(0 if ok else 1)"
check "fit.json: the DEM profiles' fits carry their jackknife block errors" "$py" -c "
import json,sys; j=json.load(open('$out/fit/fit.json'))
b=[j[f][m]['block_errors'] for f in ('E','T') for m in ('plane','two-wave') if j[f][m]['status']=='converged']
p=j['E'][j['primary']['model']]['block_errors']
sys.exit(0 if b and p['c_err']>0 and p['D_err']>0 and p['blocks']>=3 and p['file'].endswith('analysis/profile_E_blocks.csv') else 1)"
check "the continuum loop returns its input c, D within 0.5 %" "$py" -c "
import json,sys; l=json.load(open('$out/loop.json'))
sys.exit(0 if l['ok'] and l['relative_difference_c']<5e-3 and l['relative_difference_D']<5e-3 and l['c_in']>0 else 1)"
check "the continuum ran with the fitted c, D" "$py" -c "
import json,sys; j=json.load(open('$out/fit/fit.json')); p=j['E'][j['primary']['model']]; l=json.load(open('$out/loop.json'))
sys.exit(0 if l['c_in']==p['c'] and l['D_in']==p['D'] else 1)"

# A second run keeps every finished stage (their stage.json files are not rewritten).
stamp=$(stat -c %Y.%N "$out/dem/stage.json" "$out/analysis/stage.json" "$out/fit/stage.json" "$out/continuum/stage.json" | md5sum)
sleep 1
"$gw" run "$case_file" --out "$out" --packing-cache "$cache" --no-report > /dev/null 2> "$tmp/rerun.err"
check "second run exits 0" test $? -eq 0
check "second run redoes no stage" test "$(stat -c %Y.%N "$out/dem/stage.json" "$out/analysis/stage.json" "$out/fit/stage.json" "$out/continuum/stage.json" | md5sum)" = "$stamp"
check "second run runs no DEM" bash -c "! grep -q 'running the DEM' '$tmp/rerun.err'"

# granwave report on its own rewrites the report.
rm -f "$out/report.html"
"$gw" report "$out" > /dev/null 2>&1
check "report DIR exits 0 and writes report.html" test $? -eq 0 -a -s "$out/report.html"
# The drift warning: in the run's own report and log exactly when its primary fit's c or D
# drifts beyond |t| = 3, and in the report of a copy whose fit.json says D drifts.
check "the drift warning is in the report and the log exactly when the fit says so" "$py" -c "
import json,sys; j=json.load(open('$out/fit/fit.json')); b=j[j['primary']['field']][j['primary']['model']]['block_errors']
drifts=any(abs(b[q+'_trend_t'] or 0)>3 for q in ('c','D'))
print('drift t: c %s, D %s' % (b['c_trend_t'], b['D_trend_t']))
sys.exit(0 if drifts==(' over the run&#x27;s ' in open('$out/report.html').read())==('drifts over the run' in open('$tmp/run.err').read()) else 1)"
cp -r "$out" "$tmp/drifting"
"$py" -c "
import json; f='$tmp/drifting/fit/fit.json'; j=json.load(open(f)); b=j[j['primary']['field']][j['primary']['model']]['block_errors']
b['c_trend_t']=0.5; b['D_trend_t']=-5.0; b['D_trend_per_period']=-2e-5; json.dump(j, open(f, 'w'))"
# (The run's log takes the warning from its own fits, not from fit.json: tests/test_fitting.cpp
# makes a drifting run's blocks.)
"$gw" report "$tmp/drifting" > /dev/null 2>&1
check "a drifting D is named in the report" grep -qF "fit&#x27;s D (by -2e-05 per period, t = -5.0) drifts over the run" "$tmp/drifting/report.html"
"$gw" report "$tmp" > /dev/null 2> "$tmp/rep.err"
check "report of a non-run directory exits 2" test $? -eq 2
check "its message names the directory" grep -q "is not a granwave run" "$tmp/rep.err"

# The run's log: the command line, version and machine, every stage and how the run ended.
check "granwave.log names the command, the version and the machine" bash -c "grep -q '^command: .* run .*--out $out' '$out/granwave.log' && grep -q '^granwave.log: granwave ' '$out/granwave.log' && grep -q '^machine: .* CPUs, 2 threads' '$out/granwave.log'"
# (the log is the second run's, which kept the first's stages and made its fits again)
check "and each stage, then the end" bash -c "for s in packing dem analysis continuum; do grep -q \"stage \$s: kept\" '$out/granwave.log' || exit 1; done; grep -q 'stage fit: ran' '$out/granwave.log' && tail -1 '$out/granwave.log' | grep -q 'finished: ok, continuum loop ok'"

# The profiles as numpy and pandas read a CSV with a commented header (pandas where installed).
check "numpy.genfromtxt(names=True, comments='#') reads the profile and its blocks" "$py" -c "
import numpy as np, sys
a=np.genfromtxt('$out/analysis/profile_E.csv', delimiter=',', names=True, comments='#')
b=np.genfromtxt('$out/analysis/profile_E_blocks.csv', delimiter=',', names=True, comments='#')
ok=a.dtype.names==('z','re','im','re_err','im_err') and len(a)>5 and np.all(np.diff(a['z'])>0) and np.all(a['re_err']>0)
ok=ok and b.dtype.names==('block','z','re','im') and len(b)==4*len(a)
sys.exit(0 if ok else 1)"
check "pandas.read_csv(comment='#') reads it" "$py" -c "
import sys
try:
    import pandas as pd
except ImportError:
    sys.exit(0)  # (not installed here)
d=pd.read_csv('$out/analysis/profile_E.csv', comment='#')
sys.exit(0 if list(d.columns)==['z','re','im','re_err','im_err'] and len(d)>5 else 1)"

# A study: two cases that differ only in the drive share the cached packing; one joint fit.
mkdir -p "$tmp/study"
cp "$case_file" "$tmp/study/a_30hz.toml"
sed 's/^\[drive\]/[drive]\nfrequency_hz = 40/' "$case_file" > "$tmp/study/b_40hz.toml"
"$gw" run "$tmp/study" --out "$tmp/study_out" --packing-cache "$cache" --jobs 1 > /dev/null 2> "$tmp/study.err"
rc=$?
check "study run exits 0" test $rc -eq 0
[ $rc -eq 0 ] || tail -20 "$tmp/study.err"
check "both study cases reused the cached packing" test "$(grep -c '(cached)' "$tmp/study.err")" -eq 2
check "still one packing in the cache" test "$(ls "$cache"/*.gwp | wc -l)" -eq 1
check "study.json holds a converged joint fit over both cases" "$py" -c "
import json,sys; s=json.load(open('$tmp/study_out/study.json'))
sys.exit(0 if len(s['cases'])==2 and s['joint']['status']=='converged' and s['joint']['c']>0 else 1)"
check "study.json: both joint fits carry their jackknife over the cases' blocks" "$py" -c "
import json,sys; s=json.load(open('$tmp/study_out/study.json')); a=s['joint']['block_errors']; b=s['joint_d_power'].get('block_errors')
print('joint jackknife:', a, b)
sys.exit(0 if a['blocks']>=3 and a['c_err']>0 and a['D_err']>0 and (s['joint_d_power']['status']!='converged' or (b is not None and b['D0_err']>0 and b['beta_err']>0)) else 1)"
check "the study report has the per-case figure" test -s "$tmp/study_out/figures/fig4_cases.png" -a -s "$tmp/study_out/report.html"

# A given packing (--packing): run.json records it with its ν, and its pressure and contacts
# where the file carries them (a granwave packing does; a LAMMPS data file, the cache's export
# of the same packing, does not).
"$gw" run "$case_file" --out "$tmp/given" --packing "$(ls "$cache"/*.gwp)" --no-report > /dev/null 2> "$tmp/given.err"
check "a run from a given .gwp packing exits 0" test $? -eq 0
check "its run.json: the file, ν, and the cached packing's pressure and contacts" "$py" -c "
import json,sys; g=json.load(open('$tmp/given/run.json'))['packing']; c=json.load(open('$out/run.json'))['packing']
sys.exit(0 if g['source']=='given' and g['file'].endswith('.gwp') and g['volume_fraction']==c['volume_fraction'] and g['pressure']==c['pressure'] and g['mean_contacts']==c['mean_contacts'] else 1)"
"$gw" run "$case_file" --out "$tmp/given_data" --packing "$(ls "$cache"/*.data)" --no-report > /dev/null 2> "$tmp/given_data.err"
check "a run from a given LAMMPS data file exits 0" test $? -eq 0
check "its run.json: ν, and the pressure and contacts measured, not taken as 0" "$py" -c "
import json,sys; g=json.load(open('$tmp/given_data/run.json'))['packing']; c=json.load(open('$out/run.json'))['packing']
sys.exit(0 if g['source']=='given' and g['state']=='measured under the case\'s contact law' and g['volume_fraction']>0.85 and g['mean_contacts']==c['mean_contacts'] and abs(g['pressure']/c['pressure']-1)<1e-3 else 1)"

# Bad input: exit 2 with the file named, nothing run.
"$gw" run "$tmp/none.toml" --out "$tmp/x" > /dev/null 2> "$tmp/bad.err"
check "a missing case file exits 2" test $? -eq 2
check "its message names the file" grep -q "none.toml" "$tmp/bad.err"
printf '[drive]\nperiods = 0\n' > "$tmp/bad.toml"
"$gw" run "$tmp/bad.toml" --out "$tmp/y" > /dev/null 2> "$tmp/bad2.err"
check "an out-of-range key exits 2" test $? -eq 2
check "its message names the key and the rule" grep -q "drive.periods" "$tmp/bad2.err"
check "bad input leaves no output directory" test ! -e "$tmp/y"
# Two runs that need the same packing from an empty cache: it is prepared once, the second run
# waiting for the first's preparation and then taking it from the cache.
"$gw" run "$case_file" --out "$tmp/w1" --packing-cache "$tmp/wcache" --no-report > /dev/null 2> "$tmp/w1.err" &
p1=$!
for _ in $(seq 200); do [ -s "$tmp/wcache/"*.lock ] 2> /dev/null && break; sleep 0.05; done
"$gw" run "$case_file" --out "$tmp/w2" --packing-cache "$tmp/wcache" --no-report > /dev/null 2> "$tmp/w2.err"
rc2=$?
wait $p1
rc1=$?
check "both runs exit 0" test $rc1 -eq 0 -a $rc2 -eq 0
check "the first prepared the packing" grep -q "preparing a packing" "$tmp/w1.err"
check "the second waited for it, naming the first's pid" grep -q "waiting for granwave (pid $p1)" "$tmp/w2.err"
check "and took it from the cache" grep -q "(cached)" "$tmp/w2.err"
check "the same packing, bit for bit" cmp -s "$tmp/w1/dem/packing.gwp" "$tmp/w2/dem/packing.gwp"

# A study file end to end: two amplitudes x two seeds (two packings, each prepared once), each
# point's ensemble over its seeds in study.json, with the error over packings.
cp "$case_file" "$tmp/tiny.toml"
printf '[study]\nbase = "tiny.toml"\nseeds = 2\n[sweep]\n"drive.amplitude_d" = [0.3, 0.6]\n' > "$tmp/amp.toml"
"$gw" run "$tmp/amp.toml" --out "$tmp/amp" --packing-cache "$tmp/ampcache" --jobs 1 --no-report > /dev/null 2> "$tmp/amp.err"
check "a study file runs (exit 0)" test $? -eq 0
check "its two packings prepared once each" test "$(grep -c 'preparing a packing' "$tmp/amp.err")" -eq 2
check "study.json: two points of two replicas, each with its ensemble over the seeds" "$py" -c "
import json,sys,math
st=json.load(open('$tmp/amp/study.json')); pts=st['points']
ok=len(pts)==2 and [p['parameters']['drive.amplitude_d'] for p in pts]==[0.3,0.6]
for p in pts:
    e=p['ensemble']
    ok=ok and p['replicas']==2 and e['fitted_replicas']==2 and e['c']>0 and e['c_err']>0 and e['D_err']>0
    # the ensemble is the replicas' mean, its error their scatter
    cs=[json.load(open('$tmp/amp/'+r+'/fit/fit.json'))['E']['two-wave']['c'] for r in p['runs']]
    ok=ok and abs(e['c']-sum(cs)/2)<1e-12*abs(e['c']) and abs(e['c_err']-abs(cs[0]-cs[1])/2)<1e-9*e['c_err']
print(json.dumps(pts[0]['ensemble'])); sys.exit(0 if ok else 1)"
check "each point's mean profile: its replicas' mean on the first one's heights, with its jackknife" "$py" -c "
import json,sys,csv,bisect
def rows(f):
    r=[(float(x['z']),float(x['re']),float(x['im'])) for x in csv.DictReader(l for l in open(f) if not l.startswith('#'))]
    return [a for a,_,_ in r],[complex(b,c) for _,b,c in r]
def at(zs,ps,z):  # linear between a replica's own heights (each packing's cells lie at its own)
    j=bisect.bisect_left(zs,z)
    if zs[j]==z: return ps[j]
    t=(z-zs[j-1])/(zs[j]-zs[j-1]); return (1-t)*ps[j-1]+t*ps[j]
st=json.load(open('$tmp/amp/study.json')); ok=True
for p in st['points']:
    m=p['mean_profile']; mz,mp=rows(m['file']); reps=[rows('$tmp/amp/'+r+'/analysis/profile_E.csv') for r in p['runs']]
    ok=ok and m['status']=='converged' and m['c']>0 and m['c_err']>0 and m['D_err']>0 and m['jackknife_fits']==2 and len(mz)>5
    for z,v in zip(mz,mp):
        ok=ok and abs(v-sum(at(zs,ps,z) for zs,ps in reps)/2)<=1e-12*abs(v)
print(json.dumps(st['points'][0]['mean_profile'])); sys.exit(0 if ok else 1)"

check "study.json's sweep: c, D, l, the packings' pressure and the response per amplitude against A" "$py" -c "
import json,sys
st=json.load(open('$tmp/amp/study.json')); sw=st['sweep']; pts=st['points']
ok=sw['axis']=='drive.amplitude_d' and sw['values']==[0.3,0.6] and 'dispersion_map' not in st
ok=ok and all(sw[q][i]==pts[i]['ensemble'][q] for q in ('c','D','l','pressure','contacts_per_disk') for i in range(2))
ok=ok and sw['pressure'][0]>0 and sw['response_per_amplitude_relative'][0]==1.0 and sw['drive_power_fraction'][1]>0
sys.exit(0 if ok else 1)"

# A study goes on past a run that fails: a packing given 0.5 tau to relax does not; the other
# point (the amplitude study's seed-3 packing, cached) runs, study.json names both, exit 1.
printf '[study]\nbase = "tiny.toml"\n[sweep]\n"preparation.max_relax_time" = [2000, 0.5]\n' > "$tmp/fails.toml"
"$gw" run "$tmp/fails.toml" --out "$tmp/fails" --packing-cache "$tmp/ampcache" --jobs 1 --no-report > /dev/null 2> "$tmp/fails.err"
check "a study with a failing run exits 1" test $? -eq 1
check "naming the run and why, and going on" grep -q "p01_s3\]: failed: .*relaxation did not reach.*the study goes on without it" "$tmp/fails.err"
check "study.json holds both, the failed one unfitted" "$py" -c "
import json,sys
st=json.load(open('$tmp/fails/study.json')); pts=st['points']
ok=[c['ok'] for c in st['cases']]==[True,False] and 'q_joint' in st['cases'][0] and 'q_joint' not in st['cases'][1]
ok=ok and pts[0]['ensemble']['fitted_replicas']==1 and pts[1]['ensemble']['fitted_replicas']==0 and pts[1]['ensemble']['c'] is None
sys.exit(0 if ok else 1)"

# Without --jobs a study runs as many runs at once as there are threads, one thread each.
if [ "$(nproc)" -ge 2 ]; then
  "$gw" run "$tmp/amp.toml" --out "$tmp/ampd" --packing-cache "$tmp/ampcache" --threads 2 --no-report > /dev/null 2> "$tmp/ampd.err"
  check "by default a study runs two runs at once on two threads" grep -q "2 runs at once, 1 thread each" "$tmp/ampd.err"
  check "with the one-at-a-time numbers" "$py" -c "
import json,sys
a=json.load(open('$tmp/amp/study.json')); b=json.load(open('$tmp/ampd/study.json'))
sys.exit(0 if [p['ensemble'] for p in a['points']]==[p['ensemble'] for p in b['points']] else 1)"
fi

# The same study with --jobs 4 (four granwave processes at once from an empty cache, two
# sharing each packing): its two packings, fewer than the jobs, are prepared first by the
# study itself on all the threads; every run takes its packing from the cache; the same
# numbers to the last digit.
"$gw" run "$tmp/amp.toml" --out "$tmp/amp4" --packing-cache "$tmp/amp4cache" --jobs 4 --no-report > /dev/null 2> "$tmp/amp4.err"
check "a study with --jobs 4 exits 0" test $? -eq 0
check "its two packings prepared first, once each, by the study" test "$(grep -c 'preparing a packing' "$tmp/amp4.err")" -eq 2
check "and every run took its packing from the cache" test "$(cat "$tmp"/amp4/*/granwave.log | grep -c '(cached)')" -eq 4
# Resumed when finished, a study with --jobs starts none of its runs again: their logs and
# run.json keep the record of the runs that made them (the DEM's cost among it).
cp "$tmp/amp4/p00_s3/granwave.log" "$tmp/amp4.log.before"
cp "$tmp/amp4/p00_s3/run.json" "$tmp/amp4.run.before"
"$gw" run "$tmp/amp.toml" --out "$tmp/amp4" --packing-cache "$tmp/amp4cache" --jobs 4 --no-report --resume > /dev/null 2> "$tmp/amp4r.err"
check "a finished study resumed with --jobs exits 0 and keeps its four runs" bash -c "test \"\$(grep -c 'finished before (kept)' '$tmp/amp4r.err')\" -eq 4 && ! grep -q started '$tmp/amp4r.err'"
check "and each run's log and run.json are as they were" bash -c "cmp -s '$tmp/amp4.log.before' '$tmp/amp4/p00_s3/granwave.log' && cmp -s '$tmp/amp4.run.before' '$tmp/amp4/p00_s3/run.json'"
# With as many jobs as missing packings the runs prepare them, side by side.
"$gw" run "$tmp/amp.toml" --out "$tmp/amp2" --packing-cache "$tmp/amp2cache" --jobs 2 --no-report > /dev/null 2> "$tmp/amp2.err"
check "with --jobs 2 the runs prepare the two packings, once each" bash -c "! grep -q 'preparing a packing' '$tmp/amp2.err' && test \"\$(cat '$tmp'/amp2/*/granwave.log | grep -c 'preparing a packing')\" -eq 2"
check "each run's log holds its messages once (its stderr is the log)" test "$(grep -c 'running the DEM' "$tmp/amp4/p00_s3/granwave.log")" -eq 1
check "its points and joint fit are the serial run's to the last digit" "$py" -c "
import json,sys
a=json.load(open('$tmp/amp/study.json')); b=json.load(open('$tmp/amp4/study.json'))
ok=[p['ensemble'] for p in a['points']]==[p['ensemble'] for p in b['points']] and a['joint']['c']==b['joint']['c'] and a['joint']['D']==b['joint']['D']
sys.exit(0 if ok else 1)"

# The same study as two shards at once (a job array's two tasks on one folder and cache):
# the last to finish makes study.json, the serial run's to the last digit; a shard started
# again keeps what is finished.
"$gw" run "$tmp/amp.toml" --out "$tmp/sh" --packing-cache "$tmp/shcache" --shard 0/2 --no-report > /dev/null 2> "$tmp/sh0.err" &
p0=$!
"$gw" run "$tmp/amp.toml" --out "$tmp/sh" --packing-cache "$tmp/shcache" --shard 1/2 --no-report > /dev/null 2> "$tmp/sh1.err"
r1=$?
wait $p0
r0=$?
check "two shards at once exit 0" test $r0 -eq 0 -a $r1 -eq 0
check "one of them made study.json, the serial run's points and joint fit" "$py" -c "
import json,sys
a=json.load(open('$tmp/amp/study.json')); b=json.load(open('$tmp/sh/study.json'))
sys.exit(0 if [p['ensemble'] for p in a['points']]==[p['ensemble'] for p in b['points']] and a['joint']['c']==b['joint']['c'] else 1)"
"$gw" run "$tmp/amp.toml" --out "$tmp/sh" --packing-cache "$tmp/shcache" --shard 0/2 --no-report > /dev/null 2> "$tmp/sh0b.err"
check "a shard started again keeps its finished runs" test "$(grep -c 'finished before (kept)' "$tmp/sh0b.err")" -eq 2
# The same study spread over two MPI ranks (mpiexec, as under srun): each rank its shard, each
# packing prepared once, the serial run's numbers; one case of granwave's own engine under
# mpiexec is refused (one case runs on several ranks through LAMMPS: engine.lammps tests it).
if command -v mpiexec > /dev/null; then
  mpiexec --allow-run-as-root --oversubscribe -n 2 "$gw" run "$tmp/amp.toml" --out "$tmp/mpi" \
    --packing-cache "$tmp/mpicache" --no-report > /dev/null 2> "$tmp/mpi.err"
  check "mpiexec -n 2 granwave run STUDY exits 0" test $? -eq 0
  check "each rank took its shard" grep -q "rank 1 of 2: runs 1, 1 + 2" "$tmp/mpi.err"
  check "each of its two packings prepared once" test "$(grep -c 'preparing a packing' "$tmp/mpi.err")" -eq 2
  check "its points and joint fit are the serial run's to the last digit" "$py" -c "
import json,sys
a=json.load(open('$tmp/amp/study.json')); b=json.load(open('$tmp/mpi/study.json'))
sys.exit(0 if [p['ensemble'] for p in a['points']]==[p['ensemble'] for p in b['points']] and a['joint']['c']==b['joint']['c'] else 1)"
  mpiexec --allow-run-as-root --oversubscribe -n 2 "$gw" run "$tmp/tiny.toml" --out "$tmp/mpi1" --no-report > /dev/null 2> "$tmp/mpi1.err"
  check "one case of the own engine under mpiexec exits 2" test $? -eq 2
  check "saying only the LAMMPS engine runs one case on several ranks" grep -q "one case runs on several MPI ranks only through the LAMMPS engine" "$tmp/mpi1.err"
fi

# A shard killed with SIGKILL after its first run and started again: the finished run is kept,
# the one it was in is redone, and the study completes with the serial run's numbers.
"$gw" run "$tmp/amp.toml" --out "$tmp/kill" --packing-cache "$tmp/shcache" --shard 0/1 --no-report > /dev/null 2>&1 &
kpid=$!
for _ in $(seq 1200); do [ -f "$tmp/kill/p00_s3/stage.json" ] && break; sleep 0.05; done
kill -9 $kpid 2> /dev/null
wait $kpid 2> /dev/null
check "the killed shard had finished its first run" test -f "$tmp/kill/p00_s3/stage.json"
"$gw" run "$tmp/amp.toml" --out "$tmp/kill" --packing-cache "$tmp/shcache" --shard 0/1 --no-report > /dev/null 2> "$tmp/kill2.err"
check "started again, it exits 0" test $? -eq 0
check "keeping the run it had finished" grep -q "p00_s3\]: finished before (kept)" "$tmp/kill2.err"
check "and completing the study with the serial run's numbers" "$py" -c "
import json,sys
a=json.load(open('$tmp/amp/study.json')); b=json.load(open('$tmp/kill/study.json'))
sys.exit(0 if [p['ensemble'] for p in a['points']]==[p['ensemble'] for p in b['points']] and a['joint']['c']==b['joint']['c'] else 1)"

# granwave report gathers a study whose shards are not all done: study.json of the finished
# runs, naming the others, exit 1; complete (exit 0) once the last shard is in.
"$gw" run "$tmp/amp.toml" --out "$tmp/ga" --packing-cache "$tmp/shcache" --shard 1/2 --no-report > /dev/null 2>&1
"$gw" report "$tmp/ga" > /dev/null 2> "$tmp/ga.err"
check "a half-finished study's report exits 1" test $? -eq 1
check "naming the runs not finished" grep -q "2 of 4 runs not finished (p00_s3, p01_s3)" "$tmp/ga.err"
check "its summary lists them as not finished, not failed" bash -c \
  "grep -q '^  p00_s3 .* not finished$' '$tmp/ga.err' && ! grep -q 'failed$' '$tmp/ga.err'"
check "and its study.json says so, each point with its finished replica" "$py" -c "
import json,sys
st=json.load(open('$tmp/ga/study.json'))
sys.exit(0 if st['complete'] is False and st['missing']==['p00_s3','p01_s3'] and [p['ensemble']['fitted_replicas'] for p in st['points']]==[1,1] else 1)"
check "the report is made and says it" grep -q "Gathered while 2 runs are not finished" "$tmp/ga/report.html"
"$gw" run "$tmp/amp.toml" --out "$tmp/ga" --packing-cache "$tmp/shcache" --shard 0/2 --no-report > /dev/null 2>&1
"$gw" report "$tmp/ga" > /dev/null 2> "$tmp/ga2.err"
check "gathered again when all are in: exit 0, the serial run's points" "$py" -c "
import json,sys
a=json.load(open('$tmp/amp/study.json')); b=json.load(open('$tmp/ga/study.json'))
sys.exit(0 if b['complete'] and [p['ensemble'] for p in a['points']]==[p['ensemble'] for p in b['points']] else 1)"
check_rejects "a malformed --shard" "must be I/N" "$gw" run "$tmp/amp.toml" --out "$tmp/shbad" --shard 2/2

# --drop-fields: each run's DEM fields go once its analysis is made; the study's numbers are
# the same, and a second run keeps every stage.
"$gw" run "$tmp/amp.toml" --out "$tmp/drop" --packing-cache "$tmp/shcache" --drop-fields --no-report > /dev/null 2>&1
check "a study with --drop-fields exits 0" test $? -eq 0
check "leaving no dem/fields.nc, the analysis kept" bash -c "! ls '$tmp'/drop/p*/dem/fields.nc 2> /dev/null && ls '$tmp'/drop/p*/analysis/profile_E.csv > /dev/null"
check "with the serial run's points" "$py" -c "
import json,sys
a=json.load(open('$tmp/amp/study.json')); b=json.load(open('$tmp/drop/study.json'))
sys.exit(0 if [p['ensemble'] for p in a['points']]==[p['ensemble'] for p in b['points']] else 1)"
"$gw" run "$tmp/amp.toml" --out "$tmp/drop" --packing-cache "$tmp/shcache" --drop-fields --no-report > /dev/null 2> "$tmp/drop2.err"
check "run again, it keeps every run's DEM and analysis" test "$(grep -l 'stage analysis: kept' "$tmp"/drop/p*/granwave.log | xargs grep -l 'stage dem: kept' | wc -l)" -eq 4

finish
