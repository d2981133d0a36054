#!/usr/bin/python3
"""granwave report: report.html with PNG figures for a finished `granwave run` directory (one
case) or study directory (several cases, study.json). Run by `granwave report DIR` and as the
last stage of `granwave run`; needs Debian's python3-matplotlib, python3-numpy and
python3-netcdf4. Exit codes: 0 written, 2 not a readable run directory, 1 anything else.

Figures (docs/physics.md §9):
  fig1_packing.png   the packing soon after the drive starts, disks coloured by |F| / <|F|>
  fig2_energy.png    the elastic-energy field at four phases of one period (its fluctuation
                     about the period mean, where the wave is)
  fig3_profiles.png  dominant-mode profiles of E and T: real part and modulus, block-error
                     bands, the fitted model and the continuum profile with the fitted c, D
  fig4_cases.png     (study) the same for every case of the study, one panel each
  spectrum.png       space-time power of E at mid-height: which (k, omega) dominates
  dispersion_map.png (study file over f, lambda) measured Re q, Im q against the damped wave,
                     and each point's residual in units of its ensemble error
  sweep.png          (study file, one axis) c, D, l, pressure, contacts, response against it
  amplitude_profiles.png (amplitude sweep) |P(z)| / A of each amplitude's mean profile
"""
import html
import json
import math
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import EllipseCollection  # noqa: E402

LETTER = {"c": 0.025, "D": 0.01, "c_over_cstar": 0.1, "l_d": "30-40"}


class BadRun(Exception):
    pass


def read_json(path):
    try:
        with open(path) as f:
            return json.load(f)
    except FileNotFoundError:
        raise BadRun(f"{path}: missing")
    except ValueError as e:
        raise BadRun(f"{path}: not valid JSON ({e})")


def read_profile(path):
    meta, rows = {}, []
    with open(path) as f:
        header = None
        for line in f:
            line = line.strip()
            if not line:
                continue
            if line.startswith("#"):
                if "=" in line:
                    k, v = line[1:].split("=", 1)
                    meta[k.strip()] = v.strip()
                continue
            if header is None:
                header = line.split(",")
                continue
            rows.append([float(x) if x else math.nan for x in line.split(",")])
    a = np.array(rows)
    col = {h: i for i, h in enumerate(header)}
    p = {"z": a[:, col["z"]], "p": a[:, col["re"]] + 1j * a[:, col["im"]], "meta": meta}
    if "re_err" in col and not np.all(np.isnan(a[:, col["re_err"]])):
        p["err"] = np.hypot(a[:, col["re_err"]], a[:, col["im_err"]])
    return p


def model_curve(fit, z):
    q = complex(fit["q"]["re"], fit["q"]["im"])
    amps = [complex(a["re"], a["im"]) for a in fit["amplitudes"]]
    out = amps[0] * np.exp(1j * q * z)
    if len(amps) > 1:
        out = out + amps[1] * np.exp(-1j * q * z)
    return out


def scale_to(ref, other):
    """The complex factor s minimising |ref - s other| (the continuum's drive amplitude is
    arbitrary: only its shape is compared)."""
    den = np.vdot(other, other)
    return np.vdot(other, ref) / den if abs(den) > 0 else 1.0


def save(fig, figdir, name, title=None, dpi=110):
    """Titles, lays out, writes figdir/name and closes the figure; returns the path."""
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    out = os.path.join(figdir, name)
    fig.savefig(out, dpi=dpi)
    plt.close(fig)
    return out


def _round(x):
    """Half away from zero, as C++'s std::round (Python's round() goes to even)."""
    return math.copysign(math.floor(abs(x) + 0.5), x)


def with_error(v, e):
    """granwave's one rule for a value with its error (core/format.hpp, with_error): the error to
    two significant digits and the value to the same place, `0.5401 ± 0.0011`; a shared power of
    ten where plain decimals would be long, `(5.401 ± 0.011)e-05`; without a finite positive
    error, the value to six digits."""
    if not math.isfinite(v):
        return f"{v:g}"
    if e is None or not math.isfinite(e) or not e > 0:
        return f"{v:.6g}"
    last = math.floor(math.log10(e)) - 1
    if _round(e / 10.0 ** last) >= 100:  # 0.0996 -> 0.10, not 0.100
        last += 1
    place = 10.0 ** last
    er, vr = _round(e / place) * place, _round(v / place) * place
    top = math.floor(math.log10(max(abs(vr), er)))
    if -8 <= last < 0 and -3 <= top < 6:
        return f"{vr:.{-last}f} ± {er:.{-last}f}"
    if last >= 0 and top < 6:
        return f"{vr:.0f} ± {er:.0f}"
    s = 10.0 ** top
    dec = max(0, top - last)
    return f"({vr / s:.{dec}f} ± {er / s:.{dec}f})e{top:+03d}"


def fmt(v, err=None, digits=4):
    """A value alone to `digits` digits; with an error, by granwave's rule (with_error)."""
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "–"
    if err is not None and isinstance(err, (int, float)) and math.isfinite(err) and err > 0:
        return with_error(float(v), float(err))
    return f"{v:.{digits}g}"


def fmt_scaled(f, key, err_key=None):
    """f[key] ± its error, and in parentheses the error scaled by sqrt(chi2/dof) where the fit's
    misfit exceeds its errors (fit.json's misfit_scale > 1; absent from fits before it)."""
    err_key = err_key or key + "_err"
    s = fmt(f[key], f[err_key])
    scaled = f.get(err_key + "_scaled")
    if f.get("misfit_scale", 1) > 1 and isinstance(scaled, (int, float)) and math.isfinite(scaled):
        s += f" (± {scaled:.2g})"
    jk = (f.get("block_errors") or {}).get(err_key)
    if isinstance(jk, (int, float)) and math.isfinite(jk):
        s += f" [± {jk:.2g}]"
    return s


