#!/usr/bin/python3
"""Fields from your own simulation, in the file `granwave analyse` reads.

granwave's analysis and fit do not need granwave's DEM: any code's particle output, coarse-
grained on cells and averaged over time windows, can be written as a fields file and
analysed (docs/fit.md, "Fields from your own simulation"). This module is that writer, and
the coarse-graining granwave's DEM uses (docs/physics.md §5), in numpy and netCDF4 (the
Debian packages python3-numpy and python3-netcdf4):

    from own_fields import cell_means, window_mean, write_fields
    # per sample: each particle's value (e.g. its elastic energy) and position
    E_cells = cell_means(x, z, e, nx, nz, width, z_lo, z_hi)       # (nz, nx), NaN where empty
    # per window: the mean over its samples of the cells that held a particle (0 for none)
    E_window = window_mean(samples_of_this_window)
    write_fields("fields.nc", x_cells, z_cells, t0, t1, {"E": E_windows},
                 omega=..., mode=..., windows_per_period=..., discard_periods=...)

then `granwave analyse fields.nc --out DIR` and `granwave fit DIR/profile_E.csv`. For a LAMMPS
run, `read_lammps_dump` gives each frame's columns (e.g. of `dump custom ... id type radius x
y vx vy omegaz`) and `elastic_energy` each disk's elastic energy from its positions and radii
(the quantity granwave's DEM coarse-grains as E; checked against granwave's own snapshots).

Run as a program it is a worked example with a known answer: particles scattered over the
strip carry the exact plane wave of the damped wave equation
nabla^2 E - E_tt / c^2 - E_t / D = 0 (given c and D, and q from the dispersion relation) plus
noise; they are coarse-grained and written as above, so that analysing and fitting the file
must give c and D back:

    /usr/bin/python3 examples/own_fields.py --out fields.nc [--c 0.025 --D 0.01] [--seed 1]

Units are the letter's model units (docs/units.md): lengths in L (the strip's width), time in
1/omega_p, k = 2 pi mode.
"""
import argparse
import math
import os
import tempfile

import numpy as np
import netCDF4


def cell_stats(x, z, values, nx, nz, width, z_lo, z_hi):
    """Per cell, over the particles whose centre lies in it: their number, the mean of `values`
    and its variance <v^2> - <v>^2 (granwave's T of the elastic energy), the last two NaN
    where a cell holds none. x is periodic over [0, width), z spans [z_lo, z_hi) (particles
    outside, e.g. wall particles, are left out). Returns three (nz, nx) arrays."""
    x = np.asarray(x, dtype=float)
    z = np.asarray(z, dtype=float)
    v = np.asarray(values, dtype=float)
    ix = np.floor(np.mod(x, width) / width * nx).astype(np.int64)
    ix = np.minimum(ix, nx - 1)  # x == width after the modulo's round-off
    iz = np.floor((z - z_lo) / (z_hi - z_lo) * nz).astype(np.int64)
    inside = (iz >= 0) & (iz < nz)
    cell = iz[inside] * nx + ix[inside]
    counts = np.bincount(cell, minlength=nx * nz)
    sums = np.bincount(cell, weights=v[inside], minlength=nx * nz)
    squares = np.bincount(cell, weights=v[inside] ** 2, minlength=nx * nz)
    with np.errstate(invalid="ignore", divide="ignore"):
        means = np.where(counts > 0, sums / np.maximum(counts, 1), np.nan)
        variances = np.where(counts > 0, squares / np.maximum(counts, 1) - means**2, np.nan)
    return counts.reshape(nz, nx), means.reshape(nz, nx), variances.reshape(nz, nx)


def cell_means(x, z, values, nx, nz, width, z_lo, z_hi):
    """Per cell, the mean of `values` over the particles whose centre lies in it (NaN where a
    cell holds none), as cell_stats. Returns an (nz, nx) array."""
    return cell_stats(x, z, values, nx, nz, width, z_lo, z_hi)[1]


