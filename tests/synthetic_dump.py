"""A LAMMPS text dump whose disks carry a known field (for tests/own_fields_test.sh):
usage: synthetic_dump.py OUT C D [--gap] [--period P] [--velocities mass|density]

Wall rows of diameter 1 at z = 0 (type 2) and z = 30 (type 3), L = 40 in x; in each of the
8 x 12 cells between the walls' inner envelopes, at its centre, one pair of touching disks
(type 1, diameter 1), whose overlap delta gives each of the two the elastic energy
e = kn delta^2 / 4 = E(x, z, t) = 2 + sin(k x) Re[exp(i (q z + omega t))] with k = 2 pi / L,
omega = 1 and q the damped wave equation's root for the given c and D (lengths in L, time in
1/omega_p: step s at t = 2 pi s / P for a period of P = 320 steps, or --period P, which need
not be whole). Nothing else touches.
Frames every 5 steps for 6 periods (4 per window of 20 steps), starting at step 1000; with
--gap one frame in the fourth period is left out. With --velocities, the disks also move and
spin so that each one's kinetic energy m v^2 / 2 + I omega^2 / 2 (I = m R^2 / 2) equals its
elastic energy, half of it in rotation, and the dump has columns vx vy omegaz and, with
`mass`, a mass column of masses 1, 1.5 and 2 in turn (with `density`, none: the masses are
the area density 4 / pi's, m = 1)."""
import math
import os
import sys

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "examples"))
from own_fields import plane_wave_q  # noqa: E402

out, c, D = sys.argv[1], float(sys.argv[2]), float(sys.argv[3])
gap = "--gap" in sys.argv
P = float(sys.argv[sys.argv.index("--period") + 1]) if "--period" in sys.argv else 320.0
velocities = sys.argv[sys.argv.index("--velocities") + 1] if "--velocities" in sys.argv else None
assert velocities in (None, "mass", "density"), velocities
L, H, nx, nz, kn, every, periods, start = 40.0, 30.0, 8, 12, 4000.0, 5, 6, 1000
omega, k = 1.0, 2 * math.pi
q = plane_wave_q(c, D, omega, k)
z_lo, z_hi = 0.5, H - 0.5
xs = (np.arange(nx) + 0.5) * L / nx
zs = z_lo + (np.arange(nz) + 0.5) * (z_hi - z_lo) / nz
walls_x = np.arange(0.0, L, 1.0)
with open(out, "w") as f:
    for s in range(0, int(periods * P) + 1, every):
        if gap and s == 3 * 320 + 7 * every:
            continue
        t = 2 * math.pi * s / P
        rows = []
        for x0 in walls_x:
            rows.append((2, x0, 0.0, 0.0))
            rows.append((3, x0, H, 0.0))
        for z0 in zs:
            for x0 in xs:
                E = 2 + math.sin(k * x0 / L) * (np.exp(1j * (q * (z0 - z_lo) / L + omega * t))).real
                delta = math.sqrt(4 * E / kn)
                rows.append((1, x0 - 0.5 + delta / 2, z0, E))
                rows.append((1, x0 + 0.5 - delta / 2, z0, E))
        columns = "id type radius x y" + ("" if velocities is None else " vx vy omegaz") + \
            (" mass" if velocities == "mass" else "")
        f.write(f"ITEM: TIMESTEP\n{start + s}\nITEM: NUMBER OF ATOMS\n{len(rows)}\n"
                f"ITEM: BOX BOUNDS pp ff pp\n0 {L}\n-1 {H + 1}\n-0.5 0.5\nITEM: ATOMS {columns}\n")
        for n, (typ, x, z, E) in enumerate(rows):
            line = f"{n + 1} {typ} 0.5 {x:.17g} {z:.17g}"
            if velocities is not None:
                m = 1.0 + 0.5 * (n % 3) if velocities == "mass" else 1.0
                v = math.sqrt(E / (2 * m))  # m (vx^2 + vy^2) / 2 = E / 2
                w = math.sqrt(2 * E / (m * 0.25))  # (m R^2 / 2) w^2 / 2 = E / 2, R = 1/2
                line += f" {v:.17g} {-v:.17g} {w:.17g}" + (f" {m:.17g}" if velocities == "mass" else "")
            f.write(line + "\n")