DRIFT_T = 3.0  # |t| of a trend over the blocks beyond which the report warns (apps/pipeline.cpp too)


def response_of(case_dir):
    """E's response spectrum from the run's analysis.json (None for an older analysis)."""
    path = os.path.join(case_dir, "analysis", "analysis.json")
    if not os.path.exists(path):
        return None
    return read_json(path).get("fields", {}).get("E", {}).get("response")


def drift_warning(fits):
    """A sentence when the primary fit's c or D drifts over the run (fit.json's block_errors,
    |t| > DRIFT_T), else None."""
    try:
        p = fits["primary"]
        b = fits[p["field"]][p["model"]].get("block_errors") or {}
    except (KeyError, TypeError):
        return None
    moving = [f"{q} (by {b[q + '_trend_per_period']:.2g} per period, t = {b[q + '_trend_t']:.1f})"
              for q in ("c", "D") if isinstance(b.get(q + "_trend_t"), (int, float)) and abs(b[q + "_trend_t"]) > DRIFT_T]
    if not moving:
        return None
    return (f"The primary fit's {' and '.join(moving)} {'drifts' if len(moving) == 1 else 'drift'} over the run's "
            f"{b['blocks']} blocks: the run is "
            "not one steady state, and its c and D are averages over what changed. granwave analyse "
            "--discard-periods N analyses it after a transient (docs/fit.md, \"Block errors\").")


SCALED_NOTE = ("<p>An error in parentheses is the fit's error scaled by sqrt(χ²/dof), where the profile misfits "
               "the model beyond its block errors: closer to what separates two realisations of a case. "
               "An error in brackets is the jackknife over the run's blocks of periods: what the time noise of "
               "this run alone leaves uncertain, model misfit or not (docs/fit.md).</p>")


# ---------------------------------------------------------------------------------------------
# Fig. 1: the packing snapshot (legacy VTK polydata written by granwave dem)

def read_vtk(path):
    """Points and point scalars of a legacy VTK polydata file, BINARY (big-endian, as granwave
    dem writes it) or ASCII (its files before 2026-12-16)."""
    with open(path, "rb") as f:
        data = f.read()
    pos = 0

    def line():
        nonlocal pos
        end = data.index(b"\n", pos)
        text = data[pos:end].decode("ascii", "replace").strip()
        pos = end + 1
        return text

    def values(count, kind):
        nonlocal pos
        if binary:
            dt = np.dtype(">f8" if kind == "double" else ">f4")
            arr = np.frombuffer(data, dtype=dt, count=count, offset=pos).astype(float)
            pos += count * dt.itemsize
            return arr
        out = []
        while len(out) < count:
            out.extend(float(v) for v in line().split())
        return np.array(out[:count])

    for _ in range(2):
        line()  # version, title
    binary = line().upper() == "BINARY"
    pts, scal = None, {}
    while pos < len(data):
        words = line().split()
        if not words:
            continue
        if words[0] == "POINTS":
            n = int(words[1])
            pts = values(3 * n, words[2]).reshape(n, 3)
        elif words[0] == "SCALARS":
            name, kind = words[1], words[2]
            line()  # LOOKUP_TABLE
            scal[name] = values(len(pts), kind)
        elif words[0] == "VECTORS":
            scal[words[1]] = values(3 * len(pts), words[2]).reshape(len(pts), 3)
    return pts, scal


