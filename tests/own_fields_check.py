"""examples/own_fields.py's particle-level helpers against independent answers (run by
tests/own_fields_test.sh): usage: own_fields_check.py SOURCE_DIR DEM_OUT_DIR WORK_DIR

- contacts(): the touching pairs of random disks against a brute-force search over every
  pair, in strips one, two and several cells wide (the narrow ones repeat a cell column);
- read_lammps_dump() and elastic_energy(): a granwave snapshot of the tiny case written as a
  LAMMPS dump (ids from 1, types 1-3, rows shuffled, two frames), read back, and each disk's
  elastic energy from positions and radii against granwave's own to round-off."""
import glob
import sys

import numpy as np

src, dem, work = sys.argv[1:4]
sys.path[:0] = [src + "/examples", src + "/scripts"]
from own_fields import contacts, elastic_energy, read_lammps_dump  # noqa: E402
from report import read_snapshot  # noqa: E402

ok = True


def expect(name, cond):
    global ok
    print(("ok   " if cond else "FAIL ") + name)
    ok = ok and bool(cond)


rng = np.random.default_rng(11)
for width in (1.1, 2.5, 9.0):  # 1, 2 and 7 cell columns for radii up to 0.6
    n = int(40 * width)
    x, z = rng.random(n) * width, rng.random(n) * 6.0
    r = 0.4 + 0.2 * rng.random(n)
    i, j, ov = contacts(x, z, r, width)
    bi, bj = np.triu_indices(n, 1)
    dx = x[bj] - x[bi]
    dx -= width * np.round(dx / width)
    bov = r[bi] + r[bj] - np.hypot(dx, z[bj] - z[bi])
    t = bov > 0
    expect(f"contacts in a strip {width} wide: {t.sum()} pairs, as a brute-force search",
           np.array_equal(i * n + j, bi[t] * n + bj[t]) and np.allclose(ov, bov[t], rtol=0, atol=1e-15))

pts, s = read_snapshot(glob.glob(dem + "/snapshot_*.vtp")[0])
n = len(pts)
dump = work + "/dump.lammpstrj"
with open(dump, "w") as f:
    for step in (512, 516):
        f.write(f"ITEM: TIMESTEP\n{step}\nITEM: NUMBER OF ATOMS\n{n}\nITEM: BOX BOUNDS pp ff pp\n"
                f"0 10\n{pts[:, 1].min() - 1} {pts[:, 1].max() + 1}\n-0.5 0.5\n"
                "ITEM: ATOMS id type radius x y vx vy omegaz\n")
        for k in rng.permutation(n):
            f.write("%d %d %.17g %.17g %.17g %.17g %.17g %.17g\n" % (
                s["id"][k] + 1, s["species"][k] + 1, s["radius"][k], pts[k, 0], pts[k, 1],
                s["velocity"][k, 0], s["velocity"][k, 1], s["spin"][k]))
frames = list(read_lammps_dump(dump))
expect("the dump's two frames and their timesteps", [f[0] for f in frames] == [512, 516])
by_id = np.argsort(s["id"])
e_gw = s["elastic_energy"][by_id]
expect("the snapshot has contacts", np.count_nonzero(e_gw) > n // 2)
for step, box, c in frames:
    expect(f"frame {step}: rows in id order", np.array_equal(c["id"], s["id"][by_id] + 1))
    e = elastic_energy(c["x"], c["y"], c["radius"], 4000.0, box[0][1] - box[0][0])
    rel = np.max(np.abs(e - e_gw)) / np.max(e_gw)
    expect(f"frame {step}: elastic energy per disk as granwave's to {rel:.1e} of the largest", rel < 1e-12)
try:
    with open(work + "/cut.lammpstrj", "w") as f:
        f.write(open(dump).read()[:-200])
    list(read_lammps_dump(work + "/cut.lammpstrj"))
    expect("a dump cut short is an error", False)
except ValueError as err:
    expect(f"a dump cut short is an error naming the file and line ({err})", "cut.lammpstrj:" in str(err))
sys.exit(0 if ok else 1)
