"""Element-updates per second of the beam kernel and of a whole explicit step: numba against the NumPy twin.

Run from the repository root (not a test)::

    python benchmarks/bench_kernel.py [--quick] [--out benchmarks/results/kernel.md]

For 100, 300, 1000, 3000 and 10 000 elements (``--quick``: 100, 300, 1000) it times

* ``leafspring.fem.solver.beam.internal_forces`` (numba) and the plain-NumPy twins of ``tests/naive_beam.py``
  (``naive_internal_forces``, vectorised over elements, and ``naive_internal_forces_loop``, element by
  element) on the same deflected cantilever, and
* one whole central-difference step: ``ExplicitSolver.run`` with one sample per run (internal forces,
  net force, velocity/position update, energy bookkeeping) against the same step written in NumPy around
  the twin,

each as the median of at least 5 repetitions, and prints / writes a Markdown table (atomic write).
Goals (issue 2): >= 30 M element-updates/s for the kernel on one core, >= 20x the twin at 300 elements.
The machine is shared: the load average at start and end is recorded with the table.
"""
from __future__ import annotations

import argparse
import datetime
import os
import platform
import statistics
import sys
import time
from pathlib import Path

import numba
import numpy as np

#: what this script keeps under benchmarks/results/ (file names, * for a run's tag; the user guide's benchmark
#: list is written from this)
RESULTS = ("kernel.md",)

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from naive_beam import naive_internal_forces, naive_internal_forces_loop  # noqa: E402

from leafspring.fem.solver.beam import internal_forces  # noqa: E402
from leafspring.fem.solver.explicit import ExplicitSolver, State  # noqa: E402
from leafspring.fem.solver.model import Model, lumped_mass  # noqa: E402
from _table import emit  # noqa: E402

SIZES = (100, 300, 1000, 3000, 10000)
QUICK_SIZES = (100, 300, 1000)
REPEATS = 5  # medians of this many repetitions (issue: at least 5)
TARGET_SECONDS = 0.05  # each repetition runs about this long (enough calls to swamp the timer)
QUICK_TARGET_SECONDS = 0.02
GOAL_KERNEL = 30e6  # [element-updates/s]
GOAL_SPEEDUP = 20.0  # at 300 elements
GOAL_SPEEDUP_AT = 300

E, NU, RHO = 206e9, 0.3, 7850.0
B, H, LENGTH = 0.12, 0.02, 1.0


def cantilever(n):
    """A steel cantilever of n elements clamped at node 0, with a small deflected state and velocities."""
    X0 = np.column_stack([np.linspace(0.0, LENGTH, n + 1), np.zeros(n + 1)])
    conn = np.column_stack([np.arange(n), np.arange(1, n + 1)]).astype(np.int64)
    A, I = B * H, B * H**3 / 12
    full = lambda x: np.full(n, x)  # noqa: E731
    m = lumped_mass(X0, conn, full(RHO * A), full(RHO * I))
    model = Model(X0, conn, full(E * A), full(E * I), full(5 / 6 * E / (2 * (1 + NU)) * A), m,
                  fixed=np.array([0, 1, 2]), group=np.zeros(0, dtype=np.int64))
    rng = np.random.default_rng(n)
    st = State.zero(model)
    s = X0[:, 0] / LENGTH
    st.q[1::3] = -1e-3 * s**2 + rng.normal(0, 1e-7, n + 1)
    st.q[2::3] = -2e-3 * s / LENGTH
    st.q[:3] = 0.0
    st.v[:] = rng.normal(0, 1e-4, model.n_dof)
    st.v[:3] = 0.0
    return model, st


def _median_rate(fn, n_elem, target):
    """Median element-updates/s of ``fn(k)`` (k updates of all elements) over REPEATS runs: (cpu, wall).

    CPU time (``time.process_time``) is what one core delivers while others share the machine; wall-clock
    time is what a user waits. Both come from the same repetitions.
    """
    t0 = time.perf_counter()
    fn(1)
    one = max(time.perf_counter() - t0, 1e-7)
    k = max(1, int(target / one))
    cpu, wall = [], []
    for _ in range(REPEATS):
        c0, t0 = time.process_time(), time.perf_counter()
        fn(k)
        c1, t1 = time.process_time(), time.perf_counter()
        cpu.append(k * n_elem / max(c1 - c0, 1e-9))
        wall.append(k * n_elem / (t1 - t0))
    return statistics.median(cpu), statistics.median(wall)


def kernel_rates(model, st, target):
    m = model
    f, out = np.zeros(m.n_dof), np.zeros(2)
    args = (m.X0, st.q, st.v, m.conn, m.l0, m.c0, m.s0, m.EA, m.EI, m.GAs, 0.0, f, out)

    def numba_k(k):
        for _ in range(k):
            internal_forces(*args)

    def naive_k(k):
        for _ in range(k):
            naive_internal_forces(*args)

    def loop_k(k):
        for _ in range(k):
            naive_internal_forces_loop(*args)

    n = len(m.conn)
    return _median_rate(numba_k, n, target), _median_rate(naive_k, n, target), _median_rate(loop_k, n, target)


