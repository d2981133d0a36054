#!/usr/bin/python3
"""How a profile fit should weight Re P and Im P: a Monte Carlo of the choices, and the noise
structure of a real DEM profile.

P(z) is measured as the mean of B block profiles; its errors are their standard errors. A DEM
profile's noise is anisotropic in the local signal frame (amplitude noise larger than phase
noise), so in the fixed phase frame the block errors of Re P and Im P differ from point to
point, and a turn of the phase reference (a convention) changes them. This script fits the
plane wave P = a e^{iqz} to synthetic block profiles with such noise under four weightings:

  diag   Re and Im each by its own block error (granwave before this study; frame-dependent)
  iso    both by one sigma, sigma^2 = (re_err^2 + im_err^2)/2 (granwave since; frame-invariant)
  full   the 2x2 block covariance of (Re, Im), whitened (frame-invariant; needs a column the
         profile format does not have)
  true   the noise's true covariance (the reference no measurement has)

and reports, over the trials, the scatter of Re q and Im q, the median stated error (from
(J^T J)^-1 with the weights taken as known, as granwave's fit does) and the 1-sigma coverage.
The fits are scipy's Levenberg-Marquardt on the four real parameters, a stand-in for
granwave's variable projection (the same weighted least squares).

  bench/fit_weighting_mc.py [--blocks B] [--trials N] [--aniso A ...] [--phi PHI] [--seed S]
  bench/fit_weighting_mc.py --fields FIELDS.nc [--field E]   the anisotropy of a real profile

Needs python3-numpy and python3-scipy (scripts/install-deps.sh --bench); --fields also
python3-netcdf4.
"""
import argparse
import sys

import numpy as np


def measure(path, field):
    """Amplitude / phase noise of the blocks' mode-(k, omega) profiles of a fields file."""
    import netCDF4

    f = netCDF4.Dataset(path)
    e = f[field]
    w = int(f.getncattr("windows_per_period"))
    blocks = int(f.getncattr("blocks"))
    skip = int(f.getncattr("discard_periods")) * w
    mode = int(f.getncattr("mode"))
    nt = e.shape[0]
    per = (nt - skip) // w // blocks  # whole periods per block
    phase = np.exp(-2j * np.pi * np.arange(per * w) / w)
    blk = []
    for b in range(blocks):
        acc = 0
        for i in range(per * w):
            acc = acc + np.fft.fft(np.asarray(e[skip + b * per * w + i]), axis=1)[:, mode] * phase[i]
        blk.append(acc / (per * w))
    blk = np.array(blk)
    p = blk.mean(0)
    d = (blk - p) / (p / abs(p))  # deviations in the local (amplitude, phase) frame
    n = blocks * (blocks - 1)
    va, vp = (d.real ** 2).sum(0) / n, (d.imag ** 2).sum(0) / n
    dr = blk - p
    vr, vi = (dr.real ** 2).sum(0) / n, (dr.imag ** 2).sum(0) / n
    inner = slice(3, len(p) - 3)  # away from the walls' rows
    print(f"# {path}: {field}, {blocks} blocks of {per} periods, {len(p)} heights")
    print(f"amplitude/phase noise, sd ratio pooled over the inner heights: {np.sqrt(va[inner].sum() / vp[inner].sum()):.2f}")
    print(f"  per height: median {np.median(np.sqrt(va / vp)):.2f}, quartiles "
          f"{np.percentile(np.sqrt(va / vp), 25):.2f} {np.percentile(np.sqrt(va / vp), 75):.2f}")
    print(f"re_err/im_err: median {np.median(np.sqrt(vr / vi)):.2f}, range "
          f"{np.sqrt(vr / vi).min():.2f}-{np.sqrt(vr / vi).max():.2f}")


