#!/usr/bin/python3
"""A LAMMPS run's dump, coarse-grained into the fields file `granwave analyse` reads.

For a driven run of the letter's geometry in LAMMPS (or any code that writes LAMMPS text
dumps): disks in a strip periodic in x, a bottom wall row driven with period P time steps and
a fixed top wall row, dumped every few steps with `dump custom ... id type radius x y` (or
`diameter` for `radius`). Per dump frame, each disk's elastic energy from the overlaps with
its neighbours (own_fields.elastic_energy: e_i = sum_j (1/2)(1/2) kn delta_ij^2), then per cell
its mean E and its variance T over the mobile disks whose centre lies in the cell; per window
(P / W steps), the mean over the window's frames. Where the dump also has `vx vy omegaz` and
the masses (a `mass` column, or --density: m = rho pi R^2), the cell mean K of each disk's
kinetic energy m v^2 / 2 + I omega^2 / 2 as well, with a disk's I = m R^2 / 2 (as LAMMPS'
`fix nve/sphere disc` integrates it; `compute erotate/sphere` takes a sphere's 2/5). Then

    granwave analyse fields.nc --out DIR && granwave fit DIR/profile_E.csv

give q, c and D in the letter's model units (docs/units.md): lengths in L (the box's x
length), time in 1/omega_p where the drive's angular frequency is --omega omega_p (1 for the
letter's reference 30 Hz). Only the drive period in steps and --omega set the time scale, and
only ratios of lengths enter: the dump's units need not be the letter's. Usage:

    /usr/bin/python3 examples/lammps_fields.py DUMP [DUMP ...] --out fields.nc \\
        --period-steps P [--omega 1] [--mode 1] [--windows-per-period 16] [--discard-periods 10]
        [--nx 64] [--nz 64] [--kn 4000] [--density RHO] [--start-step S] [--types 1 2 3]

The cells span [0, L) x [z_lo, z_hi): the inner envelopes of the two wall rows in the first
frame (the bottom row's mean centre height plus its mean radius, the top row's minus), which
the drive should show at rest (phase zero, as granwave's DEM starts). Time zero is the first
frame's step, or --start-step. The period need not be a whole number of steps, nor a window
a whole number of dump intervals (windows then hold one frame more or fewer). Bad input (a
dump that is not one, a dump interval longer than a window, frames missing inside a window,
no wall rows, --density for a dump without velocities) exits with code 2 and says why.
"""
import argparse
import itertools
import math
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from own_fields import cell_stats, elastic_energy, read_lammps_dump, write_fields  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("dumps", nargs="+", metavar="DUMP", help="LAMMPS text dump(s), frames in time order")
    ap.add_argument("--out", required=True, help="the fields file to write")
    ap.add_argument("--period-steps", type=float, required=True,
                    help="the drive's period in time steps (need not be whole: 1 / (f dt))")
    ap.add_argument("--omega", type=float, default=1.0, help="the drive's angular frequency in units of omega_p")
    ap.add_argument("--mode", type=int, default=1, help="the drive's x mode m: sin(2 pi m x / L); 0 = flat piston")
    ap.add_argument("--windows-per-period", type=int, default=16)
    ap.add_argument("--discard-periods", type=int, default=10)
    ap.add_argument("--nx", type=int, default=64)
    ap.add_argument("--nz", type=int, default=64)
    ap.add_argument("--kn", type=float, default=4000.0, help="normal stiffness, in the dump's force/length units")
    ap.add_argument("--density", type=float, default=None,
                    help="the disks' area density, for K where the dump has no mass column (m = rho pi R^2)")
    ap.add_argument("--start-step", type=int, default=None, help="the step of the drive's phase zero")
    ap.add_argument("--types", type=int, nargs=3, default=[1, 2, 3], metavar=("DISKS", "BOTTOM", "TOP"),
                    help="atom types of the mobile disks and of the bottom and top wall rows")
    a = ap.parse_args()
    P, W = a.period_steps, a.windows_per_period
    if not P > 0:
        ap.error(f"--period-steps {P:g}: must be > 0")
    if W < 3:
        ap.error(f"--windows-per-period {W}: must be >= 3")
    if not a.omega > 0 or not a.kn > 0:
        ap.error("--omega and --kn must be > 0")
    if a.density is not None and not a.density > 0:
        ap.error(f"--density {a.density:g}: must be > 0")
    for name in ("nx", "nz"):
        if getattr(a, name) < 1:
            ap.error(f"--{name} {getattr(a, name)}: must be >= 1")
    if a.mode < 0 or 2 * a.mode >= a.nx:
        ap.error(f"--mode {a.mode}: must be >= 0 and below nx / 2 = {a.nx / 2:g} (the cells must resolve it)")
    if a.discard_periods < 0:
        ap.error(f"--discard-periods {a.discard_periods}: must be >= 0")
    steps_per_window = P / W
    mobile_t, bottom_t, top_t = a.types
    try:
        frames = itertools.chain.from_iterable(read_lammps_dump(f) for f in a.dumps)
        first = next(frames, None)
        if first is None:
            ap.error(f"{a.dumps[0]}: no frame")
        step0, box, c = first
        need = [k for k in ("type", "x", "y") if k not in c] + ([] if "radius" in c or "diameter" in c else ["radius"])
        if need:
            ap.error(f"{a.dumps[0]}: the dump has no column(s) {', '.join(need)} (dump custom ... id type radius x y)")
        velocities = [k for k in ("vx", "vy", "omegaz") if k not in c]
        if a.density is not None and velocities:
            ap.error(f"{a.dumps[0]}: --density is for the kinetic energy, and the dump has no column(s) "
                     f"{', '.join(velocities)}")
        kinetic = not velocities and ("mass" in c or a.density is not None)
        if not velocities and not kinetic:
            k_note = "K left out: the dump has velocities but no mass column (give --density)"
        elif not kinetic:
            k_note = "K left out: the dump has no column(s) " + ", ".join(velocities)
        else:
            k_note = "K from " + ("the mass column" if "mass" in c else f"--density {a.density:g}")
        names = ["E", "T"] + (["K"] if kinetic else [])
        start = step0 if a.start_step is None else a.start_step
        width = box[0][1] - box[0][0]
        radius = c["radius"] if "radius" in c else 0.5 * c["diameter"]
        typ = c["type"]
        bottom, top, mob = typ == bottom_t, typ == top_t, typ == mobile_t
        if not bottom.any() or not top.any() or not mob.any():
            ap.error(f"{a.dumps[0]}: needs disks of type {mobile_t} and wall rows of types {bottom_t} (bottom) "
                     f"and {top_t} (top) (--types)")
        z_lo = c["y"][bottom].mean() + radius[bottom].mean()
        z_hi = c["y"][top].mean() - radius[top].mean()
        d = 2.0 * radius[mob].mean()
        nx, nz = a.nx, a.nz
        windows = {name: [] for name in names}
        window_index = []
        # Each frame stands for the dump interval around it, [s - interval / 2, s + interval / 2),
        # and adds to the windows it overlaps in proportion: a window is the time mean of its
        # frames (the midpoint rule), even when the interval does not divide it. (The interval
        # after the frame, [s, s + interval), would delay every window by half an interval and
        # turn the profile's phase by omega interval / 2: 0.1 rad for a frame every 1/32 period.)
        # Time before the start step (window -1) is left out. Open windows: index -> (the fields'
        # cell values weighted by time, the time each cell held a disk).
        open_w = {}

        def close_up_to(t):
            for w in sorted(open_w):
                if (w + 1) * steps_per_window > t + 1e-9:
                    break
                sums, held_t = open_w.pop(w)
                # A cell no disk visited in the window: 0, as granwave's DEM writes it.
                for name, v in zip(names, sums):
                    windows[name].append(np.where(held_t > 0, v / np.maximum(held_t, 1e-300), 0.0).reshape(nz, nx))
                window_index.append(w)

        def add(s, interval, values, held):
            lo, hi = s - 0.5 * interval, s + 0.5 * interval
            w = max(0, math.floor(lo / steps_per_window + 1e-9))
            while w * steps_per_window < hi - 1e-9:
                wt = min(hi, (w + 1) * steps_per_window) - max(lo, w * steps_per_window)
                if wt > 1e-9:
                    sums, held_t = open_w.setdefault(w, ([np.zeros(nx * nz) for _ in names], np.zeros(nx * nz)))
                    for acc, v in zip(sums, values):
                        acc += wt * v
                    held_t += wt * held
                w += 1
            close_up_to(hi)

        pending, interval = None, None  # a frame waits for the next one's step
        for step, box, c in itertools.chain([first], frames):
            if pending is not None:
                gap = step - pending[0]
                if interval is None:
                    if gap <= 0:
                        ap.error(f"{a.dumps[0]}: frames at steps {pending[0]} and {step}: the steps must increase")
                    interval = gap
                    if interval > steps_per_window + 1e-9:
                        ap.error(f"the dump interval of {interval} steps is longer than a window "
                                 f"({steps_per_window:g} steps): dump more often or use fewer --windows-per-period")
                if gap != interval:
                    ap.error(f"frames at steps {pending[0]} and {step}: {gap} steps apart where the dump's interval "
                             f"is {interval}: frames are missing (or repeated)")
                add(pending[0] - start, interval, *pending[1:])
                pending = None
            if step < start:
                continue  # before the drive's phase zero
            radius = c["radius"] if "radius" in c else 0.5 * c["diameter"]
            e = elastic_energy(c["x"] - box[0][0], c["y"], radius, a.kn, width)
            m = c["type"] == mobile_t
            xm, zm = c["x"][m] - box[0][0], c["y"][m]
            n_c, mean, var = (q.ravel() for q in cell_stats(xm, zm, e[m], nx, nz, width, z_lo, z_hi))
            held = n_c > 0
            values = [mean, var]
            if kinetic:
                r_m = radius[m]
                mass = c["mass"][m] if "mass" in c else a.density * math.pi * r_m ** 2
                k_i = 0.5 * mass * (c["vx"][m] ** 2 + c["vy"][m] ** 2) + 0.25 * mass * r_m ** 2 * c["omegaz"][m] ** 2
                values.append(cell_stats(xm, zm, k_i, nx, nz, width, z_lo, z_hi)[1].ravel())
            pending = (step, [np.where(held, v, 0.0) for v in values], held.astype(float))
        if pending is not None and interval is not None:
            add(pending[0] - start, interval, *pending[1:])  # the last frame: one interval as the others
    except (ValueError, OSError) as err:
        ap.error(str(err))
    except KeyError as err:  # a later frame without a column the first one had
        ap.error(f"a frame of the dump has no column {err} (the first one had it)")
    if interval is None:
        ap.error(f"{a.dumps[0]}: needs at least two frames at or after the start step")
    if not window_index:
        ap.error(f"no whole window ({steps_per_window:g} steps) in the frames")
    lo, hi = math.floor(steps_per_window / interval + 1e-9), math.ceil(steps_per_window / interval - 1e-9)
    wl = 2.0 * math.pi / (a.omega * W)
    t0 = np.array(window_index, dtype=float) * wl
    xc = (np.arange(nx) + 0.5) / nx
    zc = (np.arange(nz) + 0.5) / nz * (z_hi - z_lo) / width
    units = {"E": "dump energy", "T": "dump energy^2", "K": "dump energy"}
    write_fields(a.out, xc, zc, t0, t0 + wl, {name: np.array(windows[name]) for name in names},
                 omega=a.omega, mode=a.mode, windows_per_period=W, discard_periods=a.discard_periods,
                 units={name: units[name] for name in names},
                 attributes={"width_d": width / d, "height": (z_hi - z_lo) / width,
                             "origin": "lammps dump"})
    periods = len(window_index) / W
    per = f"{lo}" if lo == hi else f"{lo}-{hi}"
    print(f"wrote {a.out}: {len(window_index)} windows ({periods:g} periods) of {per} frames, "
          f"{nx} x {nz} cells over L = {width:g} ({width / d:g} d) and z in [{z_lo:g}, {z_hi:g}); "
          f"fields {', '.join(names)} ({k_note})")


if __name__ == "__main__":
    main()
