"""Two arms of a study compared seed by seed: E's primary fit (c, D), paired relative changes
with their standard errors over the seeds, each arm's mean and scatter, and per seed the fit
errors, the drive mode's power at omega, the DEM wall time, the packing's pressure and its
relaxation steps.

  /usr/bin/python3 bench/paired_runs.py BASE_RUN OTHER_RUN SEEDS
  e.g. bench/paired_runs.py out/p00_sSEED out/p01_sSEED 1,2,3,4   (SEED is replaced)"""
import json, sys, math, os

def run(d):
    f = json.load(open(os.path.join(d, 'fit', 'fit.json')))
    prim = f['primary']['model']
    e = f['E'][prim] if prim in f['E'] else f['E']['two-wave']
    r = json.load(open(os.path.join(d, 'run.json')))
    a = json.load(open(os.path.join(d, 'analysis', 'analysis.json')))
    frac = a['fields']['E']['response']['drive']
    st = r.get('stages', {})
    return dict(c=e['c'], D=e['D'], c_err=e.get('c_err_scaled', e['c_err']), D_err=e.get('D_err_scaled', e['D_err']),
                chi2=e.get('reduced_chi2'), frac=frac,
                dem_s=st.get('dem', {}).get('wall_seconds'), prep_s=r.get('packing', {}).get('wall_seconds'),
                pressure=r.get('packing', {}).get('pressure'), relax=r.get('packing', {}).get('relaxation_steps'),
                run=r)

def mean_se(v):
    n = len(v); m = sum(v) / n
    if n < 2: return m, float('nan'), float('nan')
    sd = math.sqrt(sum((x - m) ** 2 for x in v) / (n - 1))
    return m, sd / math.sqrt(n), sd

if __name__ == '__main__':
    base, other = sys.argv[1], sys.argv[2]
    rows = []
    for s in sys.argv[3].split(','):
        b, o = run(base.replace('SEED', s)), run(other.replace('SEED', s))
        rows.append((s, b, o))
    for key in ('c', 'D'):
        rel = [100 * (o[key] / b[key] - 1) for _, b, o in rows]
        m, se, sd = mean_se(rel)
        print(f'{key}: paired change {m:+.2f} ± {se:.2f} % (t = {m / se:+.1f}); per seed ' + ', '.join(f'{x:+.2f}' for x in rel))
        mb, seb, sdb = mean_se([b[key] for _, b, _ in rows])
        mo, seo, sdo = mean_se([o[key] for _, _, o in rows])
        print(f'   base {mb:.5g} ± {seb:.2g} (sd {100 * sdb / mb:.1f} %), other {mo:.5g} ± {seo:.2g} (sd {100 * sdo / mo:.1f} %)')
    for key in ('c_err', 'D_err', 'chi2', 'frac', 'dem_s', 'pressure', 'relax'):
        vals = [(b[key], o[key]) for _, b, o in rows]
        print(key, ' '.join(f'{x}/{y}' if not isinstance(x, float) else f'{x:.4g}/{y:.4g}' for x, y in vals))
