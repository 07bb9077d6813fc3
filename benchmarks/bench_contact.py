"""Cost of a whole explicit step with contact against the same step without contact.

Issue 3.

Run from the repository root (not a test)::

    python benchmarks/bench_contact.py [--out benchmarks/results/contact.md]

The reference spring on the default mesh, in one run (one process, same build, same start state):

* ``assemble(spec, s)`` (contact between all adjacent leaves, Coulomb friction) and
  ``assemble(spec, s, contact=False)`` (same mesh, clamp and roller, no contact);
* both start from the contact model's relaxed state at the preload (dynamic relaxation), clamp held
  there, and run ``ExplicitSolver.run`` (central difference: internal forces, contact search, penalty and
  friction, velocity/position update, energy bookkeeping) at the contact model's time step, one sample
  per run;
* repetitions alternate between the two models (the machine is shared), each the median of REPEATS;
  the contact and beam kernels are also timed alone, per call; the contact kernel once more with every
  slave point evaluated at every call (``sp_gap`` reset to +inf: no skipping of open points);
* both models once more with the clamp cycling (CYCLE_AMPLITUDE at CYCLE_FREQUENCY about the hold, from
  the same start), where points move and the skipping of open points has to re-evaluate them.

Cost per element = time of one step / number of elements. Goal: contact adds < 50 %.
The table is printed and written atomically to ``benchmarks/results/contact.md``.
"""
from __future__ import annotations

import argparse
import datetime
import os
import platform
import statistics
import time
from pathlib import Path

import numba
import numpy as np
from numba import njit

from leafspring.contact.kernels import contact_forces
from leafspring.fem.assembly.assemble import SolverSettings, assemble
from leafspring.fem.solver.beam import internal_forces
from leafspring.fem.solver.explicit import ExplicitSolver, State
from leafspring.fem.rig import QuasiStatic
from leafspring.fem.spring import load_spring
from _table import emit

#: what this script keeps under benchmarks/results/ (file names, * for a run's tag; the user guide's benchmark
#: list is written from this)
RESULTS = ("contact.md",)

ROOT = Path(__file__).resolve().parents[1]
REPEATS = 7  # medians of this many repetitions (issue: at least 5)
TARGET_SECONDS = 0.3  # each repetition runs about this long (enough steps to swamp the timer)
PRELOAD_INCREMENTS = 20  # dynamic-relaxation increments per initial-stiffness preload deflection (monotonic loading)
GOAL_OVERHEAD = 0.5  # contact may add at most 50 % to the cost of a step
CYCLE_AMPLITUDE = 0.010  # [m] clamp amplitude of the cycling rows (a typical rig test)
CYCLE_FREQUENCY = 5.0  # [Hz] clamp frequency of the cycling rows


def preloaded_state(asm):
    """The contact model's relaxed state on the load branch at the first increment reaching the preload."""
    qs = QuasiStatic(asm)
    P = asm.spec.preload
    step = P / (qs.move_to(1e-4) / 1e-4) / PRELOAD_INCREMENTS  # the initial stiffness sizes the increments
    d, f = 1e-4, 0.0
    while f < P:
        d += step
        f = qs.move_to(d)
    return qs.state, d, f


def _timed(fn, k):
    c0, t0 = time.process_time(), time.perf_counter()
    fn(k)
    return time.process_time() - c0, time.perf_counter() - t0


def step_runner(asm, start, dt, d_hold, amplitude=0.0):
    """fn(k): k explicit steps of ``asm.model`` from a copy of ``start``, clamp held at ``-d_hold``
    (``amplitude`` > 0: cycling about it at CYCLE_FREQUENCY)."""
    model = asm.model
    solver = ExplicitSolver(model, dt=dt, contact_omega2=asm.contact_omega2 if len(asm.contact_omega2) else None)
    st0 = State.zero(model)
    st0.q[:] = start.q
    if model.contact is not None:
        for name in ("seg", "T", "gap", "xi", "status", "energy"):
            getattr(st0.contact, name)[:] = getattr(start.contact, name)
    hold = -float(d_hold)
    w = 2.0 * np.pi * CYCLE_FREQUENCY

    def drive(t):
        return hold - amplitude * np.sin(w * t)

    def fn(k):
        s = st0.copy()
        solver.run(s, k, mode=0, drive=drive, sample_every=k, check_energy=False)

    return fn


