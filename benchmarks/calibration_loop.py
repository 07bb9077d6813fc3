"""Does calibration close the loop? CalculiX at mu != 0.3 -> diagnose -> calibrated FE against CalculiX.

The calibrated spring's FE loops against the same CalculiX loops. Not a test; run::

    python benchmarks/calibration_loop.py --mu 0.4 [--amplitudes 5,10,15] [--out results/calibration_mu0.4]

A campaign is built from the CalculiX records at ``--mu`` (static path and the loops at ``--amplitudes``, as
in ``bench_gap_independent.py``, noise 2e-5 m and 50 N), written without label, and diagnosed with
``leafspring diagnose --calibrated-spring``; the calibrated spring's cyclic S = F0/x0 and E (2 Hz, the FE,
``fem.metrics.loops.loop_metrics`` of the last cycle) are compared with the CalculiX loops' at the same amplitudes
(the same metrics of their last cycle). Target: S within 2 %, E within 10 %.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

#: what this script keeps under benchmarks/results/ (file names, * for a run's tag; the user guide's benchmark
#: list is written from this)
RESULTS = ("calibration_mu*.md",)

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--mu", type=float, default=0.4)
    ap.add_argument("--amplitudes", default="5,10,15", help="[mm], comma-separated")
    ap.add_argument("--out", default=None)
    ap.add_argument("--workers", type=int, default=1)
    args = ap.parse_args(argv)

    import bench_gap_independent as b
    from leafspring.cli import main as cli
    from leafspring.fem.metrics.loops import loop_metrics
    from leafspring.fem.rig import cyclic_test
    from leafspring.fem.spring import load_spring
    from leafspring.gap.reference import read_loop_csv

    amps = [float(a) * 1e-3 for a in args.amplitudes.split(",")]
    out = Path(args.out or f"results/calibration_mu{args.mu:g}")
    recs = b.base_records(args.mu, amps)
    have = [c.get("amplitude") for c, _ in recs if c["kind"] == "cyclic"]
    missing = [a for a in amps if a not in have]
    if missing:
        print(f"CalculiX loops at mu {args.mu:g} missing for A = {[a * 1e3 for a in missing]} mm")
    b.build_campaign(out / "campaign", recs, None, {}, (b.NOISE_X, b.NOISE_F), seed=11)
    spring_out = out / "calibrated-spring.toml"
    cli(["diagnose", str(out / "campaign"), "--out", str(out / "report"), "--no-plots", "--workers",
         str(args.workers), "--calibrated-spring", str(spring_out)])
    rep = json.loads((out / "report" / "report.json").read_text())
    cal = load_spring(spring_out)
    rows = []
    for a in have:
        x, F = read_loop_csv(b.CCX / f"loop_mu{args.mu:g}_A{a * 1e3:g}mm.csv")
        mc = loop_metrics(x, F, 1.0)
        r = cyclic_test(cal, a, b.FREQUENCY)
        mf = _last_cycle_metrics(r, b.FREQUENCY)
        rows.append({"A_mm": a * 1e3, "S_ccx": mc.stiffness, "S_cal": mf.stiffness,
                     "dS": mf.stiffness / mc.stiffness - 1, "E_ccx": mc.loop_energy, "E_cal": mf.loop_energy,
                     "dE": mf.loop_energy / mc.loop_energy - 1})
    lines = [f"# Calibration closes the loop: CalculiX mu {args.mu:g} -> diagnose -> calibrated spring -> FE", "",
             f"`python benchmarks/calibration_loop.py --mu {args.mu:g} --amplitudes {args.amplitudes}`", "",
             f"Verdict `{rep['verdict']}`; calibrated friction {cal.friction:.4f} (truth {args.mu:g}); "
             f"plausibility flags: {rep.get('plausibility') or 'none'}.", "",
             "| A [mm] | S CalculiX [N/m] | S calibrated FE | dS | E CalculiX [J] | E calibrated FE | dE |",
             "| --- | --- | --- | --- | --- | --- | --- |"]
    for r in rows:
        lines.append(f"| {r['A_mm']:g} | {r['S_ccx']:.4g} | {r['S_cal']:.4g} | {r['dS']:+.2%} | {r['E_ccx']:.4g} | "
                     f"{r['E_cal']:.4g} | {r['dE']:+.2%} |")
    ok = all(abs(r["dS"]) <= 0.02 and abs(r["dE"]) <= 0.10 for r in rows)
    lines += ["", f"S within 2 % and E within 10 % at every amplitude: {'yes' if ok and rows else 'no'}"]
    (out / "summary.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


def _last_cycle_metrics(r, frequency):
    from leafspring.fem.metrics.loops import loop_metrics

    t, x, F = np.asarray(r.time), np.asarray(r.displacement), np.asarray(r.force)
    sel = t >= float(np.asarray(r.cycle_start)[-1]) - 1e-12  # the last recorded cycle
    return loop_metrics(x[sel], F[sel], frequency)


if __name__ == "__main__":
    sys.exit(main())
