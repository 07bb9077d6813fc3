"""Run the CalculiX reference of a leafspring spring file: static path and quasi-static loops about the preload.

Commands (from the repository root):

  python benchmarks/calculix/run.py static                      # 0 -> 41.3 mm -> 9.0 mm -> 28.0 mm, mu 0.3
  python benchmarks/calculix/run.py preload --mu 0.2 0.3 0.4    # deflection at preload per mu (load ramp)
  python benchmarks/calculix/run.py loops --mu 0.3 --amplitude 1 2.5 5   # amplitudes in mm
  python benchmarks/calculix/run.py check                       # compare with the earlier CalculiX figures
  python benchmarks/calculix/run.py static --spring leafspring/data/wagon-spring-nip-shackle.toml
                                      # full-spring model (issue-16 spring files): assembly, then the static path
  python benchmarks/calculix/run.py loops --spring leafspring/data/asymmetric-spring.toml --mu 0.3 --amplitude 1 5
                                      # full-spring model: its preload, then the loops (results/<tag>/)

Results go to benchmarks/calculix/results/ (a full-spring file's preload and loops to results/<tag>/, with
<tag> the file's short name, e.g. asymmetric; the same file names as the reference spring's), decks and ccx
output to --workdir. Each ccx process runs
with OMP_NUM_THREADS=1; --jobs (default 1, at most 2) loops run side by side.
"""

from __future__ import annotations

import argparse
import csv
import fcntl
import math
import os
import shutil
import subprocess
import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import deck  # noqa: E402
import parse  # noqa: E402
from leafspring.fem.metrics.loops import loop_metrics  # noqa: E402
from leafspring.fem.rig import static_summary  # noqa: E402
from leafspring.fem.spring import load_spring  # noqa: E402

RESULTS = HERE / "results"
INSTALL = "apt-get install -y calculix-ccx"
STATIC_PATH_MM = (41.3, 9.0, 28.0)
_lock = threading.Lock()
CONTACT: dict = {}  # contact_k / stick_slope overrides from the command line


def require_ccx():
    exe = shutil.which("ccx")
    if exe is None:
        print(f"ccx (CalculiX) not found on PATH; install it with: {INSTALL}", file=sys.stderr)
        sys.exit(2)
    return exe


def run_ccx(workdir: Path, name: str, points, spec, mu, opts, log=print):
    """Write ``name.inp`` for the displacement path ``points`` [m], run ccx; return (t, x, F, n_el, wall_s)."""
    workdir.mkdir(parents=True, exist_ok=True)
    mesh = deck.write_deck(workdir / f"{name}.inp", points, spec, mu, opts, **CONTACT)
    env = dict(os.environ, OMP_NUM_THREADS="1", CCX_NPROC_EQUATION_SOLVER="1")
    t0 = time.time()
    with open(workdir / f"{name}.log", "w") as fh:
        rc = subprocess.run([require_ccx(), "-i", name], cwd=workdir, stdout=fh, stderr=subprocess.STDOUT, env=env).returncode
    wall = time.time() - t0
    t, x, F = parse.force_displacement(workdir / f"{name}.dat", spec.width, deck.THICKNESS)
    if rc != 0 or len(t) < len(points) + 1 or abs(t[-1] - len(points)) > 1e-6:
        raise RuntimeError(f"ccx {name}: rc={rc}, reached step time {t[-1]:.3f} of {len(points)} "
                           f"(see {workdir / (name + '.log')})")
    R = parse.roller_force(workdir / f"{name}.dat", spec.width, deck.THICKNESS)
    dev = float(np.max(np.abs(R - F[1:]))) if len(R) else math.nan
    log(f"{name}: {len(points)} increments, {mesh.n_elements} elements, {wall:.0f} s, "
        f"max |clamp - roller force| {dev:.3g} N")
    return t, x, F, mesh.n_elements, wall


def _ramp(a, b, step):
    n = max(1, int(math.ceil(abs(b - a) / step - 1e-9)))
    return np.linspace(a, b, n + 1)[1:]