@njit(cache=True)
def _beam_loop(k, X0, q, v, conn, l0, c0, s0, EA, EI, GAs, f, out):
    for _ in range(k):
        internal_forces(X0, q, v, conn, l0, c0, s0, EA, EI, GAs, 0.0, f, out)


@njit(cache=True)
def _contact_loop(k, X0, q, v, sp_node, sp_off, sp_chain, sp_kn, sp_kt, sp_cn, mp_node, mp_off, chain_ptr,
                  mu_s, mu_k, v_s, seg, T, gap, xi, status, fc, e):
    for _ in range(k):
        contact_forces(X0, q, v, 1e-6, sp_node, sp_off, sp_chain, sp_kn, sp_kt, sp_cn, mp_node, mp_off, chain_ptr,
                       mu_s, mu_k, v_s, seg, T, gap, xi, status, fc, e)


@njit(cache=True)
def _contact_loop_all(k, X0, q, v, sp_node, sp_off, sp_chain, sp_kn, sp_kt, sp_cn, mp_node, mp_off, chain_ptr,
                      mu_s, mu_k, v_s, seg, T, gap, xi, status, fc, e):
    for _ in range(k):
        for i in range(gap.shape[0]):
            gap[i] = np.inf  # every point evaluated: no skipping of open points
        contact_forces(X0, q, v, 1e-6, sp_node, sp_off, sp_chain, sp_kn, sp_kt, sp_cn, mp_node, mp_off, chain_ptr,
                       mu_s, mu_k, v_s, seg, T, gap, xi, status, fc, e)


def kernel_runners(asm_c, start):
    """fn(k): k calls of the beam kernel alone, and of the contact kernel alone, at the preload state
    (looped inside numba, so that Python's per-call dispatch is not timed)."""
    m, cs = asm_c.model, asm_c.model.contact
    q, v = start.q.copy(), np.zeros(m.n_dof)
    f, out = np.zeros(m.n_dof), np.zeros(2)
    fc, e = np.zeros(m.n_dof), np.zeros(4)
    c = start.contact

    def beam(k):
        _beam_loop(k, m.X0, q, v, m.conn, m.l0, m.c0, m.s0, m.EA, m.EI, m.GAs, f, out)

    def contact(k, loop=_contact_loop):
        seg, T, gap, xi, status = c.seg.copy(), c.T.copy(), c.gap.copy(), c.xi.copy(), c.status.copy()
        loop(k, m.X0, q, v, *cs.kernel_args(m.friction, c)[:12], seg, T, gap, xi, status, fc, e)

    def contact_all(k):
        contact(k, _contact_loop_all)

    return beam, contact, contact_all


