"""What limits the explicit step of the default spring, and where a step's time goes (issue 23).

Run from the repository root (not a test)::

    python benchmarks/step_limits.py [--steps 40000] [--repeats 5]

Two tables, on the reference spring's default mesh at its preload:

* the stable step: the element-eigenvalue bound (the largest element frequency, with its element's length) and
  the contact springs' bound, combined as ``fem.solver.model.critical_time_step`` does; then the same bound with the
  masses of one DOF kind scaled (what-if rows: ux, the rotary inertia, uy), to show which modes set the step
  and what selective mass scaling could buy before the next limit takes over (no run is made with them);
* the cost of one central-difference step (``ExplicitSolver.run`` on a 5 Hz, 10 mm drive, one core, median of
  ``--repeats``): the whole step, the step without contact (the beam, damping and update loops), and the
  beam kernel (``fem.solver.beam.internal_forces_relative``, structural damping on) and the contact kernel
  (``contact.kernels.contact_forces``) each called alone in a compiled loop on the preload state.
"""
from __future__ import annotations

import argparse
import dataclasses
import datetime
import os
import platform
import statistics
import time

import numpy as np
from numba import njit

from leafspring.contact.kernels import contact_forces
from leafspring.contact.model import no_contact
from leafspring.fem.solver.beam import internal_forces_relative
from leafspring.fem.rig.damping import solver_damping
from leafspring.fem.rig.cyclic import selectively_scaled
from leafspring.fem.rig.dynamic_run import preloaded_start
from leafspring.fem.solver.explicit import SAFETY, ExplicitSolver
from leafspring.fem.solver.model import assembled_time_step, critical_time_step, element_max_frequency
from leafspring.fem.spring import load_spring
from leafspring.fem.fast_inertia import HORIZONTAL_MASS_SCALE, ROTARY_MASS_SCALE, TRANSVERSE_MASS_SCALE
from _table import emit

# the sweep's scales up to 5 Hz, those of vehicle.fe.loop.FE_FAST
FAST = {"horizontal": HORIZONTAL_MASS_SCALE, "rotary": ROTARY_MASS_SCALE, "transverse": TRANSVERSE_MASS_SCALE}

#: what this script keeps under benchmarks/results/ (the user guide's benchmark list is written from this)
RESULTS = ("step_limits.md",)


@njit(cache=True)
def _beam_loop(n, X0, q, v, conn, l0, c0, s0, EA, EI, GAs, beta, beta_a, phi, v_ref, d_f, f, out):
    for _ in range(n):
        internal_forces_relative(X0, q, v, conn, l0, c0, s0, EA, EI, GAs, beta, beta_a, phi, v_ref, d_f, f, out)