def mesh_opts(args):
    if args.h_uniform:
        return deck.MeshOptions.uniform(args.h_uniform)
    kw = {}
    if args.h_fine:
        kw["h_fine"] = args.h_fine
    if getattr(args, "h_along", None):
        kw["h_along"] = args.h_along
    if getattr(args, "n_thick", None):
        kw["n_thick"] = args.n_thick
    return deck.MeshOptions(**kw)


def variant(args):
    """File-name suffix of a non-default model (such runs stay out of loops_summary.csv)."""
    s = ""
    if args.h_uniform:
        s += f"_h{args.h_uniform * 1e3:g}mm"
    if getattr(args, "h_along", None):
        s += f"_halong{args.h_along * 1e3:g}mm"
    if args.h_fine:
        s += f"_hfine{args.h_fine * 1e3:g}mm"
    if getattr(args, "n_thick", None):
        s += f"_nthick{args.n_thick}"
    if args.stick_slope:
        s += f"_stick{args.stick_slope:g}"
    if args.contact_k:
        s += f"_K{args.contact_k:g}"
    return s


# ---------------------------------------------------------------- full-spring model (issue-16 spring files)
def spring_tag(path):
    """Short name of a spring file for result files: wagon-spring-nip-shackle.toml -> nip_shackle."""
    stem = Path(path).stem
    for cut in ("wagon-spring-", "-spring"):
        stem = stem.replace(cut, "")
    return stem.replace("-", "_")


def run_ccx_full(workdir: Path, name: str, points, sp, mu, opts, clamp_x_free=None, log=print):
    """Full-spring deck: assembly step, then the rig test along ``points`` [m].

    Returns (x, F, assembly rows, n_el, wall_s); assembly rows from :func:`parse.interleaf_forces`.
    """
    workdir.mkdir(parents=True, exist_ok=True)
    mesh = deck.write_full_deck(workdir / f"{name}.inp", points, sp, mu, opts, clamp_x_free=clamp_x_free, **CONTACT)
    env = dict(os.environ, OMP_NUM_THREADS="1", CCX_NPROC_EQUATION_SOLVER="1")
    t0 = time.time()
    with open(workdir / f"{name}.log", "w") as fh:
        rc = subprocess.run(["nice", require_ccx(), "-i", name], cwd=workdir, stdout=fh, stderr=subprocess.STDOUT,
                            env=env).returncode
    wall = time.time() - t0
    dat = workdir / f"{name}.dat"
    t, x, F = parse.full_force_displacement(dat, sp.width, deck.THICKNESS, mesh.t_test0)
    if rc != 0 or len(t) < len(points) + 1 or abs(t[-1] - len(points)) > 1e-6:
        raise RuntimeError(f"ccx {name}: rc={rc}, reached test time {t[-1]:.3f} of {len(points)} "
                           f"(see {workdir / (name + '.log')})")
    R = parse.support_force(dat, sp.width, deck.THICKNESS, mesh.t_test0)
    dev = float(np.max(np.abs(R - F[1:]))) if len(R) else math.nan
    rows = parse.interleaf_forces(dat, sp.width, deck.THICKNESS, sp.n_leaves, assembled=mesh.t_test0 > 0)
    log(f"{name}: {len(points)} increments, {mesh.n_elements} elements, {wall:.0f} s, "
        f"clamp force after assembly {F[0]:.3g} N, max |clamp - support force| {dev:.3g} N")
    return x, F, rows, mesh, wall


def write_assembly(path, rows):
    """Interleaf preload after the assembly: one row per interface and side, and the interface totals.

    normal_force_N is the size of the contact force (the assembly is frictionless); angle_deg its tilt from
    the vertical, towards the tip (it shows where the liner bears: the taper of the lower leaf tilts it).
    """
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["interface", "side", "normal_force_N", "force_x_N", "force_y_N", "angle_deg"])
        for k in sorted({r[0] for r in rows}):
            rk = [r for r in rows if r[0] == k]
            for _, side, N, fx, fy in rk:
                ang = math.degrees(math.atan2(side * fx, fy))
                w.writerow([f"{k}-{k + 1}", "front" if side < 0 else "rear", f"{N:.3f}", f"{fx:.3f}", f"{fy:.3f}",
                            f"{ang:.3f}"])
            w.writerow([f"{k}-{k + 1}", "total", f"{sum(r[2] for r in rk):.3f}", "", "", ""])