def measure(runners, target):
    """Per-call CPU and wall time [s] of each runner: medians of REPEATS, repetitions interleaved."""
    ks = {}
    for name, fn in runners.items():
        fn(10)  # compile / load from cache, warm caches
        t = max(_timed(fn, 200)[1], 1e-6)
        ks[name] = max(200, int(target * 200 / t))
    cpu = {n: [] for n in runners}
    wall = {n: [] for n in runners}
    for _ in range(REPEATS):
        for name, fn in runners.items():
            c, w = _timed(fn, ks[name])
            cpu[name].append(c / ks[name])
            wall[name].append(w / ks[name])
    return ({n: statistics.median(v) for n, v in cpu.items()}, {n: statistics.median(v) for n, v in wall.items()},
            {n: (min(v), max(v)) for n, v in cpu.items()}, ks)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "contact.md"))
    a = ap.parse_args(argv)
    load0 = os.getloadavg()
    spec = load_spring()
    s = SolverSettings()
    asm_c = assemble(spec, s)
    asm_n = assemble(spec, s, contact=False)
    start, d_hold, f_hold = preloaded_state(asm_c)
    dt = ExplicitSolver(asm_c.model, contact_omega2=asm_c.contact_omega2).dt
    n_el, n_sl = asm_c.mesh.n_elem, asm_c.model.contact.n_slaves
    n_mp = asm_c.model.contact.mp_node.shape[0]
    beam, contact, contact_all = kernel_runners(asm_c, start)
    cyc = "clamp cycling"
    cpu, wall, spread, ks = measure({"with contact": step_runner(asm_c, start, dt, d_hold),
                                     "without contact": step_runner(asm_n, start, dt, d_hold),
                                     f"with contact, {cyc}": step_runner(asm_c, start, dt, d_hold, CYCLE_AMPLITUDE),
                                     f"without contact, {cyc}": step_runner(asm_n, start, dt, d_hold,
                                                                            CYCLE_AMPLITUDE),
                                     "beam kernel alone": beam, "contact kernel alone": contact,
                                     "contact kernel alone, every point evaluated": contact_all},
                                    TARGET_SECONDS)
    load1 = os.getloadavg()
    overhead = cpu["with contact"] / cpu["without contact"] - 1.0
    overhead_wall = wall["with contact"] / wall["without contact"] - 1.0
    overhead_cyc = cpu[f"with contact, {cyc}"] / cpu[f"without contact, {cyc}"] - 1.0
    rows = ["| run | per call, CPU [us] | per element, CPU [ns] | min .. max per element [ns] | "
            "per element, wall [ns] | calls per repetition |", "|---|---:|---:|---:|---:|---:|"]
    for name in ("without contact", "with contact", f"without contact, {cyc}", f"with contact, {cyc}",
                 "beam kernel alone", "contact kernel alone", "contact kernel alone, every point evaluated"):
        lo, hi = spread[name]
        rows.append(f"| {name} | {cpu[name] * 1e6:.2f} | {cpu[name] / n_el * 1e9:.1f} | "
                    f"{lo / n_el * 1e9:.1f} .. {hi / n_el * 1e9:.1f} | {wall[name] / n_el * 1e9:.1f} | {ks[name]} |")
    emit([
        "# Contact benchmark: a whole explicit step with and without contact",
        "",
        f"`python benchmarks/bench_contact.py` on {datetime.datetime.now().strftime('%Y-%m-%d %H:%M')}, "
        f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores (shared; load average "
        f"{load0[0]:.2f} at start, {load1[0]:.2f} at end), numpy {np.__version__}, numba {numba.__version__}, "
        "one thread.",
        f"Reference spring, default mesh ({s.element_size * 1e3:.0f} mm): {n_el} elements, {n_sl} slave points, "
        f"{n_mp} master points; start state relaxed on the load branch at {d_hold * 1e3:.2f} mm "
        f"({f_hold:.0f} N), clamp held, time step {dt:.3e} s for both. "
        f"Medians of {REPEATS} interleaved repetitions (CPU time; wall clock alongside).",
        "",
        "\n".join(rows),
        "",
        f"Contact adds **{overhead:+.1%}** to the cost of a step per element (CPU; wall clock {overhead_wall:+.1%}). "
        f"Goal < {GOAL_OVERHEAD:.0%}: {'met' if overhead < GOAL_OVERHEAD else 'NOT met'}. "
        f"With the clamp cycling ({CYCLE_AMPLITUDE * 1e3:.0f} mm at {CYCLE_FREQUENCY:g} Hz, from the same start): "
        f"{overhead_cyc:+.1%}.",
        "",
    ], a.out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
