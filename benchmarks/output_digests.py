"""Outputs of the user's commands, file by file: SHA-256 of everything each command writes, and two such sets compared.

A change that must not alter any result (a moved module, a renamed package, a refactor of a kernel that keeps
its arithmetic) is checked by running this script with the code before and after it and comparing the two
digest sets::

    python benchmarks/output_digests.py --out /tmp/before     # with the old code installed
    python benchmarks/output_digests.py --out /tmp/after      # with the new code installed
    python benchmarks/output_digests.py --compare /tmp/before /tmp/after

The commands run on the default spring, each into its own folder: ``static``, ``cyclic`` (5 Hz, 5 mm),
``impact``, README's main job (a 4 x 2 ``sweep``), the default ``ride`` on its surfaces, and the diagnosis of the worked example
(``make-campaign`` of a friction coefficient 0.4 with noise, ``diagnose --model surrogate``, as
``docs/examples/plot_3_campaign_diagnosis.py`` runs them). Each command runs once to warm numba's cache,
then again into the folder that is digested (a process that compiles a kernel and one that loads it from the
cache can differ in an energy-balance figure's last bits). What the commands print is not digested; the
wall time of each is (in ``digests.json``), not compared.

``--compare`` writes ``benchmarks/results/layout_outputs.md``: one row per command, the files that differ.
"""
from __future__ import annotations

import argparse
import hashlib
import json
import shutil
import subprocess
import sys
import time
from pathlib import Path

from _table import emit

RESULTS = ("layout_outputs.md",)
LEAFSPRING = [sys.executable, "-c", "import sys; from leafspring.cli import main; sys.exit(main())"]
# (name, arguments; OUT is the command's folder, SWEEP the sweep's folder, CAMPAIGN the campaign's)
COMMANDS = (
    ("static", ["static", "--out", "OUT"]),
    ("cyclic", ["cyclic", "--amplitude", "0.005", "--frequency", "5", "--out", "OUT"]),
    ("impact", ["impact", "--out", "OUT"]),
    ("sweep", ["sweep", "--amplitudes", "0.00005", "0.0004", "0.0012", "0.02", "--frequencies", "0.7", "6",
               "--force-channel", "supports", "--out", "OUT"]),
    ("ride", ["ride", "--surfaces", "SWEEP", "--out", "OUT"]),
    ("make-campaign", ["make-campaign", "--effect", "friction_coefficient", "--param", "0.4", "--noise", "0.002",
                       "--grid", "small", "--model", "surrogate", "--out", "OUT"]),
    ("diagnose", ["diagnose", "CAMPAIGN", "--model", "surrogate", "--calibrated-spring", "OUT/calibrated.toml",
                  "--out", "OUT"]),
)


def _args(args, out, root):
    rep = {"OUT": str(out), "SWEEP": str(root / "sweep"), "CAMPAIGN": str(root / "make-campaign")}
    return [a.replace("OUT", rep["OUT"]) if a.startswith("OUT") else rep.get(a, a) for a in args]


def digest_folder(folder: Path) -> dict:
    """{relative path: sha256} of every file under ``folder``."""
    return {str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.rglob("*")) if p.is_file()}


def run_all(root: Path) -> dict:
    root.mkdir(parents=True, exist_ok=True)
    out = {}
    for k, (name, args) in enumerate(COMMANDS):
        for stage in ("warm", "digested"):
            folder = root / name if stage == "digested" else root / "_warm" / name
            shutil.rmtree(folder, ignore_errors=True)
            base = root if stage == "digested" else root / "_warm"
            if name in ("ride", "diagnose") and stage == "warm":
                base = root  # their inputs are the digested sweep and campaign, made before them
            print(f"[{k + 1}/{len(COMMANDS)}] {name} ({stage}) ...", flush=True)
            t0 = time.perf_counter()
            subprocess.run(LEAFSPRING + _args(args, folder, base), check=True, stdout=subprocess.DEVNULL,
                           stderr=subprocess.DEVNULL)
            wall = time.perf_counter() - t0
        label = root / f"{name}.label.json"  # make-campaign writes its label beside the campaign folder
        files = digest_folder(root / name)
        if label.exists():
            files["../" + label.name] = hashlib.sha256(label.read_bytes()).hexdigest()
        out[name] = {"wall_s": round(wall, 2), "files": files}
    shutil.rmtree(root / "_warm", ignore_errors=True)
    (root / "digests.json").write_text(json.dumps(out, indent=1, sort_keys=True) + "\n")
    return out


#: what a run records of itself, not of the spring: its wall and CPU times and when it finished
VOLATILE = frozenset({"elapsed_s", "wall_time_s", "cpu_time_s", "real_time_factor", "kernel_wall_time_s",
                      "kernel_cpu_time_s", "kernel_real_time_factor", "finished_utc", "median_point_wall_time_s"})


def _normalised(path: Path, root: Path):
    """A file's content with the run's folder written as <RUN> and, in JSON, the VOLATILE keys left out."""
    text = path.read_text(errors="replace").replace(str(root), "<RUN>")
    if path.suffix == ".json":
        def strip(o):
            if isinstance(o, dict):
                return {k: strip(v) for k, v in o.items() if k not in VOLATILE}
            if isinstance(o, list):
                return [strip(v) for v in o]
            return o
        return strip(json.loads(text))
    return text


def compare(a: Path, b: Path) -> list[str]:
    da = json.loads((a / "digests.json").read_text())
    db = json.loads((b / "digests.json").read_text())
    lines = ["# Outputs of the user's commands, file by file: before and after a change", "",
             f"`{a}` against `{b}` (SHA-256 of every file each command writes; `benchmarks/output_digests.py`). "
             "A file whose bytes differ is compared once more with the run's folder written as <RUN> and, in "
             f"JSON, the run's own timings left out ({', '.join(sorted(VOLATILE))}).", "",
             "| command | files | identical bytes | identical but for the run's folder and timings | differ |",
             "|---|---:|---:|---:|---|"]
    total = 0
    for name, _ in COMMANDS:
        fa, fb = da[name]["files"], db[name]["files"]
        names = sorted(set(fa) | set(fb))
        diff = [n for n in names if fa.get(n) != fb.get(n)]
        real = [n for n in diff if n not in fa or n not in fb
                or _normalised(a / name / n, a) != _normalised(b / name / n, b)]
        total += len(real)
        lines.append(f"| {name} | {len(names)} | {len(names) - len(diff)} | {len(diff) - len(real)} | "
                     f"{', '.join(real) or '-'} |")
    lines += ["", f"Files that differ: {total}."]
    return lines


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, help="folder to run the commands in and write digests.json to")
    ap.add_argument("--compare", type=Path, nargs=2, metavar=("BEFORE", "AFTER"),
                    help="compare two folders written by --out")
    args = ap.parse_args()
    if args.compare:
        emit(compare(*args.compare), Path(__file__).parent / "results" / RESULTS[0])
    elif args.out:
        res = run_all(args.out)
        print(json.dumps({k: len(v["files"]) for k, v in res.items()}))
    else:
        ap.error("give --out DIR or --compare BEFORE AFTER")


if __name__ == "__main__":
    main()