def cmd_static_full(args):
    sp = deck.read_full_spring(args.spring or (HERE.parent.parent / "leafspring/data/reference-spring.toml"))
    d1, d2, d3 = (v * 1e-3 for v in STATIC_PATH_MM)
    if args.load_to:  # monotonic load ramp only
        legs = [_ramp(0.0, args.load_to * 1e-3, args.step)]
    else:
        legs = [_ramp(0.0, d1, args.step), _ramp(d1, d2, args.step), _ramp(d2, d3, args.step)]
    pts = np.concatenate(legs)
    br = ["load"] * (len(legs[0]) + 1) + (["unload"] * len(legs[1]) + ["reload"] * len(legs[2]) if len(legs) > 1 else [])
    tag = spring_tag(args.spring) if args.spring else "reference_full"
    suffix = variant(args)
    if args.load_to:
        suffix += f"_load{args.load_to:g}mm"
    if abs(args.mu - sp.friction) > 1e-12:
        suffix += f"_mu{args.mu:g}"
    if args.clamp_x is not None:
        suffix += f"_clampx{args.clamp_x}"
    if args.step != 2.5e-4:
        suffix += f"_step{args.step * 1e3:g}mm"
    cxf = None if args.clamp_x is None else (args.clamp_x == "free")
    x, F, rows, mesh, wall = run_ccx_full(Path(args.workdir), f"static_{tag}{suffix}", pts, sp, args.mu,
                                          mesh_opts(args), clamp_x_free=cxf)
    # model variants and the reference spring's full-model check go to checks/; a load ramp alone does not
    is_check = bool(variant(args)) or args.clamp_x is not None or abs(args.mu - sp.friction) > 1e-12 \
        or args.step != 2.5e-4 or not args.spring
    outdir = RESULTS / "checks" if is_check else RESULTS
    outdir.mkdir(exist_ok=True)
    out = outdir / f"static_{tag}{suffix}.csv"
    with open(out, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["displacement_m", "force_N", "branch"])
        for xi, Fi, b in zip(x, F, br):
            w.writerow([f"{xi:.9e}", f"{Fi:.6f}", b])
    if mesh.t_test0 > 0:  # an assembly step (some leaf's free camber differs from the concentric one)
        write_assembly(outdir / f"assembly_{tag}{suffix}.csv", rows)
    if args.load_to:
        d_p = float(np.interp(sp.preload, F, x))
        s = {"secant_stiffness_N_per_m": sp.preload / d_p, "deflection_at_preload_m": d_p}
    else:
        s = static_summary(x, F, np.array(br), sp.preload)
    pre = ", ".join(f"{k}-{k + 1} {sum(r[2] for r in rows if r[0] == k):.1f} N" for k in sorted({r[0] for r in rows}))
    print(f"{out}: {mesh.n_elements} elements, {wall:.0f} s; " + ", ".join(f"{k}={v:.6g}" for k, v in s.items())
          + f"; interleaf preload (front + rear) {pre}", flush=True)


# ---------------------------------------------------------------- static path
def cmd_static(args):
    if args.full or (args.spring and deck.needs_full_model(args.spring)):
        return cmd_static_full(args)
    spec = load_spring(args.spring)
    d1, d2, d3 = (v * 1e-3 for v in STATIC_PATH_MM)
    legs = [_ramp(0.0, d1, args.step), _ramp(d1, d2, args.step), _ramp(d2, d3, args.step)]
    pts = np.concatenate(legs)
    br = ["load"] * (len(legs[0]) + 1) + ["unload"] * len(legs[1]) + ["reload"] * len(legs[2])
    name = f"static_mu{args.mu:g}" + variant(args)
    t, x, F, nel, wall = run_ccx(Path(args.workdir), name, pts, spec, args.mu, mesh_opts(args))
    out = (RESULTS / "checks" if variant(args) else RESULTS) / f"{name}.csv"
    out.parent.mkdir(exist_ok=True)
    with open(out, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["displacement_m", "force_N", "branch"])
        for xi, Fi, b in zip(x, F, br):
            w.writerow([f"{xi:.9e}", f"{Fi:.6f}", b])
    s = static_summary(x, F, np.array(br), spec.preload)
    print(f"{out}: {nel} elements, {wall:.0f} s; " + ", ".join(f"{k}={v:.6g}" for k, v in s.items()))