def monte_carlo(args):
    from scipy.optimize import least_squares

    rng = np.random.default_rng(args.seed)
    q0 = complex(-39.52, 1.265)  # the reference case (c = 0.025, D = 0.01, k = 2 pi, omega = 1)
    z = np.linspace(0.02, 0.54, 60)
    nb, sigma = args.blocks, 0.03
    names = ("diag", "iso", "full", "true")

    def fit(p, wm):
        def res(th):
            r = p - (th[2] + 1j * th[3]) * np.exp(1j * complex(th[0], th[1]) * z)
            return np.einsum("nij,nj->ni", wm, np.stack([r.real, r.imag], 1)).ravel()

        s = least_squares(res, [q0.real * 1.02, q0.imag * 0.9, 1.0, 0.0], method="lm", xtol=1e-13, ftol=1e-13)
        return s.x, np.sqrt(np.diag(np.linalg.inv(s.jac.T @ s.jac)))

    print(f"# {args.trials} trials, {nb} blocks, 60 heights, plane wave q = {q0}, turn {args.phi} rad, seed {args.seed}")
    print("| amplitude/phase noise | weights | sd Re q | stated | covered | sd Im q | stated | covered |")
    print("|---|---|---|---|---|---|---|---|")
    for aniso in args.aniso:
        out = {k: [] for k in names}
        m = np.exp(1j * q0 * z) * np.exp(1j * args.phi)
        u = m / abs(m)
        # rows: the components along u and i u
        rot = np.stack([np.stack([u.real, u.imag], 1), np.stack([-u.imag, u.real], 1)], 1)
        w_true = np.einsum("ij,njk->nik", np.diag([np.sqrt(nb) / (aniso * sigma), np.sqrt(nb) / sigma]), rot)
        for _ in range(args.trials):
            blk = m + (rng.normal(0, aniso * sigma, (nb, len(z))) + 1j * rng.normal(0, sigma, (nb, len(z)))) * u
            p = blk.mean(0)
            d = blk - p
            vr = (d.real ** 2).sum(0) / (nb - 1) / nb
            vi = (d.imag ** 2).sum(0) / (nb - 1) / nb
            cri = (d.real * d.imag).sum(0) / (nb - 1) / nb
            w = {"diag": np.zeros((len(z), 2, 2)), "iso": np.zeros((len(z), 2, 2))}
            w["diag"][:, 0, 0], w["diag"][:, 1, 1] = 1 / np.sqrt(vr), 1 / np.sqrt(vi)
            s = np.sqrt((vr + vi) / 2)
            w["iso"][:, 0, 0] = w["iso"][:, 1, 1] = 1 / s
            cov = np.stack([np.stack([vr, cri], 1), np.stack([cri, vi], 1)], 1)
            w["full"] = np.linalg.inv(np.linalg.cholesky(cov))
            w["true"] = w_true
            for k in names:
                x, e = fit(p, w[k])
                out[k].append((x[0], x[1], e[0], e[1]))
        for k in names:
            v = np.array(out[k])
            cov_re = np.mean(abs(v[:, 0] - q0.real) <= v[:, 2])
            cov_im = np.mean(abs(v[:, 1] - q0.imag) <= v[:, 3])
            print(f"| {aniso:g} | {k} | {v[:, 0].std():.4f} | {np.median(v[:, 2]):.4f} | {cov_re:.2f} "
                  f"| {v[:, 1].std():.4f} | {np.median(v[:, 3]):.4f} | {cov_im:.2f} |")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--blocks", type=int, default=8)
    ap.add_argument("--trials", type=int, default=400)
    ap.add_argument("--aniso", type=float, nargs="+", default=[1.0, 2.2])
    ap.add_argument("--phi", type=float, default=0.0)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--fields")
    ap.add_argument("--field", default="E")
    args = ap.parse_args()
    if args.blocks < 3 or args.trials < 1 or any(a <= 0 for a in args.aniso):
        print("fit_weighting_mc.py: --blocks must be >= 3, --trials >= 1 and every --aniso > 0", file=sys.stderr)
        return 2
    if args.fields:
        measure(args.fields, args.field)
    else:
        monte_carlo(args)
    return 0


if __name__ == "__main__":
    sys.exit(main())