@njit(cache=True)
def _contact_loop(n, X0, q, v, dt, c, f):
    for _ in range(n):
        contact_forces(X0, q, v, dt, c.sp_node, c.sp_off, c.sp_chain, c.sp_kn, c.sp_kt, c.sp_cn, c.mp_node, c.mp_off,
                       c.chain_ptr, c.mu_static, c.mu_kinetic, c.v_stribeck, c.sp_seg, c.sp_T, c.sp_gap, c.sp_xi,
                       c.sp_status, f, c.energy, c.sp_mu, c.sp_r, c.mp_r)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=40000)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--out", default="benchmarks/results/step_limits.md")
    args = ap.parse_args()
    load0 = os.getloadavg()[0]
    spec = load_spring()
    _, _, asm, qs, d_pre, _, st = preloaded_start(spec, None, None)
    m = asm.model
    w_el = element_max_frequency(m)
    e = int(np.argmax(w_el))
    w_c = float(np.sqrt(np.max(asm.contact_omega2)))
    lines = ["# What limits the explicit step, and where a step's time goes (issue 23)", "",
             f"{datetime.datetime.now():%Y-%m-%d %H:%M}, {platform.machine()}, {os.cpu_count()} cores, load average "
             f"{load0:.1f} at start; reference spring, default mesh ({m.conn.shape[0]} elements, {m.n_dof} DOFs, "
             f"{m.contact.n_slaves} contact points), at the preload", "",
             "## The stable step", "",
             "| masses | largest element frequency [rad/s] | contact bound [rad/s] | stable step 2/w [us] | step used (x "
             f"{SAFETY}) [us] | assembled bound: stable step [us] | step used [us] |",
             "|---|---:|---:|---:|---:|---:|---:|"]

    def row(label, mm, contact_scale):
        w = float(np.max(element_max_frequency(mm)))
        dt = critical_time_step(mm, asm.contact_omega2 / contact_scale)
        dta = assembled_time_step(mm)
        lines.append(f"| {label} | {w:.4g} | {w_c / np.sqrt(contact_scale):.4g} | {dt * 1e6:.3f} | "
                     f"{SAFETY * dt * 1e6:.3f} | {dta * 1e6:.3f} | {SAFETY * dta * 1e6:.3f} |")

    row(f"as they are (the fastest element: no. {e}, {m.l0[e] * 1e3:.1f} mm long)", m, 1.0)
    for label, dofs, cs in (("ux x 2", ((0, 2.0),), 1.0), ("ux x 4", ((0, 4.0),), 1.0),
                            ("ux x 8", ((0, 8.0),), 1.0), ("ux x 4, rotary x 4", ((0, 4.0), (2, 4.0)), 1.0),
                            ("ux x 8, rotary x 4", ((0, 8.0), (2, 4.0)), 1.0),
                            ("ux x 4, rotary x 4, uy x 2", ((0, 4.0), (2, 4.0), (1, 2.0)), 2.0)):
        mass = m.mass.copy()
        for d, f in dofs:
            mass[d::3] *= f
        row(label + " (what-if)", dataclasses.replace(m, mass=mass), cs)
    fast, _ = selectively_scaled(m, **FAST)
    row(f"ux x {FAST['horizontal']:g}, rotary x {FAST['rotary']:g}, relative transverse x (1 + {FAST['transverse']:g}) "
        "(the sweep's up to 5 Hz and the FE spring's fast settings)", fast, 1.0)
    lines += ["", "The contact bound is k (1/m_slave + 1/m_master) of the stiffest contact spring; it scales with the "
              "translational (uy) masses only in the last row. The element route combines the element bound and the "
              "contact bound, 2 / sqrt(w_el^2 + w_c^2), as if their fastest modes were one. The assembled bound "
              "(`fem.solver.model.assembled_time_step`, the sweep's `--step-bound assembled`) is the largest frequency of "
              "the assembled mesh with every contact point closed and stuck: the leaves' axial modes (ux) set it, "
              "the contact springs press on the transverse DOFs and hardly raise it, and beyond ux x 4 the "
              "rotary and transverse shear modes of the elements take over; the relative transverse scaling "
              "(`fem.rig.cyclic.selectively_scaled`: a mass coupling of each element's two vertical DOFs, the "
              "vertical masses unchanged) slows the last, and with all three scaled the axial modes set the step "
              "again (the element bound does not see the coupling's gain: its element-wise partition gives the "
              "coupling to elements whose fastest mode has no relative vertical motion).", "",
              "## The cost of one step (one core)", "",
              "| part | time per step [us] (median) | min | max |", "|---|---:|---:|---:|"]
    q_rig = st.q if qs.bolted is None else st.q - qs.q_assembled
    damping = solver_damping(spec, q_rig, m.group, driven=True)
    g0 = st.q[m.group[0]]

    def drive(t):
        return g0 - 0.010 * np.sin(2 * np.pi * 5.0 * t) * np.minimum(t / 0.2, 1.0)

    def time_run(without_contact, model=m):
        solver = ExplicitSolver(model, contact_omega2=asm.contact_omega2, **damping)
        if without_contact:
            solver._contact = lambda state: no_contact()
        s = st.copy()
        solver.run(s, 100, drive=drive, check_energy=not without_contact)
        ts = []
        for _ in range(args.repeats):
            t0 = time.perf_counter()
            solver.run(s, args.steps, drive=drive, sample_every=100, check_energy=not without_contact)
            ts.append((time.perf_counter() - t0) / args.steps * 1e6)
        return ts

    def time_loop(fn, *a):
        fn(1, *a)
        ts = []
        for _ in range(args.repeats):
            t0 = time.perf_counter()
            fn(args.steps, *a)
            ts.append((time.perf_counter() - t0) / args.steps * 1e6)
        return ts

    rng = np.random.default_rng(0)
    v = rng.normal(size=m.n_dof) * 1e-3  # velocities of the size a 5 Hz, 10 mm drive gives
    solver = ExplicitSolver(m, contact_omega2=asm.contact_omega2, **damping)
    beam = time_loop(_beam_loop, m.X0, st.q, v, m.conn, m.l0, m.c0, m.s0, m.EA, m.EI, m.GAs, solver.beta,
                     solver._beta_weight(solver.dt), solver.damping_reference, 0.01,
                     np.zeros((m.conn.shape[0], 6)), np.zeros(m.n_dof), np.zeros(2))
    cb = m.contact.kernel_bundle(m.friction, st.copy().contact)
    contact = time_loop(_contact_loop, m.X0, st.q, v, solver.dt, cb, np.zeros(m.n_dof))
    for label, ts in (("whole step (ExplicitSolver.run)", time_run(False)),
                      ("whole step, the fast settings (the transverse coupling's solve included)",
                       time_run(False, fast)),
                      ("step without contact (no energy check: the contact holds the spring)", time_run(True)),
                      ("beam kernel alone (structural damping on)", beam), ("contact kernel alone", contact)):
        lines.append(f"| {label} | {statistics.median(ts):.2f} | {min(ts):.2f} | {max(ts):.2f} |")
    emit(lines, args.out)


if __name__ == "__main__":
    main()