# ---------------------------------------------------------------- preload deflection
def preload_table(folder=RESULTS):
    p = Path(folder) / "preload.csv"
    if not p.exists():
        return {}
    with open(p) as fh:
        return {float(r["mu"]): r for r in csv.DictReader(fh)}


class Target:
    """Where a spring's preload and loops are computed and kept: the symmetric half model of a reference-schema
    file (results/), or the full-spring model of an issue-16 file (results/<tag>/, assembly step first)."""

    def __init__(self, args):
        self.full = bool(args.spring) and deck.needs_full_model(args.spring)
        if self.full:
            self.spec = deck.read_full_spring(args.spring)
            self.tag = spring_tag(args.spring)
            self.folder = RESULTS / self.tag
        else:
            self.spec = load_spring(args.spring)
            self.tag = ""
            self.folder = RESULTS

    def name(self, base):
        """ccx job name: the full spring's tag in front, so that its decks do not overwrite the reference's."""
        return f"{self.tag}_{base}" if self.full else base

    def run(self, args, name, points, mu):
        """(x, F, n_elements, wall_s) of the rig test along ``points`` [m]; x[0], F[0] before the first point."""
        if self.full:
            x, F, _, mesh, wall = run_ccx_full(Path(args.workdir), self.name(name), points, self.spec, mu,
                                               mesh_opts(args))
            return x, F, mesh.n_elements, wall
        _, x, F, nel, wall = run_ccx(Path(args.workdir), name, points, self.spec, mu, mesh_opts(args))
        return x, F, nel, wall


def find_preload(args, mu, target):
    spec = target.spec
    x_hi = 1.2 * spec.preload / 2.0e6  # comfortably past the preload (secant about 2.3 kN/mm; whole springs 2.3-3)
    pts = _ramp(0.0, x_hi, args.preload_step)
    x, F, nel, wall = target.run(args, f"preload_mu{mu:g}", pts, mu)
    above = np.flatnonzero(F >= spec.preload)
    if above.size == 0 or above[0] == 0:
        raise RuntimeError(f"preload ramp at mu {mu:g}: the clamp force {F[0]:.6g} ... {F[-1]:.6g} N does not cross "
                           f"the preload {spec.preload:.6g} N between 0 and {x[-1] * 1e3:.2f} mm")
    i = int(above[0])  # the first crossing, linear within its increment
    d_pre = float(x[i - 1] + (spec.preload - F[i - 1]) * (x[i] - x[i - 1]) / (F[i] - F[i - 1]))
    with _lock:
        tab = preload_table(target.folder)
        tab[mu] = {"mu": mu, "d_pre_m": f"{d_pre:.9e}", "step_m": args.preload_step, "n_elements": nel,
                   "wall_s": f"{wall:.1f}"}
        target.folder.mkdir(parents=True, exist_ok=True)
        with open(target.folder / "preload.csv", "w", newline="") as fh:
            w = csv.DictWriter(fh, ["mu", "d_pre_m", "step_m", "n_elements", "wall_s"])
            w.writeheader()
            for k in sorted(tab):
                w.writerow(tab[k])
    print(f"mu={mu:g}: deflection at preload {d_pre * 1e3:.4f} mm ({wall:.0f} s)", flush=True)
    return d_pre


def cmd_preload(args):
    target = Target(args)
    for mu in args.mu:
        find_preload(args, mu, target)


# ---------------------------------------------------------------- loops
SUMMARY_COLS = ["mu", "amplitude_m", "S_N_per_m", "E_J", "D", "k_stuck_N_per_m", "n_elements", "wall_s"]


