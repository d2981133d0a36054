#!/usr/bin/env python3
"""The side-by-side runs with LAMMPS as one Markdown table, from their records.

Reads every bench/results/dem-vs-lammps-<stamp>.csv that bench/dem_vs_lammps.sh wrote (the
same columns since the first), in time order, with the notes of
bench/results/dem-vs-lammps-notes.tsv (stamp, tab, what changed or how loaded the machine was; REPS
where it was not 3),
and prints one row per run: LAMMPS' own one-rank range at 40,000 disks (the record of how
loaded the machine was), the medians of the run-by-run ratios granwave / LAMMPS on one
worker (each granwave run against the LAMMPS run just before it, as the script's summary
computes them; on two workers at 40,000 disks too), granwave's best one- and two-thread rates
at 40,000 disks and their ratio, and, for runs that also timed granwave's one thread on the
other CPU (code granwave_other_cpu, since 20261217-1133), the median of two threads against
the two CPUs' one-thread rates added, repeat by repeat: the parallel efficiency, which
2 threads / 1 thread equals twice only when the two CPUs are equally fast; and, for runs that
also made two one-thread runs at once after each two-thread run (code granwave_pair, since
20261217-1201), the median of two threads against those two runs' rates added: the same
efficiency against what the two CPUs did together at that moment.

    python3 bench/speed_table.py [--since STAMP] [--last K]

bench/results/dem-vs-lammps/README.md holds its output between the markers
<!-- speed-table:begin --> and <!-- speed-table:end --> (docs/results.md the last row, the
README the last four); `--update FILE` rewrites that part
of FILE in place, `--check FILE` exits 1 if that part is not what --update would write (a
test: tests/CMakeLists.txt, docs.speed_tables_current).
"""
import argparse
import csv
import glob
import os
import re
import statistics
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
RESULTS = os.path.join(HERE, "results")
STAMP = re.compile(r"dem-vs-lammps-(\d{8})(?:-(\d{4}))?\.csv$")
BEGIN, END = "<!-- speed-table:begin -->", "<!-- speed-table:end -->"


def runs():
    found = []
    for path in glob.glob(os.path.join(RESULTS, "dem-vs-lammps-*.csv")):
        m = STAMP.search(os.path.basename(path))
        if not m:  # the named one-off runs (-rebuild, -event-kick, ...) are not in the series
            continue
        day, hhmm = m.group(1), m.group(2)
        stamp = day + ("-" + hhmm if hhmm else "")
        found.append(((day, hhmm or ""), stamp, path))
    return [(stamp, path) for _, stamp, path in sorted(found)]


def read(path):
    rows, revision = [], ""
    with open(path) as f:
        lines = f.read().splitlines()
    for line in lines:
        if line.startswith("#") and "revision" in line:
            revision = line.rsplit("revision", 1)[1].strip()
    for r in csv.reader(lines):
        if r and r[0] in ("granwave", "lammps", "granwave_other_cpu", "granwave_pair"):
            code, n, w, rep, _steps, _t, ps = r
            rows.append((code, int(n), int(w), int(rep), float(ps)))
    return revision, rows


def rates(rows, code, n, w):
    """{repeat: particle-steps/s} of one code's runs at n disks on w workers."""
    return {rep: ps for c, nn, ww, rep, ps in rows if c == code and nn == n and ww == w}


def ratios(rows, n, w):
    """Each granwave run against the LAMMPS run just before it (same repeat), sorted."""
    g, l = rates(rows, "granwave", n, w), rates(rows, "lammps", n, w)
    return sorted(g[r] / l[r] for r in l if r in g)


def efficiencies(rows, n):
    """Two threads against the two CPUs' one-thread rates added, repeat by repeat, sorted."""
    one, other, two = rates(rows, "granwave", n, 1), rates(rows, "granwave_other_cpu", n, 1), rates(rows, "granwave", n, 2)
    return sorted(two[r] / (one[r] + other[r]) for r in two if r in one and r in other)


def at_once_ratios(rows, n):
    """Two threads against the two one-thread runs at once after them, repeat by repeat, sorted."""
    two, pair = rates(rows, "granwave", n, 2), rates(rows, "granwave_pair", n, 2)
    return sorted(two[r] / pair[r] for r in two if r in pair)


def median(v):
    return statistics.median(v) if v else None