def numpy_step_factory(model, st, dt):
    """The explicit step of ``fem.solver.explicit._run`` (no load, no contact, no group) in NumPy around the twin."""
    m = model
    q, v = st.q.copy(), st.v.copy()
    free = np.ones(m.n_dof, bool)
    free[m.fixed] = False
    f_ext = np.zeros(m.n_dof)
    f, out = np.zeros(m.n_dof), np.zeros(2)
    energy = np.zeros(3)  # KE, U, W

    def steps(k):
        for _ in range(k):
            naive_internal_forces(m.X0, q, v, m.conn, m.l0, m.c0, m.s0, m.EA, m.EI, m.GAs, 0.0, f, out)
            r = f_ext - f
            if not np.isfinite(out[0]):
                raise FloatingPointError("NaN")
            v_old = v.copy()
            v[free] += dt * r[free] / m.mass[free]
            energy[2] += dt * np.dot(f_ext[free], 0.5 * (v_old[free] + v[free]))
            energy[0] = 0.5 * np.dot(m.mass, v * v)
            energy[1] = out[0]
            q[:] += dt * v

    return steps


def step_rates(model, st, target):
    solver = ExplicitSolver(model)

    def numba_k(k):
        s = st.copy()
        solver.run(s, k, sample_every=k, check_energy=False)

    n = len(model.conn)
    numpy_k = numpy_step_factory(model, st, solver.dt)
    return _median_rate(numba_k, n, target), _median_rate(numpy_k, n, target)


def table(rows):
    lines = ["| elements | kernel numba | NumPy twin (vectorised) | speed-up | NumPy twin (element loop) | speed-up | "
             "step numba | step NumPy (vectorised) | speed-up | kernel numba, wall clock |",
             "|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for n, (kn, kt, kl), (sn, stw) in rows:
        lines.append(f"| {n} | {kn[0] / 1e6:.1f} | {kt[0] / 1e6:.2f} | {kn[0] / kt[0]:.0f}x | {kl[0] / 1e6:.3f} | "
                     f"{kn[0] / kl[0]:.0f}x | {sn[0] / 1e6:.1f} | {stw[0] / 1e6:.2f} | {sn[0] / stw[0]:.0f}x | "
                     f"{kn[1] / 1e6:.1f} |")
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="sizes 100, 300, 1000 and shorter repetitions")
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "kernel.md"))
    a = ap.parse_args(argv)
    sizes, target = (QUICK_SIZES, QUICK_TARGET_SECONDS) if a.quick else (SIZES, TARGET_SECONDS)
    load0 = os.getloadavg()
    # compile (or load from cache) before timing
    model, st = cantilever(10)
    kernel_rates(model, st, 1e-4)
    step_rates(model, st, 1e-4)
    rows = []
    for n in sizes:
        model, st = cantilever(n)
        rows.append((n, kernel_rates(model, st, target), step_rates(model, st, target)))
        print(f"  {n} elements done", file=sys.stderr, flush=True)
    load1 = os.getloadavg()
    best_kernel = max(r[1][0][0] for r in rows)
    at = [r[1] for r in rows if r[0] == GOAL_SPEEDUP_AT]
    speedup = at[0][0][0] / at[0][1][0] if at else float("nan")
    speedup_loop = at[0][0][0] / at[0][2][0] if at else float("nan")
    emit([
        "# Beam kernel benchmark",
        "",
        f"`python benchmarks/bench_kernel.py{' --quick' if a.quick else ''}` on "
        f"{datetime.datetime.now().strftime('%Y-%m-%d %H:%M')}, {platform.processor() or platform.machine()}, "
        f"{os.cpu_count()} cores (shared; load average {load0[0]:.2f} at start, {load1[0]:.2f} at end), "
        f"numpy {np.__version__}, numba {numba.__version__}, one thread.",
        f"Million element-updates per second per CPU second (median of {REPEATS} repetitions; the last column "
        "per wall-clock second); NumPy twins = tests/naive_beam.py; step = one whole "
        "central-difference step (`ExplicitSolver.run`, one sample per run) against the same step in NumPy.",
        "",
        table(rows),
        "",
        f"Goals: kernel >= {GOAL_KERNEL / 1e6:.0f} M/s (best {best_kernel / 1e6:.1f} M/s: "
        f"{'met' if best_kernel >= GOAL_KERNEL else 'NOT met'}); >= {GOAL_SPEEDUP:.0f}x the twin at "
        f"{GOAL_SPEEDUP_AT} elements: {speedup:.0f}x the vectorised twin "
        f"({'met' if speedup >= GOAL_SPEEDUP else 'NOT met'}), {speedup_loop:.0f}x the element-loop twin "
        f"({'met' if speedup_loop >= GOAL_SPEEDUP else 'NOT met'}).",
        "",
    ], a.out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