def update_summary(row, folder=RESULTS):
    folder = Path(folder)
    p = folder / "loops_summary.csv"
    folder.mkdir(parents=True, exist_ok=True)
    with _lock, open(folder / ".summary.lock", "w") as lk:
        fcntl.flock(lk, fcntl.LOCK_EX)  # several run.py processes may finish loops at the same time
        rows = {}
        if p.exists():
            with open(p) as fh:
                for r in csv.DictReader(fh):
                    rows[(float(r["mu"]), float(r["amplitude_m"]))] = r
        rows[(float(row["mu"]), float(row["amplitude_m"]))] = row
        with open(p, "w", newline="") as fh:
            w = csv.DictWriter(fh, SUMMARY_COLS)
            w.writeheader()
            for k in sorted(rows):
                w.writerow(rows[k])


def loop_path(d_pre, A, per_cycle, cycles, preload_step):
    """Clamp displacement samples: ramp to d_pre, then d_pre + A sin(phase) for ``cycles`` periods."""
    ramp = _ramp(0.0, d_pre, preload_step)
    ph = 2 * math.pi * np.arange(1, cycles * per_cycle + 1) / per_cycle
    cyc = d_pre + A * np.sin(ph)
    cycle_no = np.concatenate([np.zeros(len(ramp) + 1, int), 1 + (np.arange(cycles * per_cycle)) // per_cycle])
    return np.concatenate([ramp, cyc]), cycle_no


def one_loop(args, mu, A_mm, target, d_pre):
    A = A_mm * 1e-3
    pts, cyc = loop_path(d_pre, A, args.per_cycle, args.cycles, args.preload_step)
    suffix = variant(args)
    tag = f"loop_mu{mu:g}_A{A_mm:g}mm"
    x, F, nel, wall = target.run(args, tag + suffix, pts, mu)
    last = cyc == args.cycles
    keep = cyc >= 1
    outdir = target.folder / "checks" if suffix else target.folder
    outdir.mkdir(parents=True, exist_ok=True)
    with open(outdir / f"{tag}{suffix}.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["displacement_m", "force_N", "cycle"])
        for xi, Fi, c in zip(x[keep], F[keep], cyc[keep]):
            w.writerow([f"{xi:.9e}", f"{Fi:.6f}", int(c)])
    m = loop_metrics(x[last], F[last], 1.0)
    ks = parse.stuck_stiffness(x[last], F[last])
    row = {"mu": f"{mu:g}", "amplitude_m": f"{A:.6g}", "S_N_per_m": f"{m.stiffness:.6e}",
           "E_J": f"{m.loop_energy:.6g}", "D": f"{m.damping:.6g}", "k_stuck_N_per_m": f"{ks:.6e}",
           "n_elements": nel, "wall_s": f"{wall:.1f}"}
    if not suffix:
        update_summary(row, target.folder)
    print(f"{target.name(tag)}{suffix}: S={m.stiffness / 1e6:.4f} kN/mm E={m.loop_energy:.3f} J D={m.damping:.4f} "
          f"k_stuck={ks / 1e6:.3f} kN/mm ({wall:.0f} s)", flush=True)
    return row


def cmd_loops(args):
    require_ccx()
    target = Target(args)
    tab = preload_table(target.folder)
    d_pre = {}
    for mu in args.mu:
        d_pre[mu] = float(tab[mu]["d_pre_m"]) if mu in tab else find_preload(args, mu, target)
    jobs = [(mu, A) for mu in args.mu for A in args.amplitude]
    n = max(1, min(2, args.jobs))

    def work(j):
        mu, A = j
        try:
            return one_loop(args, mu, A, target, d_pre[mu])
        except Exception as e:  # keep the rest of the matrix going
            print(f"loop mu={mu:g} A={A:g} mm FAILED: {e}", flush=True)
            return None

    with ThreadPoolExecutor(n) as ex:
        list(ex.map(work, jobs))


# ---------------------------------------------------------------- check against earlier figures
TARGET_LOOPS = {1.0: (4.459, 3.82, 6.30), 2.5: (3.154, 16.86, 6.36), 5.0: (2.720, 38.52, 6.46),
                10.0: (2.5045, 81.91, None), 15.0: (2.435, 125.3, None)}
TARGET_STATIC = {"secant_stiffness_N_per_m": 2.3094e6, "hysteresis_width_N": 4346.0}


def _read(p, third):
    with open(p) as fh:
        r = list(csv.DictReader(fh))
    return (np.array([float(v["displacement_m"]) for v in r]), np.array([float(v["force_N"]) for v in r]),
            np.array([v[third] for v in r]))


def cmd_check(args):
    spec = load_spring(args.spring)
    repo = HERE.parent.parent
    print("| curve | secant at preload [N/m] | hysteresis width [N] | deflection at preload [mm] |")
    print("|---|---|---|---|")
    for label, p in [("earlier CalculiX (tests/data/calculix_reference_static.csv)",
                      repo / "tests/data/calculix_reference_static.csv"),
                     ("this deck (results/static_mu0.3.csv)", RESULTS / "static_mu0.3.csv")]:
        if p.exists():
            x, F, b = _read(p, "branch")
            s = static_summary(x, F, b, spec.preload)
            print(f"| {label} | {s['secant_stiffness_N_per_m']:.5g} | {s['hysteresis_width_N']:.0f} | "
                  f"{s['deflection_at_preload_m'] * 1e3:.3f} |")
    check_full(repo)
    p = RESULTS / "loops_summary.csv"
    if not p.exists():
        return
    with open(p) as fh:
        rows = {(float(r["mu"]), float(r["amplitude_m"])): r for r in csv.DictReader(fh)}
    print("\n| A [mm] | S [kN/mm] target / here | E [J] target / here | k_stuck [kN/mm] target / here |")
    print("|---|---|---|---|")
    for A, (S, E, k) in TARGET_LOOPS.items():
        r = rows.get((0.3, A * 1e-3))
        if r is None:
            continue
        Sh, Eh, kh = float(r["S_N_per_m"]) / 1e6, float(r["E_J"]), float(r["k_stuck_N_per_m"]) / 1e6
        ks = f"{k:.2f} / {kh:.2f}" if k else f"- / {kh:.2f}"
        print(f"| {A:g} | {S:g} / {Sh:.4f} ({100 * (Sh / S - 1):+.2f} %) | {E:g} / {Eh:.3f} "
              f"({100 * (Eh / E - 1):+.2f} %) | {ks} |")
    print("\n| mu | A [mm] | S [kN/mm] | E [J] | D | k_stuck [kN/mm] | elements | wall [s] |")
    print("|---|---|---|---|---|---|---|---|")
    for (mu, A), r in sorted(rows.items()):
        print(f"| {mu:g} | {A * 1e3:g} | {float(r['S_N_per_m']) / 1e6:.4f} | {float(r['E_J']):.3f} | "
              f"{float(r['D']):.4f} | {float(r['k_stuck_N_per_m']) / 1e6:.3f} | {r['n_elements']} | "
              f"{float(r['wall_s']):.0f} |")


def read_assembly(p):
    with open(p) as fh:
        return {(r["interface"], r["side"]): float(r["normal_force_N"]) for r in csv.DictReader(fh)}


def check_full(repo):
    """Full-spring model: static figures of the issue-16 example springs and their mesh / model variants."""
    files = sorted(RESULTS.glob("static_*.csv")) + sorted((RESULTS / "checks").glob("static_*.csv"))
    files = [p for p in files if not p.name.startswith("static_mu")]
    if not files:
        return
    print("\n| full-spring run | secant at preload [N/m] | hysteresis width [N] | deflection at preload [mm] |"
          " interleaf preload 1-2 / 2-3 [N] |")
    print("|---|---|---|---|---|")
    for p in files:
        x, F, b = _read(p, "branch")
        stem = p.stem[len("static_"):]
        src = {"nip_shackle": "wagon-spring-nip-shackle.toml", "asymmetric": "asymmetric-spring.toml"}
        key = next((k for k in src if stem.startswith(k)), None)
        spring = repo / "leafspring/data" / (src[key] if key else "reference-spring.toml")
        P = deck.read_full_spring(spring).preload
        if "unload" in set(b):
            s = static_summary(x, F, b, P)
            width = f"{s['hysteresis_width_N']:.0f}"
        else:
            s = {"deflection_at_preload_m": float(np.interp(P, F, x))}
            s["secant_stiffness_N_per_m"] = P / s["deflection_at_preload_m"]
            width = "-"
        a = p.parent / ("assembly_" + stem + ".csv")
        pre = "-"
        if a.exists():
            asm = read_assembly(a)
            pre = " / ".join(f"{asm[(i, 'total')]:.0f}" for i in ("1-2", "2-3") if (i, "total") in asm)
        print(f"| {p.relative_to(RESULTS)} | {s['secant_stiffness_N_per_m']:.5g} | {width} | "
              f"{s['deflection_at_preload_m'] * 1e3:.3f} | {pre} |")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__)
    ap.add_argument("--spring", default=None, help="spring file (default: the shipped reference spring)")
    ap.add_argument("--workdir", default=str(HERE / "work"), help="where decks and ccx output go")
    ap.add_argument("--h-uniform", type=float, default=None, dest="h_uniform",
                    help="finer-mesh check: element length along [m] (4 elements through thickness and pad)")
    ap.add_argument("--h-fine", type=float, default=None, dest="h_fine",
                    help="element length near the liner edges [m] (default %g)" % deck.MeshOptions().h_fine)
    ap.add_argument("--h-along", type=float, default=None, dest="h_along",
                    help="element length along the leaves away from the liners [m] (default %g)" % deck.MeshOptions().h_along)
    ap.add_argument("--n-thick", type=int, default=None, dest="n_thick",
                    help="elements through each leaf's thickness (even; default %d)" % deck.MeshOptions().n_thick)
    ap.add_argument("--stick-slope", type=float, default=None, dest="stick_slope",
                    help="friction stick slope [N/m^3] (default %g; full-spring model %g)" % (deck.STICK_SLOPE, deck.STICK_SLOPE_FULL))
    ap.add_argument("--contact-k", type=float, default=None, dest="contact_k",
                    help="normal penalty [N/m^3] (default %g)" % deck.CONTACT_K)
    sub = ap.add_subparsers(dest="cmd", required=True)
    s = sub.add_parser("static")
    s.add_argument("--mu", type=float, default=0.3)
    s.add_argument("--step", type=float, default=2.5e-4, help="displacement increment [m]")
    s.add_argument("--load-to", type=float, default=None, dest="load_to",
                   help="full model: a monotonic load ramp to this clamp displacement [mm] instead of the static path")
    s.add_argument("--full", action="store_true",
                   help="full-spring model (both halves; automatic for spring files in the issue-16 schema)")
    s.add_argument("--clamp-x", choices=["free", "held"], default=None, dest="clamp_x",
                   help="full model: horizontal motion of the clamp (default: free with a pin support, else held)")
    p = sub.add_parser("preload")
    p.add_argument("--mu", type=float, nargs="+", default=[0.3])
    p.add_argument("--preload-step", type=float, default=5e-4, dest="preload_step")
    lp = sub.add_parser("loops")
    lp.add_argument("--mu", type=float, nargs="+", default=[0.3])
    lp.add_argument("--amplitude", type=float, nargs="+", default=[0.5, 1, 2.5, 5, 10, 15], help="[mm]")
    lp.add_argument("--per-cycle", type=int, default=100, dest="per_cycle", help="increments per cycle")
    lp.add_argument("--cycles", type=int, default=2)
    lp.add_argument("--preload-step", type=float, default=5e-4, dest="preload_step")
    lp.add_argument("--jobs", type=int, default=1, help="ccx processes side by side (at most 2)")
    sub.add_parser("check")
    for sp_ in (s, p, lp):  # --spring also after the command: run.py static --spring FILE
        sp_.add_argument("--spring", default=argparse.SUPPRESS, help="spring file (as before the command)")
    args = ap.parse_args(argv)
    if args.stick_slope:
        CONTACT["stick_slope"] = args.stick_slope
    if args.contact_k:
        CONTACT["contact_k"] = args.contact_k
    if args.cmd != "check":
        require_ccx()
    {"static": cmd_static, "preload": cmd_preload, "loops": cmd_loops, "check": cmd_check}[args.cmd](args)


if __name__ == "__main__":
    main()