def median_ratio(rows, n, w):
    return median(ratios(rows, n, w))


def efficiency(rows, n):
    return median(efficiencies(rows, n))


def at_once(rows, n):
    return median(at_once_ratios(rows, n))


def best(rows, code, n, w):
    v = rates(rows, code, n, w).values()
    return max(v) if v else None


def reps_note(rows):
    reps = max(rep for c, *_, rep, _ in rows if c == "lammps")
    return "" if reps == 3 else f"REPS={reps}"


def notes():
    path = os.path.join(RESULTS, "dem-vs-lammps-notes.tsv")
    out = {}
    if os.path.exists(path):
        for line in open(path):
            if line.strip() and not line.startswith("#"):
                stamp, _, text = line.rstrip("\n").partition("\t")
                out[stamp] = text
    return out


def fmt(x, spec):
    return "–" if x is None else format(x, spec)


def table(since=None, last=None):
    note = notes()
    selected = [(s, p) for s, p in runs() if since is None or s >= since]
    if last:
        selected = selected[-last:]
    lines = [
        "| run | revision | LAMMPS 1 rank, 40,000 [1e6/s] | 1 thread / 1 rank, 10,000 | 1 thread / 1 rank, 40,000 "
        "| 2 threads / 2 ranks, 40,000 | granwave 1 thread, 40,000 [1e7/s] | granwave 2 threads, 40,000 [1e7/s] "
        "| 2 threads / 1, 40,000 | 2 threads / (1 on each CPU), 40,000 | 2 threads / two 1-thread runs at once, 40,000 | notes |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for stamp, path in selected:
        rev, rows = read(path)
        lam = sorted(ps for c, n, w, _, ps in rows if c == "lammps" and n == 40000 and w == 1)
        g1, g2 = best(rows, "granwave", 40000, 1), best(rows, "granwave", 40000, 2)
        lines.append(
            f"| `{stamp}` | `{rev}` | {lam[0] / 1e6:.2f}–{lam[-1] / 1e6:.2f} | {fmt(median_ratio(rows, 10000, 1), '.2f')}× "
            f"| {fmt(median_ratio(rows, 40000, 1), '.2f')}× | {fmt(median_ratio(rows, 40000, 2), '.2f')}× "
            f"| {fmt(g1 and g1 / 1e7, '.2f')} | {fmt(g2 and g2 / 1e7, '.2f')} "
            f"| {fmt(g1 and g2 and g2 / g1, '.2f')}× | {fmt(efficiency(rows, 40000), '.2f')} | {fmt(at_once(rows, 40000), '.2f')} | {'; '.join(t for t in (reps_note(rows), note.get(stamp, '')) if t)} |"
        )
    return "\n".join(lines)


def write_part(path, text, check, begin=BEGIN, end=END, how="python3 bench/speed_table.py"):
    """FILE's part between the markers: rewritten with text (to a temporary file, then
    renamed: nothing half-written), or with check, exit 1 unless it is text already."""
    whole = open(path).read()
    if begin not in whole or end not in whole:
        sys.exit(f"{how.split()[-1]}: {path} has no {begin} ... {end} part")
    head, rest = whole.split(begin, 1)
    old, tail = rest.split(end, 1)
    if check:
        if old != "\n" + text + "\n":
            sys.exit(f"{how.split()[-1]}: {path}'s table is not that of the records in bench/results/; "
                     f"update it with: {how} --update {path}")
        return
    with open(path + ".part", "w") as f:
        f.write(head + begin + "\n" + text + "\n" + end + tail)
    os.replace(path + ".part", path)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--since", help="the first run's stamp, e.g. 20261216-1507")
    ap.add_argument("--last", type=int, help="only the last K runs")
    ap.add_argument("--update", metavar="FILE", help="rewrite FILE's part between the markers")
    ap.add_argument("--check", metavar="FILE", help="exit 1 unless FILE's part between the markers is current")
    a = ap.parse_args()
    t = table(a.since, a.last)
    if not (a.update or a.check):
        print(t)
        return
    opts = "".join(f" --{k} {v}" for k, v in (("since", a.since), ("last", a.last)) if v)
    write_part(a.update or a.check, t, bool(a.check), how="python3 bench/speed_table.py" + opts)

if __name__ == "__main__":
    main()
