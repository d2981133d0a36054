#!/usr/bin/python3
"""The state a preparation reached, from its packing files (granwave's .gwp): pressure and
contacts per disk as the preparation recorded them, and the normal contact-force distribution
recomputed from the overlaps (f = kn overlap: the elastic part; the packings are relaxed, so
the damping part is negligible), normalised by its mean: the fraction of contacts above 2
and 3 times the mean and the quartiles. Walls' contacts count as in the pressure.

  bench/packing_stats.py [--kn 4000] A.gwp [B.gwp ...]       one row per packing (markdown)
  bench/packing_stats.py --pair A1.gwp,B1.gwp A2.gwp,B2.gwp  also each B minus its A, paired,
                                                            with mean +- standard error
"""
import argparse
import json
import os
import sys

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "examples"))
import own_fields  # noqa: E402


def read_gwp(path):
    with open(path, "rb") as f:
        magic = f.readline().decode().strip()
        if not magic.startswith("granwave-packing"):
            raise SystemExit(f"{path}: not a granwave packing (first line {magic!r})")
        head = json.loads(f.readline())
        n = head["count"]
        species = np.frombuffer(f.read(n), dtype=np.uint8)
        arrays = [np.frombuffer(f.read(8 * n), dtype="<f8") for _ in range(6)]
    radius, x, z, _vx, _vz, _w = arrays
    return head, species, radius, x, z


def stats(path, kn):
    head, species, radius, x, z = read_gwp(path)
    i, j, overlap = own_fields.contacts(x, z, radius, head["width"])
    mobile = species == 0
    keep = mobile[i] | mobile[j]  # wall-wall pairs are no contacts of the packing
    f = kn * overlap[keep]
    fn = f / f.mean()
    q1, q2, q3 = np.percentile(fn, [25, 50, 75])
    return {
        "file": path, "seed": head["seed"], "pressure": head["pressure"],
        "contacts": head["mean_contacts"], "relaxation_steps": head["relaxation_steps"],
        "above2": float(np.mean(fn > 2)), "above3": float(np.mean(fn > 3)),
        "q1": q1, "median": q2, "q3": q3, "mean_force": float(f.mean()),
    }


COLUMNS = [("seed", "%d"), ("pressure", "%.2f"), ("contacts", "%.3f"), ("relaxation_steps", "%d"),
           ("mean_force", "%.3f"), ("above2", "%.4f"), ("above3", "%.4f"), ("q1", "%.3f"),
           ("median", "%.3f"), ("q3", "%.3f")]


def row(s):
    return "| " + " | ".join(fmt % s[k] for k, fmt in COLUMNS) + " | " + os.path.basename(os.path.dirname(s["file"])) + " |"


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--kn", type=float, default=4000.0, help="normal stiffness [m g/d] (default: %(default)s)")
    ap.add_argument("--pair", action="store_true", help="arguments are A,B pairs: also B - A per pair")
    ap.add_argument("files", nargs="+")
    a = ap.parse_args()
    print("| " + " | ".join(k for k, _ in COLUMNS) + " | folder |")
    print("|" + "---|" * (len(COLUMNS) + 1))
    if not a.pair:
        for f in a.files:
            print(row(stats(f, a.kn)))
        return
    diffs = {k: [] for k, _ in COLUMNS[1:]}
    for p in a.files:
        sa, sb = (stats(f, a.kn) for f in p.split(","))
        print(row(sa))
        print(row(sb))
        for k in diffs:
            diffs[k].append(sb[k] / sa[k] - 1 if k in ("pressure", "mean_force", "relaxation_steps") else sb[k] - sa[k])
    print()
    print("Paired B - A over %d packings (mean +- standard error; relative for pressure, mean force and steps):" % len(a.files))
    for k, v in diffs.items():
        v = np.array(v)
        se = v.std(ddof=1) / np.sqrt(len(v)) if len(v) > 1 else float("nan")
        print("- %s: %+.4g +- %.2g" % (k, v.mean(), se))


if __name__ == "__main__":
    main()