def contacts(x, z, radius, width):
    """The touching pairs of disks in a strip periodic in x over [0, width): (i, j, overlap),
    i < j, overlap = R_i + R_j - |r_i - r_j| > 0 (the nearest image across the period)."""
    x = np.mod(np.asarray(x, dtype=float), width)
    z = np.asarray(z, dtype=float)
    r = np.asarray(radius, dtype=float)
    n = len(x)
    size = 2.0 * r.max()  # cells at least one largest diameter wide: touching disks are neighbours
    ncx = max(1, int(width // size))
    cx = np.minimum((x / (width / ncx)).astype(np.int64), ncx - 1)
    cz = np.floor((z - z.min()) / size).astype(np.int64)
    ncz = int(cz.max()) + 1
    key = cz * ncx + cx
    order = np.argsort(key, kind="stable")
    cells = np.arange(ncx * ncz)
    start = np.searchsorted(key[order], cells, side="left")
    end = np.searchsorted(key[order], cells, side="right")
    found = []
    for ox in (-1, 0, 1):
        for oz in (-1, 0, 1):
            nz_ = cz + oz
            valid = (nz_ >= 0) & (nz_ < ncz)
            nb = np.where(valid, nz_ * ncx + np.mod(cx + ox, ncx), 0)
            count = np.where(valid, end[nb] - start[nb], 0)
            i = np.repeat(np.arange(n), count)
            first = np.repeat(start[nb], count)
            within = np.arange(count.sum()) - np.repeat(np.cumsum(count) - count, count)
            j = order[first + within]
            keep = i < j
            found.append(i[keep] * n + j[keep])
    ij = np.unique(np.concatenate(found))  # a narrow strip's columns can repeat: each pair once
    i, j = ij // n, ij % n
    dx = x[j] - x[i]
    dx -= width * np.round(dx / width)
    overlap = r[i] + r[j] - np.hypot(dx, z[j] - z[i])
    touch = overlap > 0
    return i[touch], j[touch], overlap[touch]


def elastic_energy(x, z, radius, kn, width):
    """Each disk's elastic energy e_i = sum_j (1/2)(1/2) kn overlap_ij^2 (docs/physics.md §5:
    half of each contact's spring to each of its disks), x, z and radius in d, kn in m g/d.
    A wall disk holds its walls' halves, as in granwave's snapshots; coarse-graining leaves
    wall disks out (granwave's fields average the mobile disks only)."""
    i, j, overlap = contacts(x, z, radius, width)
    half = 0.25 * kn * overlap**2
    e = np.zeros(len(np.asarray(x)))
    np.add.at(e, i, half)
    np.add.at(e, j, half)
    return e


def read_lammps_dump(path):
    """The frames of a LAMMPS text dump (`dump custom`), one at a time: (timestep, box, columns)
    with box the three (lo, hi) pairs and columns a dict of numpy arrays by the dump's column
    names, rows sorted by `id` where the dump has one (LAMMPS writes atoms in any order)."""
    with open(path) as f:
        lineno = 0

        def line():
            nonlocal lineno
            lineno += 1
            text = f.readline()
            if not text:
                raise ValueError(f"{path}:{lineno}: the dump ends inside a frame")
            return text

        while True:
            head = f.readline()
            lineno += 1
            if not head:
                return
            if not head.startswith("ITEM: TIMESTEP"):
                raise ValueError(f"{path}:{lineno}: expected 'ITEM: TIMESTEP', found {head.strip()!r}")
            step = int(line())
            if not line().startswith("ITEM: NUMBER OF ATOMS"):
                raise ValueError(f"{path}:{lineno}: expected 'ITEM: NUMBER OF ATOMS'")
            n = int(line())
            if not line().startswith("ITEM: BOX BOUNDS"):
                raise ValueError(f"{path}:{lineno}: expected 'ITEM: BOX BOUNDS'")
            box = [tuple(float(v) for v in line().split()[:2]) for _ in range(3)]
            atoms = line()
            if not atoms.startswith("ITEM: ATOMS"):
                raise ValueError(f"{path}:{lineno}: expected 'ITEM: ATOMS', found {atoms.strip()!r}")
            names = atoms.split()[2:]
            rows = np.loadtxt([line() for _ in range(n)], ndmin=2) if n else np.empty((0, len(names)))
            if rows.shape[1] != len(names):
                raise ValueError(f"{path}:{lineno}: {rows.shape[1]} values per atom for {len(names)} columns")
            if "id" in names:
                rows = rows[np.argsort(rows[:, names.index("id")], kind="stable")]
            yield step, box, {name: rows[:, k] for k, name in enumerate(names)}


def window_mean(samples):
    """A window's value per cell: the mean over the window's samples (cell_means arrays) in
    which the cell held a particle, and 0 where it held none in any (as granwave's DEM writes
    it; `granwave analyse` refuses a NaN)."""
    stack = np.stack(samples)
    held = ~np.isnan(stack)
    count = held.sum(axis=0)
    return np.where(count > 0, np.where(held, stack, 0.0).sum(axis=0) / np.maximum(count, 1), 0.0)


def write_fields(path, x, z, t0, t1, fields, omega, mode, windows_per_period, discard_periods,
                 blocks=None, k=None, units=None, attributes=None, t=None):
    """Writes the fields file `granwave analyse` reads.

    x: cell centres across the strip in units of L, evenly spaced over [0, 1) (nx values);
    z: cell centres above the driven wall's inner envelope, in L (nz values);
    t0, t1: each window's start and end, in 1/omega_p; evenly spaced, whole windows of one
        period 2 pi / omega over windows_per_period;
    t: each window's time, from which the analysis measures the profile's phase: by default
        its centre, right for a time mean over the window; for a mean of samples that are not
        centred in it, their mean time (e.g. samples at the ends of steps s + si, ..., s + S:
        the centre + si dt / 2, as granwave's DEM gives it);
    fields: name -> array (windows, nz, nx) of window means;
    omega: the drive's angular frequency (1/omega_p); mode: its x wavenumber index
        (sin(2 pi mode x); 0 for a flat piston); k defaults to 2 pi mode;
    discard_periods: the first periods the analysis leaves out (the transient);
    blocks: the number of blocks of periods for the standard errors (granwave's default 8);
    attributes: more global attributes (numbers or text), e.g. width_d (L in particle
        diameters, which the fit's default z-range uses), origin (a name for the source).
    The file is written beside `path` under a temporary name and renamed when complete."""
    t0 = np.asarray(t0, dtype=float)
    t1 = np.asarray(t1, dtype=float)
    x = np.asarray(x, dtype=float)
    z = np.asarray(z, dtype=float)
    window = float(t1[0] - t0[0])
    folder = os.path.dirname(os.path.abspath(path))
    os.makedirs(folder, exist_ok=True)
    tmp = tempfile.NamedTemporaryFile(dir=folder, prefix=".fields.", suffix=".nc.part", delete=False)
    tmp.close()
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp.name, 0o666 & ~umask)  # as an ordinary file, not the temporary's 0600
    try:
        with netCDF4.Dataset(tmp.name, "w", format="NETCDF4") as nc:
            nc.createDimension("time", None)
            nc.createDimension("z", len(z))
            nc.createDimension("x", len(x))
            nc.createDimension("nv", 2)
            tv = nc.createVariable("time", "f8", ("time",))
            tv.long_name = ("time at the window centre, in units of 1/omega_p" if t is None else
                            "mean time of the window's samples, in units of 1/omega_p")
            tv.units = "1"  # a number of the scale granwave_units names, as in granwave's own files
            tv.granwave_units = "1/omega_p"
            tv.axis = "T"
            tv.bounds = "time_bnds"
            nc.createVariable("time_bnds", "f8", ("time", "nv"))[:] = np.stack([t0, t1], axis=1)
            tv[:] = 0.5 * (t0 + t1) if t is None else np.asarray(t, dtype=float)
            zv = nc.createVariable("z", "f8", ("z",))
            zv.long_name = "height above the driven wall's inner envelope, in units of L"
            zv.units = "1"
            zv.granwave_units = "L"
            zv.axis = "Z"
            zv.positive = "up"
            zv[:] = z
            xv = nc.createVariable("x", "f8", ("x",))
            xv.long_name = "position across the periodic strip, in units of L"
            xv.units = "1"
            xv.granwave_units = "L"
            xv.axis = "X"
            xv[:] = x
            for name, data in fields.items():
                data = np.asarray(data, dtype=float)
                if data.shape != (len(t0), len(z), len(x)):
                    raise ValueError(f"field {name}: shape {data.shape}, expected (windows, nz, nx) = "
                                     f"{(len(t0), len(z), len(x))}")
                v = nc.createVariable(name, "f8", ("time", "z", "x"), chunksizes=(1, len(z), len(x)))
                v.long_name = name
                v.units = "1"
                v.granwave_units = (units or {}).get(name, "1")
                v.cell_methods = "time: mean"
                v[:] = data
            nc.Conventions = "CF-1.8"
            nc.setncattr("omega", np.float64(omega))
            nc.setncattr("k", np.float64(2 * math.pi * mode if k is None else k))
            nc.setncattr("mode", np.int64(mode))
            nc.setncattr("windows_per_period", np.int64(windows_per_period))
            nc.setncattr("window_length", np.float64(window))
            nc.setncattr("discard_periods", np.int64(discard_periods))
            if blocks is not None:
                nc.setncattr("blocks", np.int64(blocks))
            for key, value in (attributes or {}).items():
                nc.setncattr(key, value if isinstance(value, str) else np.float64(value))
        os.replace(tmp.name, path)
    except BaseException:
        os.unlink(tmp.name)
        raise


def read_profile(path):
    """A profile CSV as `granwave analyse` and `granwave continuum` write it (docs/cli.md: lines
    `# key = value`, a header row, then columns z,re,im,re_err,im_err, the errors empty for a
    noise-free source). Returns (the header as a dict of strings, an array (nz, 5) with NaN for
    an empty error)."""
    meta, rows = {}, []
    with open(path) as f:
        for line in f:
            if line.startswith("#"):
                key, _, value = line[1:].partition("=")
                meta[key.strip()] = value.strip()
            elif line.strip():  # (blank lines skipped, as scripts/report.py's reader does)
                rows.append(line.strip().split(","))
    return meta, np.array([[float(v) if v else np.nan for v in r] for r in rows[1:]])


def plane_wave_q(c, D, omega, k):
    """The root of q^2 = omega^2/c^2 - k^2 - i omega/D that decays away from the driven wall
    (Im q > 0), for E = sin(kx) Re[a e^{i(qz + omega t)}]."""
    q = np.sqrt(complex(omega**2 / c**2 - k**2, -omega / D))
    return q if q.imag > 0 else -q


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", required=True, help="the fields file to write")
    ap.add_argument("--c", type=float, default=0.025)
    ap.add_argument("--D", type=float, default=0.01)
    ap.add_argument("--omega", type=float, default=1.0)
    ap.add_argument("--mode", type=int, default=1, help="the drive's x mode: sin(2 pi mode x)")
    ap.add_argument("--k", type=float, default=None, help="the k attribute written (default 2 pi mode)")
    ap.add_argument("--height", type=float, default=0.56, help="strip height [L]")
    ap.add_argument("--nx", type=int, default=32)
    ap.add_argument("--nz", type=int, default=40)
    ap.add_argument("--particles", type=int, default=20000)
    ap.add_argument("--windows-per-period", type=int, default=16)
    ap.add_argument("--samples-per-window", type=int, default=4)
    ap.add_argument("--periods", type=int, default=12)
    ap.add_argument("--discard-periods", type=int, default=2)
    ap.add_argument("--noise", type=float, default=0.3, help="per particle and sample, against a wave of amplitude 1")
    ap.add_argument("--seed", type=int, default=1)
    a = ap.parse_args()
    for name in ("c", "D", "omega", "height"):
        if not getattr(a, name) > 0:
            ap.error(f"--{name} {getattr(a, name)}: must be > 0")  # exit 2, as granwave's bad input
    for name in ("nx", "nz", "particles", "windows_per_period", "samples_per_window", "periods"):
        if getattr(a, name) < 1:
            ap.error(f"--{name.replace('_', '-')} {getattr(a, name)}: must be >= 1")
    if a.discard_periods < 0:
        ap.error(f"--discard-periods {a.discard_periods}: must be >= 0")

    k = 2 * math.pi * a.mode
    q = plane_wave_q(a.c, a.D, a.omega, k)
    rng = np.random.default_rng(a.seed)
    W, S = a.windows_per_period, a.samples_per_window
    window = 2 * math.pi / a.omega / W
    nwin = (a.discard_periods + a.periods) * W
    xc = (np.arange(a.nx) + 0.5) / a.nx
    zc = (np.arange(a.nz) + 0.5) / a.nz * a.height
    E = np.empty((nwin, a.nz, a.nx))
    for w in range(nwin):
        samples = []
        for s in range(S):  # samples at the centres of S equal parts of the window
            t = (w + (s + 0.5) / S) * window
            x = rng.random(a.particles)
            z = rng.random(a.particles) * a.height
            e = 2.0 + np.sin(k * x) * np.real(np.exp(1j * (q * z + a.omega * t)))
            e += a.noise * rng.standard_normal(a.particles)
            samples.append(cell_means(x, z, e, a.nx, a.nz, 1.0, 0.0, a.height))
        E[w] = window_mean(samples)
    t0 = np.arange(nwin) * window
    write_fields(a.out, xc, zc, t0, t0 + window, {"E": E}, omega=a.omega, mode=a.mode, k=a.k,
                 windows_per_period=W, discard_periods=a.discard_periods,
                 attributes={"width_d": 250.0, "origin": "own_fields.py"})
    print(f"wrote {a.out}: q = {q.real:.6g} {q.imag:+.6g}i for c = {a.c}, D = {a.D}, omega = {a.omega}, k = {k:.6g}")


if __name__ == "__main__":
    main()
