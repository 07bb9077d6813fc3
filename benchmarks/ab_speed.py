"""The speed benchmarks of two installs of leafspring side by side, in one run: before and after a change.

    python benchmarks/ab_speed.py --before OLD/.venv/bin/python OLD --after .venv/bin/python . [--rounds 6]

``--before PYTHON REPO`` and ``--after PYTHON REPO``: an interpreter with that checkout installed and the
checkout itself (each runs its own copy of the benchmark scripts, so a script that imports a module by a name
the change moved runs as that code's users run it). Each round runs ``bench_kernel.py --quick``,
``bench_contact.py`` and ``bench_ride.py`` once for each side, alternating, the order reversed every other round
(before, after, after, before, ...), so a drift of the machine's speed hits both sides alike; every figure is the median over the rounds of what
the script reports (each itself a median of its repetitions). The table gives, per script, the figures of
leafspring's own code (not its baselines): before, after and their ratio.

Writes ``benchmarks/results/layout_speed.md`` (``--out`` to change it; ``kernel_speed.md`` holds the run for the
beam element's chord angle).
"""
from __future__ import annotations

import argparse
import datetime
import os
import platform
import statistics
import subprocess
import tempfile
from pathlib import Path

from _table import alternate, emit

RESULTS = ("layout_speed.md", "kernel_speed.md")
# script, its arguments, how many leading columns name a row, the columns reported (header text), their unit,
# higher is faster
SCRIPTS = (
    ("bench_kernel.py", ["--quick"], 1, ("kernel numba", "step numba"), "M element-updates/s (CPU)", True),
    ("bench_contact.py", [], 1, ("per call, CPU [us]",), "us per step (CPU)", False),
    ("bench_ride.py", ["--repeats", "5"], 3, ("kernel RTF (CPU)", "simulate() RTF (CPU)"), "x real time (CPU)", True),
)


def _number(cell: str):
    c = cell.strip().replace("*", "").rstrip("x").replace(",", "")
    try:
        return float(c)
    except ValueError:
        return None


def parse_table(text: str) -> tuple[list[str], list[list[str]]]:
    """(header, rows) of the first markdown table in ``text`` with a header row."""
    lines = [ln.strip() for ln in text.splitlines()]
    for i in range(len(lines) - 1):
        if lines[i].startswith("|") and set(lines[i + 1].replace("|", "").strip()) <= set("-: "):
            header = [c.strip() for c in lines[i].strip("|").split("|")]
            rows = []
            for ln in lines[i + 2:]:
                if not ln.startswith("|"):
                    break
                rows.append([c.strip() for c in ln.strip("|").split("|")])
            return header, rows
    raise ValueError("no table found")


def figures(text: str, n_label: int, columns) -> dict:
    """{(row label, column): value} of the chosen columns; the row label is the row's first ``n_label`` cells."""
    header, rows = parse_table(text)
    idx = [header.index(c) for c in columns]
    out = {}
    for r in rows:
        label = " / ".join(r[:n_label])
        for c, j in zip(columns, idx):
            v = _number(r[j])
            if v is not None:
                out[(label, c)] = v
    return out


def run_script(python, repo, script, args) -> str:
    with tempfile.TemporaryDirectory() as d:
        out = os.path.join(d, "table.md")
        subprocess.run([python, str(Path(repo) / "benchmarks" / script), *args, "--out", out], check=True,
                       cwd=repo, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        return Path(out).read_text()


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--before", nargs=2, metavar=("PYTHON", "REPO"), required=True)
    ap.add_argument("--after", nargs=2, metavar=("PYTHON", "REPO"), required=True)
    ap.add_argument("--rounds", type=int, default=6)
    ap.add_argument("--out", default=str(Path(__file__).parent / "results" / RESULTS[0]))
    args = ap.parse_args()
    sides = {"before": args.before, "after": args.after}
    got = {(s, side): [] for s, *_ in SCRIPTS for side in sides}
    load0 = os.getloadavg()[0]
    total = args.rounds * len(SCRIPTS) * 2
    k = 0
    for r in range(args.rounds):
        for script, sargs, n_label, cols, _, _ in SCRIPTS:
            for side in alternate(sides, r):
                py, repo = sides[side]
                k += 1
                print(f"[{k}/{total}] round {r + 1}: {script} ({side}) ...", flush=True)
                got[(script, side)].append(figures(run_script(py, repo, script, sargs), n_label, cols))
    load1 = os.getloadavg()[0]
    lines = ["# Speed before and after a change, one run (the benchmark scripts of both installs, alternating)", "",
             f"{datetime.datetime.now():%Y-%m-%d %H:%M}, {platform.machine()}, {os.cpu_count()} cores, load average "
             f"{load0:.1f} at start, {load1:.1f} at the end; before: `{args.before[1]}`, after: `{args.after[1]}`; "
             f"medians over {args.rounds} rounds.", ""]
    worst = []
    for script, _, _, cols, unit, higher in SCRIPTS:
        lines += [f"## {script}", "", f"| case | figure ({unit}) | before | after | after / before |",
                  "|---|---|---:|---:|---:|"]
        keys = got[(script, "before")][0].keys()
        for key in keys:
            b = statistics.median(g[key] for g in got[(script, "before")] if key in g)
            a = statistics.median(g[key] for g in got[(script, "after")] if key in g)
            ratio = a / b if b else float("nan")
            worst.append((ratio if higher else 1.0 / ratio, script, key))
            lines.append(f"| {key[0]} | {key[1]} | {b:.4g} | {a:.4g} | {ratio:.3f} |")
        lines.append("")
    lo = min(worst)
    hi = max(worst)
    lines.append(f"Speed after / before (above 1: faster after) from {lo[0]:.3f} ({lo[1]}, {lo[2][0]}, {lo[2][1]}) "
                 f"to {hi[0]:.3f} ({hi[1]}, {hi[2][0]}, {hi[2][1]}).")
    emit(lines, args.out)


if __name__ == "__main__":
    main()