def read_vtp(path):
    """Points and point data of a VTK XML PolyData file with raw appended data (UInt64 block
    headers, little-endian), as granwave dem writes its snapshots."""
    import re
    with open(path, "rb") as f:
        data = f.read()
    marker = b'<AppendedData encoding="raw">'
    start = data.index(marker)
    base = data.index(b"_", start) + 1
    head = data[:start].decode("utf-8")
    types = {"Float64": "<f8", "Float32": "<f4", "Int64": "<i8", "Int32": "<i4", "UInt8": "<u1"}
    arrays = {}
    for tag in re.findall(r"<DataArray [^>]*/>", head):
        a = dict(re.findall(r'(\w+)="([^"]*)"', tag))
        at = base + int(a["offset"])
        nbytes = int(np.frombuffer(data, dtype="<u8", count=1, offset=at)[0])
        dt = np.dtype(types[a["type"]])
        v = np.frombuffer(data, dtype=dt, count=nbytes // dt.itemsize, offset=at + 8).astype(float)
        comps = int(a.get("NumberOfComponents", "1"))
        arrays[a["Name"]] = v.reshape(-1, comps) if comps > 1 else v
    pts = arrays.pop("Points")
    for k in ("connectivity", "offsets", "TimeValue"):
        arrays.pop(k, None)
    return pts, arrays


def read_snapshot(path):
    """A granwave snapshot: .vtp, or the legacy .vtk of runs before 2026-12-25."""
    return read_vtp(path) if path.endswith(".vtp") else read_vtk(path)


def fig_packing(case_dir, figdir):
    dem = os.path.join(case_dir, "dem")
    snaps = sorted((f for f in os.listdir(dem) if f.startswith("snapshot_") and f[-4:] in (".vtp", ".vtk")),
                   key=lambda f: int(f[9:-4])) if os.path.isdir(dem) else []
    if not snaps:
        return None, "no particle snapshot (dem.snapshot_period < 0)"
    pts, s = read_snapshot(os.path.join(dem, snaps[0]))
    x, z, r = pts[:, 0], pts[:, 1], s["radius"]
    col = s.get("force_over_mean", np.zeros_like(x))
    mobile = s["species"] == 0
    width = x.max() - x.min() + 1
    height = z.max() - z.min() + 1
    # A strip much taller than wide (a column) lies on its side, the driven wall on the left,
    # so that it fills the figure's width rather than a third of it.
    sideways = height > 1.5 * width
    h, v = (z, x) if sideways else (x, z)
    span_h, span_v = (height, width) if sideways else (width, height)
    fig_w = 11.0
    # The axes' height at the figure's width, plus room for the title, labels and colour bar.
    fig_h = max(2.5, min(12.0, 0.85 * fig_w * span_v / span_h + (2.4 if sideways else 1.0)))
    fig, ax = plt.subplots(figsize=(fig_w, fig_h))
    ec = EllipseCollection(2 * r[mobile], 2 * r[mobile], np.zeros(mobile.sum()), units="xy",
                           offsets=np.column_stack([h[mobile], v[mobile]]), transOffset=ax.transData,
                           cmap="inferno", linewidths=0)
    ec.set_array(col[mobile])
    clip = np.percentile(col[mobile], 99.5) if mobile.any() else 1
    ec.set_clim(0, clip)
    ax.add_collection(ec)
    ax.add_collection(EllipseCollection(2 * r[~mobile], 2 * r[~mobile], np.zeros((~mobile).sum()), units="xy",
                                        offsets=np.column_stack([h[~mobile], v[~mobile]]),
                                        transOffset=ax.transData, facecolors="0.55", linewidths=0))
    ax.set_xlim(h.min() - 0.6, h.max() + 0.6)
    ax.set_ylim(v.min() - 0.6, v.max() + 0.6)
    ax.set_aspect("equal")
    ax.set_xlabel("z [d] (height above the driven wall)" if sideways else "x [d]")
    ax.set_ylabel("x [d]" if sideways else "z [d]")
    step = int(snaps[0][9:-4])
    fig.colorbar(ec, ax=ax, label=r"$\sum_j |F_{ij}|$ / mean (clipped at the 99.5th percentile)",
                 extend="max", shrink=0.9, orientation="horizontal" if sideways else "vertical",
                 pad=0.22 if sideways else 0.05, fraction=0.12 if sideways else 0.15)
    ax.set_title(f"Fig. 1 — contact forces soon after the drive starts (step {step})")
    caption = (f"The particle snapshot {snaps[0]} (dem/): each disk drawn to scale, coloured by the sum of its "
               "contact forces' magnitudes over the mobile disks' mean; the colour scale stops at the 99.5th "
               "percentile (the arrow: larger values). Wall disks grey. "
               + ("The column lies on its side: the driven wall is on the left. " if sideways else "")
               + "The strip is periodic in x.")
    out = os.path.join(figdir, "fig1_packing.png")
    fig.savefig(out, dpi=110, bbox_inches="tight")  # (an equal-aspect axes: cropped to what is drawn)
    plt.close(fig)
    return out, caption


# ---------------------------------------------------------------------------------------------
# Fig. 2: E on the cell grid at four phases of one period

def fig_energy(case_dir, figdir):
    from netCDF4 import Dataset
    path = os.path.join(case_dir, "dem", "fields.nc")
    if not os.path.exists(path):
        return None, "no dem/fields.nc"
    with Dataset(path) as ds:
        W = int(ds.getncattr("windows_per_period"))
        # a slab's (system.dimension = 3) cells are columns through its depth: y averages
        slab = "dimension" in ds.ncattrs() and int(ds.getncattr("dimension")) == 3
        E = ds.variables["E"]
        nt = E.shape[0]
        if nt < W:
            return None, "fewer windows than one period"
        t0 = (nt // W - 1) * W  # the last whole period
        period = np.array(E[t0:t0 + W, :, :], dtype=float)
        x = np.array(ds.variables["x"][:])
        zc = np.array(ds.variables["z"][:])
    mean = period.mean(axis=0)
    fluct = period - mean
    lim = np.percentile(np.abs(fluct), 99) or 1.0
    fig, axes = plt.subplots(1, 4, figsize=(13, 4.2), sharey=True)
    for n, ax in enumerate(axes):
        w = n * W // 4
        im = ax.pcolormesh(x, zc, fluct[w], cmap="RdBu_r", vmin=-lim, vmax=lim, shading="nearest")
        ax.set_title(f"phase {n}/4 of a period")
        ax.set_xlabel("x [L]")
    axes[0].set_ylabel("z [L]")
    fig.colorbar(im, ax=axes, label=r"$E - \langle E\rangle_{period}$  [m g d] (clipped)",
                 shrink=0.85, extend="both")
    particle = "sphere" if slab else "disk"
    fig.suptitle(f"Fig. 2 — elastic energy per {particle} on the cell grid, minus its period mean (last period)")
    out = os.path.join(figdir, "fig2_energy.png")
    fig.savefig(out, dpi=110, bbox_inches="tight")
    plt.close(fig)
    caption = (f"dem/fields.nc: the elastic energy per {particle} E, cell means over each sampling window ({W} a period), "
               + ("each cell a column through the slab's depth (a y average), " if slab else "") +
               "in the run's last whole period at four phases, minus that period's mean in each cell, so that the "
               "travelling signal shows. x and z in units of the strip width L; the colour scale is symmetric and "
               "stops at the 99th percentile of |E − mean| (arrows: beyond it).")
    return out, caption


# ---------------------------------------------------------------------------------------------
# Fig. 3 / Fig. 4: profiles

def profile_panel(ax_re, ax_abs, prof, fit, cont, label, colour):
    z, p = prof["z"], prof["p"]
    err = prof.get("err")
    ax_re.plot(z, p.real, ".", ms=3, color=colour, label=f"{label} DEM")
    ax_abs.plot(z, np.abs(p), ".", ms=3, color=colour, label=f"{label} DEM")
    if err is not None:
        ax_re.fill_between(z, p.real - err, p.real + err, color=colour, alpha=0.2, lw=0)
        ax_abs.fill_between(z, np.abs(p) - err, np.abs(p) + err, color=colour, alpha=0.2, lw=0)
    if fit is not None and fit.get("status") == "converged":
        zz = np.linspace(fit["z_range"][0], fit["z_range"][1], 300)
        m = model_curve(fit, zz)
        ax_re.plot(zz, m.real, "-", color=colour, lw=1.2, label=f"{label} {fit['model']} fit")
        ax_abs.plot(zz, np.abs(m), "-", color=colour, lw=1.2, label=f"{label} {fit['model']} fit")
    if cont is not None:
        sel = (cont["z"] >= z.min()) & (cont["z"] <= z.max())
        zc = cont["z"][sel]
        pc = cont["p"][sel] * scale_to(np.interp(zc, z, p.real) + 1j * np.interp(zc, z, p.imag), cont["p"][sel])
        top = cont["meta"].get("top_boundary", "?")
        ax_re.plot(zc, pc.real, "--", color="k", lw=1, label=f"continuum (fitted c, D, {top} top; scaled)")
        ax_abs.plot(zc, np.abs(pc), "--", color="k", lw=1, label="continuum (fitted c, D; scaled)")


def load_case(case_dir):
    fits = read_json(os.path.join(case_dir, "fit", "fit.json"))
    an = os.path.join(case_dir, "analysis")
    profs = {f: read_profile(os.path.join(an, f"profile_{f}.csv")) for f in ("E", "T")}
    cpath = os.path.join(case_dir, "continuum", "analysis", "profile_E.csv")
    cont = read_profile(cpath) if os.path.exists(cpath) else None
    return fits, profs, cont


def fig_profiles(case_dir, figdir):
    fits, profs, cont = load_case(case_dir)
    model = fits["primary"]["model"]
    fig, axes = plt.subplots(2, 2, figsize=(12, 7), sharex=True)
    for col, (field, colour) in enumerate((("E", "C0"), ("T", "C3"))):
        profile_panel(axes[0, col], axes[1, col], profs[field], fits[field].get(model),
                      cont if field == "E" else None, field, colour)
        unit = FIELD_UNITS.get(field, "")
        axes[0, col].set_title(f"{field}: dominant mode P(z)")
        axes[0, col].set_ylabel(f"Re P [{unit}]")
        axes[1, col].set_ylabel(f"|P| [{unit}]")
        axes[1, col].set_xlabel("z [L] from the driven wall")
        axes[0, col].legend(fontsize=7)
        axes[0, col].axhline(0, color="0.8", lw=0.5)
    path = save(fig, figdir, "fig3_profiles.png", "Fig. 3 — dominant Fourier mode of E and T; bands: block standard errors")
    caption = ("analysis/profile_E.csv and profile_T.csv: the complex amplitude P(z) of each field's response at the "
               "drive's (k, ω), phase-locked to the drive and averaged over x and the analysed periods (points), "
               "with its standard error from the blocks of whole periods (bands); the fit fit.json's model with its "
               f"(c, D) over its z range (lines; the {model} model drives the continuum); and, dashed, the continuum "
               "solved with those c and D, scaled to the DEM profile by one complex factor (the continuum's drive "
               "amplitude is arbitrary). z in units of L from the driven wall.")
    return path, caption


# The model scale each field is a number of (fields.nc's granwave_units).
FIELD_UNITS = {"E": "m g d", "T": "(m g d)²", "K": "m g d", "F": "m g", "sxx": "m g/d", "sxz": "m g/d", "szz": "m g/d"}


def fig_cases(study_dir, cases, figdir):
    n = len(cases)
    cols = min(n, 3)
    rows = math.ceil(n / cols)
    fig, axes = plt.subplots(2 * rows, cols, figsize=(4.6 * cols, 5.2 * rows), squeeze=False)
    for i, c in enumerate(cases):
        fits, profs, cont = load_case(c["dir"])
        r, k = 2 * (i // cols), i % cols
        profile_panel(axes[r, k], axes[r + 1, k], profs["E"], fits["E"].get(fits["primary"]["model"]), cont, "E", "C0")
        axes[r, k].set_title(c["name"], fontsize=9)
        axes[r, k].set_ylabel("Re P [m g d]")
        axes[r + 1, k].set_ylabel("|P| [m g d]")
        axes[r + 1, k].set_xlabel("z [L]")
    for j in range(n, rows * cols):
        axes[2 * (j // cols), j % cols].axis("off")
        axes[2 * (j // cols) + 1, j % cols].axis("off")
    axes[0, 0].legend(fontsize=7)
    return save(fig, figdir, "fig4_cases.png", "Fig. 4 — the E profile of every case of the study", dpi=100)


def fig_spectrum(case_dir, figdir):
    from netCDF4 import Dataset
    path = os.path.join(case_dir, "analysis", "spectrum.nc")
    if not os.path.exists(path):
        return None
    with Dataset(path) as ds:
        z = np.array(ds.variables["z"][:])
        kx = np.array(ds.variables["kx"][:])
        om = np.array(ds.variables["omega"][:])
        pw = np.array(ds.variables["power_E"][:], dtype=float)  # (z, kx, omega)
    mid = pw[len(z) // 4: 3 * len(z) // 4].mean(axis=0)
    fig, ax = plt.subplots(figsize=(7, 4.5))
    im = ax.pcolormesh(om, kx, np.log10(mid + mid.max() * 1e-12), shading="nearest", cmap="viridis")
    ax.set_xlabel(r"$\omega$ [$\omega_p$]")
    ax.set_ylabel(r"$k_x$ [1/L]")
    # Only m >= 0 is stored (-m is the conjugate): the axis starts at k = 0, whose row's lower
    # half would otherwise be drawn below it.
    ax.set_ylim(0, kx.max() + (kx[1] - kx[0]) / 2 if len(kx) > 1 else 1)
    ax.set_xlim(om.min(), om.max())
    fig.colorbar(im, ax=ax, label=r"log$_{10}$ power of E [(m g d)²] (mean over the middle half in z)")
    ax.set_title("space-time power spectrum of E (the mean, at ω = 0, included)")
    path = save(fig, figdir, "spectrum.png")
    caption = ("analysis/spectrum.nc: |F(k_m, ω_n)|² of E over the analysed periods, averaged over the middle half "
               "of the strip in z, on a log scale; k_x = 2π m / L for m ≥ 0 (negative m are the conjugates), ω in "
               "units of ω_p. A linear response sits at the drive's (k, ω) and at ω = 0 (the mean); power at other "
               "ω (subharmonics m ω / n, harmonics) is what analysis.json's response spectrum counts.")
    return path, caption


# ---------------------------------------------------------------------------------------------
# A study file's points (study.json "points", "sweep", "dispersion_map"; docs/studies.md)

def model_q(omega, k, c, D):
    """The damped wave's physical root q = -sqrt(omega^2/c^2 - k^2 - i omega/D)."""
    return -np.sqrt((omega / c) ** 2 - k ** 2 - 1j * omega / D + 0j)


def map_model_D(m, omega, k):
    D = m["D0"] * np.power(omega, m.get("beta", 0.0))
    if "gamma" in m:
        D = D * np.power(k / m["k_ref"], m["gamma"])
    return D


def fig_map(st, figdir):
    """Re q and Im q of every point against omega, one series per k, with the constant-D model
    and the AIC's choice; beside it each point's residual in units of its error."""
    m = st.get("dispersion_map")
    if not m or not m.get("points"):
        return None
    pts = m["points"]
    models = {x["D_model"]: x for x in m["models"] if x.get("status") == "converged"}
    shown = [n for n in ("constant", m.get("preferred")) if n in models]
    shown = list(dict.fromkeys(shown))
    ks = sorted({p["k"] for p in pts})
    fig, axes = plt.subplots(2, 2, figsize=(11, 7.5))
    for j, k in enumerate(ks):
        col = f"C{j}"
        sel = [p for p in pts if p["k"] == k]
        om = np.array([p["omega"] for p in sel])
        for ax, part in ((axes[0, 0], "re"), (axes[1, 0], "im")):
            ax.errorbar(om, [p["q_" + part] for p in sel], yerr=[p["q_" + part + "_err"] for p in sel], fmt="o",
                        color=col, capsize=3, label=f"k = {k:.3g} /L (measured)")
        w = np.linspace(0.8 * om.min(), 1.2 * om.max(), 200)
        for name, ls in zip(shown, ("--", "-")):
            mm = models[name]
            q = model_q(w, k, mm["c"], map_model_D(mm, w, k))
            axes[0, 0].plot(w, q.real, ls, color=col, lw=1, label=f"D {name}" if j == 0 else None)
            axes[1, 0].plot(w, q.imag, ls, color=col, lw=1)
    axes[0, 0].set_ylabel("Re q [1/L]")
    axes[1, 0].set_ylabel("Im q [1/L]")
    for ax in axes[:, 0]:
        ax.set_xlabel("ω [ω_p]")
    axes[0, 0].legend(fontsize=7)
    best = models.get(m.get("preferred")) or (models.get("constant"))
    if best:
        oms = sorted({p["omega"] for p in pts})
        for ax, part in ((axes[0, 1], "re"), (axes[1, 1], "im")):
            grid = np.full((len(ks), len(oms)), np.nan)
            for p, r in zip(pts, best["residual_" + part]):
                grid[ks.index(p["k"]), oms.index(p["omega"])] = r
            lim = max(3.0, np.nanmax(np.abs(grid)))
            im = ax.imshow(grid, cmap="RdBu_r", vmin=-lim, vmax=lim, origin="lower", aspect="auto")
            ax.set_xticks(range(len(oms)), [f"{o:.3g}" for o in oms])
            ax.set_yticks(range(len(ks)), [f"{k:.3g}" for k in ks])
            ax.set_xlabel("ω [ω_p]")
            ax.set_ylabel("k [1/L]")
            ax.set_title(f"(measured − model) / error, {'Re' if part == 're' else 'Im'} q, D {best['D_model']}", fontsize=9)
            for (yy, xx), v in np.ndenumerate(grid):
                if np.isfinite(v):
                    ax.text(xx, yy, f"{v:.1f}", ha="center", va="center", fontsize=8)
            fig.colorbar(im, ax=ax)
    return save(fig, figdir, "dispersion_map.png",
                f"Dispersion map: measured q against the damped wave\n(errors: {m['errors']})")


def fig_sweep(st, figdir):
    """c, D, l (and for nu the pressure and contacts, for A the response per unit amplitude and
    where the power lies) against the study's one axis, with their ensemble errors."""
    sw = st.get("sweep")
    if not sw:
        return None
    axis = sw["axis"]
    # A numeric axis is drawn to scale; a categorical one (a choice such as
    # preparation.relaxation) at 0, 1, ... with its values as the ticks.
    categorical = not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in sw["values"])
    x = np.arange(len(sw["values"]), dtype=float) if categorical else np.array(sw["values"], dtype=float)
    panels = [("c", "c [L ω_p]"), ("D", "D [L² ω_p]"), ("l", "l = 3D/c_L [L]")]
    if axis == "system.volume_fraction" or axis.startswith("preparation."):
        panels += [("pressure", "pressure [m g/d]"), ("contacts_per_disk", "contacts per disk")]
    if axis == "drive.amplitude_d":
        panels += [("response_per_amplitude_relative", "response per unit A (rel. to smallest A)")]
    panels += [("drive_power_fraction", "E's power at ω (fraction)")]
    extra = axis == "system.volume_fraction"
    n = len(panels) + (1 if extra else 0)
    cols = 3
    rows = math.ceil(n / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.4 * rows), squeeze=False)
    def arr(key):
        return np.array([np.nan if v is None else v for v in sw.get(key, [None] * len(x))], dtype=float)
    for i, (key, label) in enumerate(panels):
        ax = axes[i // cols, i % cols]
        err = np.nan_to_num(arr(key + "_err")) if key + "_err" in sw else None  # no bar where unknown
        ax.errorbar(x, arr(key), yerr=err, fmt="o" if categorical else "o-", capsize=3)
        ax.set_xlabel(axis)
        if categorical:
            ax.set_xticks(x, [str(v) for v in sw["values"]])
            ax.set_xlim(-0.5, len(x) - 0.5)
        ax.set_ylabel(label)
        if key == "response_per_amplitude_relative":
            ax.axhline(1.0, color="0.6", lw=0.8)
    if extra:
        ax = axes[len(panels) // cols, len(panels) % cols]
        ax.errorbar(arr("pressure"), arr("c"), xerr=np.nan_to_num(arr("pressure_err")), yerr=np.nan_to_num(arr("c_err")),
                    fmt="o", capsize=3)
        ax.set_xlabel("pressure [m g/d]")
        ax.set_ylabel("c [L ω_p]")
        ax.set_title("c against the packing's pressure", fontsize=9)
    for j in range(n, rows * cols):
        axes[j // cols, j % cols].axis("off")
    return save(fig, figdir, "sweep.png", f"One-axis sweep over {axis}: ensemble means ± their standard errors over seeds")


def fig_amplitude_profiles(st, figdir):
    """|P(z)| / A of each amplitude's mean profile: one curve where the response is linear."""
    sw = st.get("sweep")
    if not sw or sw["axis"] != "drive.amplitude_d":
        return None
    fig, ax = plt.subplots(figsize=(7, 4.5))
    drawn = 0
    for p in st["points"]:
        f = (p.get("mean_profile") or {}).get("file")
        if not f or not os.path.exists(f):
            continue
        prof = read_profile(f)
        a = p["parameters"]["drive.amplitude_d"]
        ax.plot(prof["z"], np.abs(prof["p"]) / a, label=f"A = {a:g} d")
        drawn += 1
    if not drawn:
        plt.close(fig)
        return None
    ax.set_xlabel("z [L] from the driven wall")
    ax.set_ylabel("|P| / A [E's units per d]")
    ax.set_yscale("log")
    ax.legend(fontsize=8)
    return save(fig, figdir, "amplitude_profiles.png", "The replicas' mean E profile per unit drive amplitude")


def points_table(st):
    rows = []
    for p in st["points"]:
        e = p["ensemble"]
        par = ", ".join(f"{k} = {v}" for k, v in p["parameters"].items()) or "(base)"
        rows.append([p["name"], html.escape(par), f"{e.get('fitted_replicas', 0)}/{p['replicas']}",
                     fmt(e.get("c"), e.get("c_err")), fmt(e.get("D"), e.get("D_err")),
                     fmt(e.get("l"), e.get("l_err")), fmt(e.get("pressure"), e.get("pressure_err")),
                     fmt(e.get("drive_power_fraction"), e.get("drive_power_fraction_err"), digits=2)])
    return table(["point", "parameters", "fitted/replicas", "c ± over seeds", "D ± over seeds", "l [L]",
                  "pressure [m g/d]", "E's power at ω"], rows)


def value_rows(name, fits, width_d=250.0):
    """One row per field and model. c and D are in the run's model units (length L = width_d);
    the last two columns restate them with the letter's L = 250 d (c ~ 1/L, D ~ 1/L^2)."""
    rows = []
    s = width_d / 250.0
    for field in ("E", "T"):
        for model in ("plane", "two-wave"):
            f = fits[field].get(model)
            if not f:
                continue
            d = f.get("derived")
            q = f"{f['q']['re']:.4g} {f['q']['im']:+.4g}i"
            c, D = (fmt_scaled(f, "c"), fmt_scaled(f, "D")) if d else ("–", "–")  # no (c, D) for this q
            c250, D250 = (fmt(f["c"] * s), fmt(f["D"] * s * s)) if d else ("–", "–")
            d = d or {}
            rows.append([name, field, model, f["status"], q, c, D, c250, D250,
                         fmt(d.get("c_over_c_spring_network")), fmt(d.get("mean_free_path_spring_network_d"), digits=3),
                         fmt(f["residual"]["reduced_chi2"], digits=3),
                         "yes" if fits[field].get("preferred") == model else ""])
    return rows


def table(header, rows):
    h = "<tr>" + "".join(f"<th>{html.escape(x)}</th>" for x in header) + "</tr>" if header else ""
    b = "".join("<tr>" + "".join(f"<td>{html.escape(str(x))}</td>" for x in r) + "</tr>" for r in rows)
    return f"<table>{h}{b}</table>"


def case_width(case_dir):
    """The strip width L [d] of a run (its case.resolved.toml), 250 if unreadable."""
    try:
        import tomllib
        with open(os.path.join(case_dir, "case.resolved.toml"), "rb") as f:
            return float(tomllib.load(f)["system"]["width_d"])
    except Exception:
        return 250.0


HEADER = ["case", "field", "model", "status", "q [1/L]", "c [L ω_p]", "D [L² ω_p]", "c at L = 250 d",
          "D at L = 250 d", "c / c_L", "l [d]", "χ²/dof", "AIC prefers"]
LETTER_ROW = ["the letter (λ = L, 30 Hz)", "E", "plane", "", "", f"≈ {LETTER['c']}", f"≈ {LETTER['D']}",
              f"≈ {LETTER['c']}", f"≈ {LETTER['D']}",
              f"c/c* ≈ {LETTER['c_over_cstar']}", LETTER["l_d"], "", ""]

CSS = """body{font-family:sans-serif;max-width:1200px;margin:2em auto;padding:0 1em;color:#222}
table{border-collapse:collapse;font-size:0.85em;margin:1em 0}td,th{border:1px solid #bbb;padding:3px 7px}
th{background:#eee}img{max-width:100%;border:1px solid #ddd;margin:0.5em 0}figure{margin:1.2em 0}figcaption{color:#444;font-size:0.9em;max-width:60em}.note{color:#555;font-size:0.9em}.warn{color:#a40;font-weight:bold}
code{background:#f4f4f4;padding:0 3px}"""


def figure(src, caption):
    return (f'<figure><img src="{html.escape(src)}" alt="{html.escape(os.path.basename(src))}">'
            f'<figcaption>{html.escape(caption or "")}</figcaption></figure>')


def case_section(case_dir, figdir, rel):
    run = read_json(os.path.join(case_dir, "run.json"))
    fits = read_json(os.path.join(case_dir, "fit", "fit.json"))
    loop = read_json(os.path.join(case_dir, "loop.json")) if os.path.exists(os.path.join(case_dir, "loop.json")) else None
    parts = []
    f1, note1 = fig_packing(case_dir, figdir)
    f2, note2 = fig_energy(case_dir, figdir)
    f3, cap3 = fig_profiles(case_dir, figdir)
    fs, caps = fig_spectrum(case_dir, figdir) or (None, None)
    dem = run.get("dem", {})
    pk = run.get("packing", {})
    facts = [["case file", run.get("case", "")], ["packing", f"{pk.get('file', '')} ({pk.get('source', '')})"],
             ["DEM wall time", fmt(dem.get("wall_seconds"), digits=4) + " s"],
             ["DEM particle-steps/s", fmt(dem.get("particle_steps_per_second"), digits=3)],
             ["threads", run.get("threads", "")], ["granwave", run.get("version", "")]]
    if loop:
        facts.append(["continuum loop", f"given c = {loop['c_in']:.6g}, D = {loop['D_in']:.6g}; fitted back "
                      f"c = {loop['c_out']:.6g}, D = {loop['D_out']:.6g} "
                      f"({loop['relative_difference_c']:.1e}, {loop['relative_difference_D']:.1e} off: "
                      f"{'within' if loop['ok'] else 'NOT within'} 0.5 %)"])
    elif "continuum" in run and "skipped" in run["continuum"]:
        facts.append(["continuum", run["continuum"]["skipped"]])
    response = response_of(case_dir)
    if response:
        sub = response["largest_subharmonic"]
        facts.append(["E's drive mode at ω", f"{100 * response['drive']:.0f} % of its power (middle half of the strip; "
                      f"largest subharmonic {sub['ratio']} ω: {100 * sub['fraction']:.0f} %; analysis.json)"])
    parts.append(table(None, facts))
    parts.append("<h3>Fitted values</h3>")
    prim = fits.get("primary", {})
    pf = fits.get(prim.get("field", "E"), {}).get(prim.get("model", "two-wave"), {})
    if pf.get("summary"):  # granwave's own one-line summary of the fit that drives the continuum
        parts.append(f"<p>{html.escape(prim.get('field', 'E'))} profile, {html.escape(pf['summary'])}</p>")
    parts.append(table(HEADER, value_rows(os.path.basename(os.path.abspath(case_dir)), fits, case_width(case_dir)) + [LETTER_ROW]))
    parts.append(SCALED_NOTE)
    drift = drift_warning(fits)
    if drift:
        parts.append(f'<p class="warn">{html.escape(drift)}</p>')
    if response and response.get("warning"):
        parts.append(f'<p class="warn">E: {html.escape(response["warning"])} (docs/fit.md, "The response spectrum").</p>')
    parts.append('<p class="note">c_L: longitudinal speed of the triangular spring network, '
                 'd·sqrt(9 k_n / 8 m) (the DEM reference for the letter\'s c*); l = 3D / c_L. '
                 'Model units: length L (this strip\'s width), time 1/ω_p (docs/physics.md §2); the '
                 '"at L = 250 d" columns restate c and D with the letter\'s L (c ∝ 1/L, D ∝ 1/L²). '
                 'Errors are statistical (block errors through the fit); a χ²/dof well above 1 '
                 'says the model does not describe the profile within them.</p>')
    # Each figure with its caption (what it shows and from which file); a figure left out says why.
    for f, cap in ((f1, note1), (f2, note2), (f3, cap3), (fs, caps)):
        if f:
            parts.append(figure(f"{rel}/{os.path.basename(f)}", cap))
        elif cap:
            parts.append(f'<p class="note">(figure left out: {html.escape(cap)})</p>')
    return "\n".join(parts)


def main(argv):
    if len(argv) != 2:
        print("usage: report.py RUN_OR_STUDY_DIR", file=sys.stderr)
        return 2
    d = argv[1]
    figdir = os.path.join(d, "figures")
    os.makedirs(figdir, exist_ok=True)
    body = []
    if os.path.exists(os.path.join(d, "study.json")):
        st = read_json(os.path.join(d, "study.json"))
        j = st["joint"]
        title = f"granwave study: {os.path.basename(os.path.abspath(d))}"
        body.append(f"<h1>{html.escape(title)}</h1>")
        body.append(f"<p>Joint {j['model']} fit of the E profiles of {len(st['cases'])} cases: {html.escape(j['message'])}; "
                    f"c = {fmt_scaled(j, 'c')}, D = {fmt_scaled(j, 'D')} (letter: c ≈ {LETTER['c']}, "
                    f"D ≈ {LETTER['D']}); χ²/dof {fmt(j.get('reduced_chi2'), digits=3)}.</p>")
        jp = st.get("joint_d_power")
        if jp:
            body.append(f"<p>With D = D0 ω^β (ω in ω_p): {html.escape(jp['message'])}; c = {fmt_scaled(jp, 'c')}, "
                        f"D0 = {fmt_scaled(jp, 'D0')}, β = {fmt_scaled(jp, 'beta')}; "
                        f"χ²/dof {fmt(jp.get('reduced_chi2'), digits=3)}.</p>")
        if st.get("missing"):
            body.append(f'<p class="warn">Gathered while {len(st["missing"])} runs are not finished: '
                        f'{html.escape(", ".join(st["missing"]))}. Every number below is of the finished runs '
                        'only; granwave report gathers again.</p>')
        rows = []
        failed = [c["name"] for c in st["cases"] if not os.path.exists(os.path.join(c["dir"], "fit", "fit.json"))]
        st["cases"] = [c for c in st["cases"] if c["name"] not in failed]
        if failed:
            body.append(f'<p class="warn">Runs that failed before their fit, left out: {html.escape(", ".join(failed))} '
                        '(each run\'s granwave.log or the study\'s output says why).</p>')
        for c in st["cases"]:
            rows += value_rows(c["name"], read_json(os.path.join(c["dir"], "fit", "fit.json")), case_width(c["dir"]))
        body.append(table(HEADER, rows + [LETTER_ROW]))
        body.append(SCALED_NOTE)
        if st.get("points"):
            body.append("<h2>Points</h2><p>Each point's mean over its seeds (each seed its own packing) and the "
                        "standard error of that mean: the error that covers another packing. Multiply by t68 "
                        "(study.json) for a 68 % interval at few seeds.</p>")
            body.append(points_table(st))
            m = st.get("dispersion_map")
            if m:
                pm = [x for x in m["models"] if x.get("D_model") == m.get("preferred")]
                if pm:
                    x = pm[0]
                    extra = "".join(f", {k} = {fmt(x[k], x.get(k + '_err'))}" for k in ("beta", "gamma") if k in x)
                    body.append(f"<p>Dispersion map: the AIC prefers D {html.escape(x['D_model'])}: c = "
                                f"{fmt(x['c'], x['c_err'])}, D0 = {fmt(x['D0'], x['D0_err'])}{extra}; χ²/dof "
                                f"{fmt(x['reduced_chi2'], digits=3)} (errors × {fmt(x['misfit_scale'], digits=3)} "
                                "where above 1).</p>")
            captions = (
                "study.json dispersion_map: each point's measured Re q and Im q (ensemble mean ± its standard error "
                "over the seeds) against ω, one colour per k, with the damped wave of the study's joint (c, D) and of "
                "D = D0 ω^β (lines); below, each point's residual in units of its ensemble error.",
                "study.json points: the fitted c, D and l = 3D/c_L of each point of the sweep, ensemble means ± their "
                "standard errors over the seeds (the error that covers another packing); for ν also the packing's "
                "pressure and contacts per disk, and c against the pressure.",
                "study.json points: the replicas' mean E profile |P|(z) divided by the drive amplitude A, per amplitude: "
                "where the curves lie on one another the response is linear in A.")
            for f, cap in zip((fig_map(st, figdir), fig_sweep(st, figdir), fig_amplitude_profiles(st, figdir)), captions):
                if f:
                    body.append(figure(f"figures/{os.path.basename(f)}", cap))
        body.append(figure(f"figures/{os.path.basename(fig_cases(d, st['cases'], figdir))}",
                           "Each case's E profile: the DEM's dominant mode (points, block-error bands), its fit (line) "
                           "and the continuum with the fitted (c, D), scaled (dashed); units of Fig. 3."))
        for c in st["cases"]:
            sub = os.path.join(figdir, c["name"])
            os.makedirs(sub, exist_ok=True)
            body.append(f"<h2>{html.escape(c['name'])}</h2>")
            body.append(case_section(c["dir"], sub, f"figures/{c['name']}"))
    elif os.path.exists(os.path.join(d, "run.json")):
        title = f"granwave run: {os.path.basename(os.path.abspath(d))}"
        body.append(f"<h1>{html.escape(title)}</h1>")
        body.append(case_section(d, figdir, "figures"))
    else:
        raise BadRun(f"{d}: neither run.json nor study.json")
    page = (f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>{html.escape(title)}</title>"
            f"<style>{CSS}</style></head><body>{''.join(body)}</body></html>\n")
    tmp = os.path.join(d, ".report.html.tmp")
    with open(tmp, "w") as f:
        f.write(page)
    os.replace(tmp, os.path.join(d, "report.html"))
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main(sys.argv))
    except BadRun as e:
        print(f"report.py: {e}", file=sys.stderr)
        sys.exit(2)
