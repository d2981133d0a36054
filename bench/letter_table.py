#!/usr/bin/env python3
"""The recorded letter runs (bench/letter_run.sh) as one Markdown table, from their records.

Reads every bench/results/letter-fig3-run-<stamp>/ (run.json, run.log with /usr/bin/time -v,
rss-by-stage.txt where the run has one), in time order, and prints one row per run: the
revision, the wall time end to end, the preparation and the driven run (seconds, and the
driven run's particle-steps per second), the driven stage's and the whole run's peak
resident size, and the c and D the E profile's fit gave (the continuum's input).

    python3 bench/letter_table.py [--last K] [--update FILE | --check FILE]

bench/results/letter-fig3-runs/README.md holds every run between <!-- letter-table:begin -->
and <!-- letter-table:end -->, docs/results.md the last one (--last 1); --update and --check
as in bench/speed_table.py (a test: tests/CMakeLists.txt, docs.speed_tables_current).
"""
import argparse
import glob
import json
import os
import re

from speed_table import RESULTS, write_part

BEGIN, END = "<!-- letter-table:begin -->", "<!-- letter-table:end -->"
STAMP = re.compile(r"letter-fig3-run-(\d{8})(?:-(\d{4}))?([a-z]?)(?:-(\d+))?$")  # -2: a second in that minute


def runs():
    found = []
    for d in glob.glob(os.path.join(RESULTS, "letter-fig3-run-*")):
        m = STAMP.search(os.path.basename(d))
        if m and os.path.isdir(d) and os.path.exists(os.path.join(d, "run.json")):
            # a day's lettered runs (b, c, ...) came before its runs stamped with a time
            found.append(((m.group(1), m.group(2) or "", m.group(3), int(m.group(4) or 1)), os.path.basename(d), d))
    return [(name, d) for _, name, d in sorted(found)]


def time_v(log):
    elapsed = peak = None
    for line in open(log, errors="replace"):
        if "Elapsed (wall clock) time" in line:
            elapsed = line.rsplit(": ", 1)[1].strip()
        elif "Maximum resident set size (kbytes)" in line:
            peak = int(line.rsplit(":", 1)[1]) / 1024
    return elapsed, peak


def driven_peak(d):
    """The driven stage's peak [MB]: the polls while the DEM's folder is there and the
    analysis' is not (rss-by-stage.txt), or None."""
    path = os.path.join(d, "rss-by-stage.txt")
    if not os.path.exists(path):
        return None
    peaks = []
    for line in open(path):
        f = line.split()
        if line.startswith("#") or len(f) < 4:
            continue
        folders = f[3].split(",")
        if "dem" in folders and "analysis" not in folders:
            peaks.append(float(f[2]))
    return max(peaks) if peaks else None


def table(last=None):
    lines = [
        "| run | revision | end to end | preparation [s] | driven run [s] | driven [1e7 particle-steps/s] "
        "| driven stage peak [MiB] | whole run peak [MiB] | c (E, two-wave) | D |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for name, d in runs()[-last if last else 0:]:
        r = json.load(open(os.path.join(d, "run.json")))
        rev = re.search(r"rev ([0-9a-f]+(?:-dirty)?)", r.get("version", ""))
        pk, dem, cont = r.get("packing", {}), r.get("dem", {}), r.get("continuum", {})
        prep = f"{pk['wall_seconds']:.1f}" if pk.get("source") == "prepared" else "cached"
        elapsed, peak = time_v(os.path.join(d, "run.log"))
        dp = driven_peak(d)
        lines.append(
            f"| `{name.replace('letter-fig3-run-', '')}` | `{rev.group(1)[:7] if rev else '?'}` | {elapsed or '–'} | {prep} "
            f"| {dem['wall_seconds']:.1f} | {dem['particle_steps_per_second'] / 1e7:.2f} "
            f"| {'–' if dp is None else f'{dp:.1f}'} | {'–' if peak is None else f'{peak:.0f}'} "
            f"| {cont.get('c', float('nan')):.6f} | {cont.get('D', float('nan')):.6f} |"
        )
    return "\n".join(lines)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--update", metavar="FILE", help="rewrite FILE's part between the markers")
    ap.add_argument("--check", metavar="FILE", help="exit 1 unless FILE's part between the markers is current")
    ap.add_argument("--last", type=int, help="only the last K runs")
    a = ap.parse_args()
    t = table(a.last)
    if not (a.update or a.check):
        print(t)
        return
    write_part(a.update or a.check, t, bool(a.check), BEGIN, END,
               "python3 bench/letter_table.py" + (f" --last {a.last}" if a.last else ""))


if __name__ == "__main__":
    main()
