#!/usr/bin/python3
"""Plot a granwave profile_<field>.csv against the exact strip mode and write report.md.

Usage: /usr/bin/python3 scripts/plot_profile.py OUTDIR [FIELD]
Reads OUTDIR/profile_FIELD.csv (FIELD defaults to E); the exact mode is rebuilt from the
header's omega, k, c, D, height and top_boundary (PHYSICS.md §7), so this script checks
granwave rather than repeating it.
"""
import cmath
import json
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def read_profile(path):
    meta, rows = {}, []
    with open(path) as f:
        for line in f:
            line = line.strip()
            if line.startswith("#"):
                if "=" in line:
                    k, v = line[1:].split("=", 1)
                    meta[k.strip()] = v.strip()
            elif line and not line.startswith("z,"):
                rows.append([float(c) if c else np.nan for c in line.split(",")])
    a = np.array(rows)
    return meta, a[:, 0], a[:, 1] + 1j * a[:, 2]


def exact(meta, z):
    om, k, c, D = (float(meta[x]) for x in ("omega", "k", "c", "D"))
    h, top = float(meta["height"]), meta["top_boundary"]
    amp = float(meta.get("amplitude", 1.0))
    q = -cmath.sqrt(complex((om / c) ** 2 - k * k, -om / D))
    p0 = -1j * amp
    if top == "absorbing":
        a, b = p0, 0
    else:
        e2 = cmath.exp(2j * q * h)
        r = -e2 if top == "dirichlet" else e2
        a = p0 / (1 + r)
        b = r * a
    return a * np.exp(1j * q * z) + b * np.exp(-1j * q * z), q


def main():
    out = sys.argv[1]
    field = sys.argv[2] if len(sys.argv) > 2 else "E"
    meta, z, p = read_profile(os.path.join(out, f"profile_{field}.csv"))
    ex, q = exact(meta, z)
    err = np.sqrt(np.sum(abs(p - ex) ** 2) / np.sum(abs(ex) ** 2))
    fig, ax = plt.subplots(1, 2, figsize=(10, 4), sharex=True)
    ax[0].plot(z, p.real, label="granwave Re P")
    ax[0].plot(z, ex.real, "--", label="exact Re P")
    ax[0].plot(z, p.imag, label="granwave Im P")
    ax[0].plot(z, ex.imag, ":", label="exact Im P")
    ax[0].set_xlabel("z [L]")
    ax[0].set_ylabel("P(z)")
    ax[0].legend(fontsize=8)
    ax[1].plot(z, abs(p), label="|P| granwave")
    ax[1].plot(z, abs(ex), "--", label="|P| exact")
    ax[1].set_xlabel("z [L]")
    ax[1].legend(fontsize=8)
    fig.suptitle(f"{meta.get('source', '?')} {meta.get('method', '')}: c = {meta['c']}, "
                 f"D = {meta['D']}, top {meta['top_boundary']}, grid {meta.get('grid', '?')}")
    fig.tight_layout()
    png = os.path.join(out, f"profile_{field}.png")
    fig.savefig(png, dpi=110)
    summary = {}
    js = os.path.join(out, "continuum.json")
    if os.path.exists(js):
        summary = json.load(open(js))
    with open(os.path.join(out, "report.md"), "w") as f:
        f.write(f"# granwave continuum report\n\n")
        f.write(f"Case: c = {meta['c']}, D = {meta['D']}, omega = {meta['omega']}, "
                f"k = {meta['k']}, height = {meta['height']} L, top {meta['top_boundary']}\n\n")
        f.write(f"Analytic q = {q.real:.6g} {q.imag:+.6g}i; z-wavelength {2*np.pi/abs(q.real):.5g} L, "
                f"decay length {1/q.imag:.5g} L.\n\n")
        f.write(f"Relative L2 distance of the solved profile from the exact strip mode: {err:.3e}\n\n")
        if summary:
            f.write(f"Solver: {summary.get('solver')}; wall time {summary.get('wall_seconds', 0):.2f} s\n\n")
        f.write(f"![profile](profile_{field}.png)\n")
    print(f"wrote {png} and {os.path.join(out, 'report.md')} (relative L2 error {err:.3e})")


if __name__ == "__main__":
    main()
