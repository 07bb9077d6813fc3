"""Explicit central-difference integration of a :class:`~leafspring.fem.solver.model.Model` and its energy
bookkeeping (its stable step: ``fem.solver.model``; dynamic relaxation on the same loop: ``fem.solver.relaxation``).

Central difference in the leapfrog form (Belytschko, Liu & Moran, *Nonlinear
Finite Elements for Continua and Structures*, 2000, box 6.1):

    v(n+1/2) = v(n-1/2) + dt M^-1 (f_ext(n) + f_c(n) - f_int(n))
    q(n+1)   = q(n) + dt v(n+1/2)

Boundary conditions: ``fixed`` DOFs never move; the ``group`` DOFs are the
vertical DOFs of the rigid centre clamp (all leaves tied to it), which moves as
one body, either displacement-driven (the actuator prescribes its motion) or
force-driven (a rigid body of the clamp's mass under an applied force).

Energy balance (Belytschko et al., sec. 6.2.3; Abaqus/Explicit's ETOTAL): with
half-step kinetic energy KE, strain energy U, stored contact energy Uc, viscous
dissipation Dv, friction dissipation Df (from contact/) and external work W,
    error = |KE + U + Uc + Dv + Df + Dcd - W| / max(KE, U, W, ...)
is reported with every result; the work increments use (q(n+1) - q(n-1))/2,
which makes the half-step kinetic energy balance exact for central difference.
"""
from __future__ import annotations

import math
from collections import namedtuple
from dataclasses import dataclass

import numpy as np
from numba import njit

# NOTE numba's on-disk cache (cache=True) does not notice edits of the kernels _run calls: after changing
# contact/kernels.py or fem/solver/beam.py, delete fem/__pycache__/explicit._run-* (a fresh clone compiles anew).
from leafspring.contact.kernels import contact_forces
from leafspring.contact.model import no_contact

from .beam import internal_forces_relative
from .model import Model, assembled_time_step, critical_time_step

SAFETY = 0.9  # fraction of the element-eigenvalue stability bound used as time step (geometric stiffening margin)
BLOWUP_FACTOR = 0.5  # energy-balance error (fraction of the largest energy) that stops a run as unstable
BLOWUP_MIN_ENERGY = 1e-9  # [J] below this no energy check is meaningful

STATUS_OK, STATUS_NAN, STATUS_CONVERGED = 0, 1, 2  # what _run returns

# energy slots of the accumulator array
E_KIN, E_STRAIN, E_CONTACT_N, E_CONTACT_T, E_FRICTION, E_CONTACT_DAMP, E_VISCOUS, E_EXTERNAL, E_MAX = range(9)
N_ENERGY = 9


# The time loop's inputs as named bundles. Module-level namedtuples: numba types them field by field and
# caches _run with them (cache=True); the contact bundle is leafspring.contact.model.ContactArgs.
Steps = namedtuple("Steps", ("n_steps", "dt", "t0", "sample_every", "dr_tol", "kinetic_damping"))
Beam = namedtuple("Beam", ("X0", "conn", "l0", "c0", "s0", "EA", "EI", "GAs"))  # mesh and sections
# masses and damping; damp_mass: the masses the mass-proportional damping acts on (``mass`` itself unless a
# selective mass scaling has raised some of them: the damping forces stay those of the physical masses);
# mc_w, mc_cp, mc_inv: the transverse mass coupling (``Model.mass_coupling``) as the weights between the uy DOFs of
# nodes k and k + 1 and the Thomas factors of the tridiagonal uy mass matrix (:func:`coupling_factors`); empty: none
Inertia = namedtuple("Inertia", ("mass", "alpha", "beta", "beta_a", "damp_ref", "d_f", "damp_mass", "mc_w", "mc_cp",
                                 "mc_inv"))
Rig = namedtuple("Rig", ("fixed", "group", "group_mass", "mode", "drive", "f_ext", "load"))  # supports, clamp, loads
Fields = namedtuple("Fields", ("q", "v", "energy", "f_int", "f_net", "eint", "f_c"))  # state and work arrays
# per-sample outputs: time, clamp uy, actuator force, clamp acceleration, support reaction (all y)
Samples = namedtuple("Samples", ("t", "u", "f", "a", "r"))
# dynamic relaxation's incremental friction: the converged state it starts from (on=False: not used)
QuasiStaticFriction = namedtuple("QuasiStaticFriction", ("on", "q_conv", "T_conv", "e_conv", "v_rel", "cn_zero"))


def coupling_factors(model):
    """The kernel's view of ``model.mass_coupling``: (w, cp, inv) with w[k] the weight between the uy DOFs of
    nodes k and k + 1 and cp, inv the Thomas factors of the tridiagonal uy mass matrix T (T_kk = m_k + w[k-1] +
    w[k], T_k,k+1 = -w[k]): T x = b is y_k = (b_k + w[k-1] y_k-1) inv[k], x_k = y_k - cp[k] x_k+1. Empty arrays
    without a coupling. T is positive definite (a diagonal of positive masses plus positive semidefinite element
    blocks), so no pivot vanishes."""
    z = np.zeros(0)
    if model.mass_coupling is None or not np.any(model.mass_coupling > 0.0):
        return z, z, z
    n = len(model.X0)
    w = np.zeros(n - 1)
    on = model.mass_coupling > 0.0
    w[model.conn[on, 0]] = model.mass_coupling[on]
    d = model.mass[1::3] + np.r_[0.0, w] + np.r_[w, 0.0]
    cp = np.zeros(n)
    inv = np.zeros(n)
    for k in range(n):
        den = d[k] + (w[k - 1] * cp[k - 1] if k > 0 else 0.0)
        inv[k] = 1.0 / den
        cp[k] = -w[k] * inv[k] if k < n - 1 else 0.0
    return w, cp, inv


class SimulationError(RuntimeError):
    """A run became unstable or invalid; the message names step, time and the likely cause."""


@njit(cache=True, inline="always")
def _clamp_motion(mode, target, q_g, vg_old, dt, gsum, mg):
    """The clamp's half-step velocity v(n+1/2), its acceleration and the force the actuator (or the applied load)
    puts on it: mode 0 displacement-driven to ``target`` at step n+1, mode 1 force-driven by ``target``; ``gsum``
    the net force of the structure on the clamp, ``mg`` its rigid mass."""
    if mode == 0:
        vg = (target - q_g) / dt
    else:
        vg = vg_old + dt * (gsum + target) / mg
    ag = (vg - vg_old) / dt
    return vg, ag, mg * ag - gsum


@njit(cache=True)
def _run(steps, beam, inertia, rig, fields, out, contact, qsf):
    """Advance ``steps.n_steps`` central-difference steps in place (see module docstring).

    The inputs come as named bundles (module-level namedtuples): ``steps`` (:class:`Steps`), ``beam``
    (:class:`Beam`), ``inertia`` (:class:`Inertia`), ``rig`` (:class:`Rig`), ``fields`` (:class:`Fields`, the
    state and work arrays, updated in place), ``out`` (:class:`Samples`, written), ``contact``
    (``leafspring.contact.model.ContactArgs``; ``no_contact()``: none) and ``qsf``
    (:class:`QuasiStaticFriction`).

    mode 0: clamp group displacement-driven, ``drive[k]`` = group displacement (uy) at step k+1;
    mode 1: clamp group force-driven, ``drive[k]`` = applied group force (y) at step k.
    ``load[k]`` scales the external force pattern ``f_ext_pat`` at step k.
    alpha: mass-proportional damping [1/s], acting on the velocity relative to the reference field
    ``damp_ref[i] * v_clamp`` (``damp_ref`` (3n,) the rig's imposed motion per unit clamp velocity; zeros:
    relative to the ground; the clamp's rigid ``group_mass`` is damped with ``1 - damp_ref`` of the first
    group DOF); the stiffness-proportional damping ``beta`` acts on the deformation rates relative to the same
    reference field, low-pass filtered with weight ``beta_a`` (1 = unfiltered; ``d_f`` (n_elem, 3) the
    filter state and last damping forces, see ``leafspring.fem.solver.beam``); dr_tol > 0 switches on the dynamic-relaxation
    convergence test (max |residual| at free DOFs below dr_tol stops the loop).
    Outputs per sample (averaged over the sample's steps): time, group displacement, actuator
    force on the group (y), group acceleration, and the supports' reaction on the structure (y): the sum
    over the fixed vertical DOFs of minus the net force there (what holds them still), so that with no
    external or damping forces actuator + reaction = d/dt (vertical momentum). Returns (status, steps done,
    n_samples).
    The contact bundle is a contact set (``leafspring.contact``; ``sp_mu`` its per-slave friction
    factors); no slave points, no contact.
    qs_friction (dynamic relaxation): friction is evaluated incrementally from the last converged state
    (``q_conv``, ``T_conv``, ``e_conv``) at every pseudo-iteration, as an implicit code would, so the
    fictitious dynamics of the relaxation neither slip nor dissipate: only the converged increment does.
    """
    n_steps, dt, t0, sample_every, dr_tol, kinetic_damping = (steps.n_steps, steps.dt, steps.t0,
                                                              steps.sample_every, steps.dr_tol,
                                                              steps.kinetic_damping)
    X0, conn, l0, c0, s0, EA, EI, GAs = beam.X0, beam.conn, beam.l0, beam.c0, beam.s0, beam.EA, beam.EI, beam.GAs
    mass, alpha, beta, beta_a, damp_ref, d_f = (inertia.mass, inertia.alpha, inertia.beta, inertia.beta_a,
                                                inertia.damp_ref, inertia.d_f)
    damp_mass = inertia.damp_mass
    mc_w, mc_cp, mc_inv = inertia.mc_w, inertia.mc_cp, inertia.mc_inv
    coupled = mc_inv.shape[0] > 0
    fixed, group, group_mass, mode, drive, f_ext_pat, load = (rig.fixed, rig.group, rig.group_mass, rig.mode,
                                                              rig.drive, rig.f_ext, rig.load)
    q, v, energy, f_int, f_net, eint, f_c = (fields.q, fields.v, fields.energy, fields.f_int, fields.f_net,
                                             fields.eint, fields.f_c)
    out_t, out_u, out_f, out_a, out_r = out.t, out.u, out.f, out.a, out.r
    # every field into a local once: a field read inside the loop takes (and drops) a reference every step
    c = contact
    sp_node, sp_off, sp_chain, sp_kn, sp_kt, sp_cn = c.sp_node, c.sp_off, c.sp_chain, c.sp_kn, c.sp_kt, c.sp_cn
    mp_node, mp_off, chain_ptr = c.mp_node, c.mp_off, c.chain_ptr
    mu_s, mu_k, v_s = c.mu_static, c.mu_kinetic, c.v_stribeck
    sp_seg, sp_T, sp_gap, sp_xi, sp_status = c.sp_seg, c.sp_T, c.sp_gap, c.sp_xi, c.sp_status
    e_c, sp_mu, sp_r, mp_r = c.energy, c.sp_mu, c.sp_r, c.mp_r
    qs_friction, q_conv, T_conv, e_conv, v_rel = qsf.on, qsf.q_conv, qsf.T_conv, qsf.e_conv, qsf.v_rel
    cn_zero = qsf.cn_zero
    ndof = q.shape[0]
    ng = group.shape[0]
    has_contact = sp_node.shape[0] > 0
    is_free = np.ones(ndof, dtype=np.bool_)
    is_group = np.zeros(ndof, dtype=np.bool_)
    for k in range(fixed.shape[0]):
        is_free[fixed[k]] = False
    mg = group_mass
    for k in range(ng):
        is_free[group[k]] = False
        is_group[group[k]] = True
        mg += mass[group[k]]
    # with the coupling, every free DOF's velocity increment (uy: solved, the others dt f / m) is made before the
    # update loop, in mc_inc; the uy right-hand sides are scaled by dt at the free DOFs, by 0 at held ones
    mc_inc = np.zeros(ndof if coupled else 0)
    mc_b = np.zeros(mc_inv.shape[0])
    # dt / m of the free DOFs, once per call: the velocity update multiplies instead of dividing per DOF and step
    dt_m = np.zeros(ndof)
    for i in range(ndof):
        if is_free[i]:
            dt_m[i] = dt / mass[i]
    for kk in range(mc_b.shape[0]):
        mc_b[kk] = dt if is_free[3 * kk + 1] else 0.0
    acc_t = 0.0
    acc_u = 0.0
    acc_f = 0.0
    acc_a = 0.0
    acc_r = 0.0
    n_acc = 0
    n_out = 0
    ke_old = energy[E_KIN]
    for k in range(n_steps):
        t = t0 + k * dt
        # --- forces at step n (damping with the lagged velocity v(n-1/2))
        v_ref = v[group[0]] if ng > 0 else 0.0  # lagged clamp velocity v(n-1/2): the reference field's scale
        internal_forces_relative(X0, q, v, conn, l0, c0, s0, EA, EI, GAs, beta, beta_a, damp_ref, v_ref, d_f,
                                 f_int, eint)
        if has_contact and qs_friction:
            for i in range(sp_T.shape[0]):
                sp_T[i] = T_conv[i]
            for i in range(4):
                e_c[i] = e_conv[i]
            for i in range(ndof):
                v_rel[i] = q[i] - q_conv[i]
            contact_forces(X0, q, v_rel, 1.0, sp_node, sp_off, sp_chain, sp_kn, sp_kt, cn_zero, mp_node,
                           mp_off, chain_ptr, mu_s, mu_k, v_s, sp_seg, sp_T, sp_gap, sp_xi, sp_status, f_c, e_c,
                           sp_mu, sp_r, mp_r)
            for i in range(ndof):
                f_int[i] -= f_c[i]
        elif has_contact:
            contact_forces(X0, q, v, dt, sp_node, sp_off, sp_chain, sp_kn, sp_kt, sp_cn, mp_node, mp_off,
                           chain_ptr, mu_s, mu_k, v_s, sp_seg, sp_T, sp_gap, sp_xi, sp_status, f_c, e_c, sp_mu,
                           sp_r, mp_r)
        # the contact forces leave f_int below, in the net-force loop (the quasi-static path already did)
        sub_c = has_contact and not qs_friction
        lk = load[k]
        gsum = 0.0
        rmax = 0.0
        pm = 0.0
        if alpha > 0.0:
            for i in range(ndof):
                if sub_c:
                    f_int[i] -= f_c[i]
                r = f_ext_pat[i] * lk - f_int[i]
                fd = alpha * damp_mass[i] * (v[i] - damp_ref[i] * v_ref)
                f_net[i] = r - fd
                pm += fd * v[i]
                if is_free[i] and abs(r) > rmax:
                    rmax = abs(r)
        else:  # the undamped path: no damping terms at all
            for i in range(ndof):
                if sub_c:
                    f_int[i] -= f_c[i]
                r = f_ext_pat[i] * lk - f_int[i]
                f_net[i] = r
                if is_free[i] and abs(r) > rmax:
                    rmax = abs(r)
        for g in range(ng):
            gsum += f_net[group[g]]
        react = 0.0  # the supports' vertical reaction: minus the net force at the fixed vertical DOFs
        for j in range(fixed.shape[0]):
            if fixed[j] % 3 == 1:
                react -= f_net[fixed[j]]
        if ng > 0 and alpha > 0.0:
            fd = alpha * group_mass * (1.0 - damp_ref[group[0]]) * v_ref
            gsum -= fd
            pm += fd * v_ref
        if ng > 0 and mode == 1 and abs(gsum + drive[k]) > rmax:
            rmax = abs(gsum + drive[k])  # a force-driven clamp must be in balance too
        if not (rmax == rmax) or not (eint[0] == eint[0]):
            return STATUS_NAN, k, n_out
        if dr_tol > 0.0 and rmax < dr_tol:
            # converged only once a driven clamp has reached its prescribed position
            if ng == 0 or mode == 1 or abs(q[group[0]] - drive[k]) <= 1e-14 * (1.0 + abs(drive[k])):
                return STATUS_CONVERGED, k, n_out
        acc_u += q[group[0]] if ng > 0 else 0.0  # the clamp's displacement q(n), before the update below
        # --- half-step velocities v(n+1/2); work over [n-1/2, n+1/2] with v(n) = mean of the two. One pass over
        # the DOFs: the clamp's velocity first (it depends on no free DOF), then per DOF its velocity, kinetic
        # energy and (outside dynamic relaxation) displacement and strain-energy increment; dynamic relaxation's
        # kinetic damping may stop all motion at a kinetic-energy peak, so it moves the DOFs in a pass of its own
        ke = 0.0
        if ng > 0:
            vg_old = v[group[0]]
            vg, ag, f_act = _clamp_motion(mode, drive[k], q[group[0]], vg_old, dt, gsum, mg)
            ke += 0.5 * group_mass * vg * vg
        else:
            vg = vg_old = 0.0
            ag = 0.0
            f_act = 0.0
        dW = 0.0
        dU = 0.0
        move = not kinetic_damping
        if coupled:  # M_yy dv = dt f_net on the uy DOFs: tridiagonal, forward and back substitution
            for i in range(ndof):
                mc_inc[i] = f_net[i] * dt_m[i]
            nn = mc_inv.shape[0]
            y = f_net[1] * mc_b[0] * mc_inv[0]
            mc_inc[1] = y
            for kk in range(1, nn):
                y = (f_net[3 * kk + 1] * mc_b[kk] + mc_w[kk - 1] * y) * mc_inv[kk]
                mc_inc[3 * kk + 1] = y
            for kk in range(nn - 2, -1, -1):
                mc_inc[3 * kk + 1] -= mc_cp[kk] * mc_inc[3 * kk + 4]
        for i in range(ndof):
            if is_free[i]:
                vold = v[i]
                v[i] = vold + (mc_inc[i] if coupled else f_net[i] * dt_m[i])
                dW += f_ext_pat[i] * lk * 0.5 * (vold + v[i]) * dt
            elif is_group[i]:
                v[i] = vg
            vi = v[i]
            ke += 0.5 * mass[i] * vi * vi
            if move:
                q[i] += dt * vi
                dU += 0.5 * f_int[i] * dt * vi
        if ng > 0:
            for g in range(ng):
                dW += (f_ext_pat[group[g]] * lk) * 0.5 * (vg_old + vg) * dt
            dW += f_act * 0.5 * (vg_old + vg) * dt
        if coupled:  # the coupling's kinetic energy, sum of w (v_k - v_k+1)^2 / 2 over the node pairs (w = 0: none)
            for kk in range(mc_w.shape[0]):
                dvk = v[3 * kk + 1] - v[3 * kk + 4]
                ke += 0.5 * mc_w[kk] * dvk * dvk
        if kinetic_damping:
            if ke < ke_old:
                for i in range(ndof):
                    if is_free[i]:
                        v[i] = 0.0
                ke = 0.0
            for i in range(ndof):
                q[i] += dt * v[i]
                dU += 0.5 * f_int[i] * dt * v[i]
        ke_old = ke
        n_acc += 1
        acc_t += t
        acc_f += f_act
        acc_a += ag
        acc_r += react
        energy[E_KIN] = ke
        # strain energy at the half step, U(n) + f_int(n).(q(n+1) - q(n))/2, to pair with the half-step
        # kinetic energy (for stiff contact springs U(n) alone leaves an O(omega dt) bookkeeping error)
        energy[E_STRAIN] = eint[0] + dU
        energy[E_CONTACT_N] = e_c[0]
        energy[E_CONTACT_T] = e_c[1]
        energy[E_FRICTION] = e_c[2]
        energy[E_CONTACT_DAMP] = e_c[3]
        energy[E_VISCOUS] += dt * (eint[1] + pm)
        energy[E_EXTERNAL] += dW
        tot = ke
        if eint[0] > tot:
            tot = eint[0]
        if abs(energy[E_EXTERNAL]) > tot:
            tot = abs(energy[E_EXTERNAL])
        if tot > energy[E_MAX]:
            energy[E_MAX] = tot
        # --- samples: averages over ``sample_every`` steps
        if n_acc == sample_every:
            out_t[n_out] = acc_t / n_acc
            out_u[n_out] = acc_u / n_acc
            out_f[n_out] = acc_f / n_acc
            out_a[n_out] = acc_a / n_acc
            out_r[n_out] = acc_r / n_acc
            n_out += 1
            acc_t = 0.0
            acc_u = 0.0
            acc_f = 0.0
            acc_a = 0.0
            acc_r = 0.0
            n_acc = 0
    return STATUS_OK, n_steps, n_out


@dataclass
class State:
    """Mutable state of a run: time, displacements, velocities, energies, contact history."""

    t: float
    q: np.ndarray
    v: np.ndarray
    energy: np.ndarray
    contact: object = None  # leafspring.contact.model.ContactState, or None
    n_steps: int = 0

    @classmethod
    def zero(cls, model: "Model") -> "State":
        n = model.n_dof
        cs = model.contact.state() if model.contact is not None else None
        return cls(0.0, np.zeros(n), np.zeros(n), np.zeros(N_ENERGY), cs)

    def copy(self) -> "State":
        import copy

        return State(self.t, self.q.copy(), self.v.copy(), self.energy.copy(), copy.deepcopy(self.contact),
                     self.n_steps)

    def energy_balance_error(self) -> float:
        """|KE + U + stored contact + dissipations - external work| / largest energy seen."""
        e = self.energy
        bal = (e[E_KIN] + e[E_STRAIN] + e[E_CONTACT_N] + e[E_CONTACT_T] + e[E_FRICTION] + e[E_CONTACT_DAMP]
               + e[E_VISCOUS] - e[E_EXTERNAL])
        return float(abs(bal) / e[E_MAX]) if e[E_MAX] > BLOWUP_MIN_ENERGY else 0.0

    def energies(self) -> dict:
        e = self.energy
        return {"kinetic_J": e[E_KIN], "strain_J": e[E_STRAIN], "contact_stored_J": e[E_CONTACT_N] + e[E_CONTACT_T],
                "friction_dissipation_J": e[E_FRICTION], "contact_damping_J": e[E_CONTACT_DAMP],
                "viscous_dissipation_J": e[E_VISCOUS], "external_work_J": e[E_EXTERNAL]}


@dataclass(frozen=True)
class Record:
    """Samples of a run: time [s], clamp displacement uy [m], actuator force on the clamp (y) [N],
    clamp acceleration (y) [m/s^2] (each averaged over ``sample_every`` steps), plus the run's counters, and
    ``support_force``: the supports' vertical reaction on the structure (y) [N], the sum over the fixed
    vertical DOFs (rollers, pins, shackle frame pins) of minus the net force there (None where not recorded).
    Without external and damping forces, ``group_force + support_force`` is the rate of change of the model's
    vertical momentum; in a relaxed state it is zero."""

    time: np.ndarray
    group_u: np.ndarray
    group_force: np.ndarray
    group_acc: np.ndarray
    dt: float
    n_steps: int
    energy_balance_error: float
    support_force: np.ndarray = None


class ExplicitSolver:
    """Central-difference integrator over a :class:`Model` (template: owns time, status, counters).

    Parameters
    ----------
    model : Model
    dt : float or None  time step [s]; default SAFETY x the stable estimate. A larger value than the
        estimate is refused unless ``allow_unstable`` (tests only), and then caught when it blows up.
    beta : float [s]    stiffness-proportional damping; alpha : float [1/s] mass-proportional damping.
    damping_reference : (3n,) array or None
        the rig's imposed velocity field per unit clamp velocity; both damping terms act on the motion
        relative to damping_reference * v_clamp (None: on the absolute velocity). See :mod:`leafspring.fem.rig.damping`.
    beta_tau : float [s]  time constant of the first-order low-pass filter on the beta damping's deformation
        rates (0: no filter, classic Rayleigh beta, which bounds the stable step; see below).
    damping_mass : (3n,) array or None  the masses the mass-proportional damping acts on (None: the model's);
        a selectively mass-scaled model passes its physical masses, so that its damping forces stay physical.
    step_bound : ``"element"`` (default: the element-eigenvalue bound plus the contact springs' own bound,
        :func:`~leafspring.fem.solver.model.critical_time_step`) or ``"assembled"`` (the assembled mesh's largest
        frequency with every contact point closed and stuck, :func:`~leafspring.fem.solver.model.assembled_time_step`;
        tighter, as the element bound and the contact bound add as if their fastest modes were one).

    Mass-proportional damping with the lagged velocity v(n-1/2) keeps central difference explicit; its
    stable step is dt <= (2/w_max) sqrt(1 - alpha dt / 2) (from the characteristic polynomial
    z^2 - (2 - alpha dt - w^2 dt^2) z + 1 - alpha dt, Jury's test), a shrink of alpha dt / 4 (~1e-5 for
    structural damping), unlike stiffness-proportional damping (below).
    """

    CHUNK = 20000  # steps per kernel call between Python-side checks (NaN, energy blow-up)

    def __init__(self, model: Model, dt=None, beta=0.0, alpha=0.0, allow_unstable=False, contact_omega2=None,
                 damping_reference=None, beta_tau=0.0, damping_mass=None, step_bound="element"):
        self.model = model
        if step_bound == "element":
            self.dt_crit = critical_time_step(model, contact_omega2)
        elif step_bound == "assembled":
            self.dt_crit = assembled_time_step(model)
        else:
            raise ValueError(f"step_bound = {step_bound!r}: choose 'element' (the element-eigenvalue bound) or "
                             f"'assembled' (the assembled mesh's largest frequency, every contact closed)")
        self.step_bound = step_bound
        self.damping_mass = (model.mass if damping_mass is None
                             else np.ascontiguousarray(damping_mass, dtype=float))
        if self.damping_mass.shape != model.mass.shape:
            raise ValueError(f"damping_mass has shape {self.damping_mass.shape}; expected {model.mass.shape}")
        if alpha > 0:
            # lagged mass-proportional damping: (2/w) sqrt(1 - alpha dt/2) with dt ~ 2/w
            self.dt_crit *= math.sqrt(max(1.0 - alpha * self.dt_crit / 2.0, 0.0))
        if beta > 0 and beta_tau > 0:
            # low-passed stiffness-proportional damping: far above the filter corner 1/tau its force is
            # beta/tau K times the (lagged) displacement increment, at most a stiffness beta/tau K on the fastest
            # mode, which raises w_max by sqrt(1 + beta/tau) at most
            self.dt_crit /= math.sqrt(1.0 + beta / beta_tau)
        if dt is None:
            dt = SAFETY * self.dt_crit
        elif dt > self.dt_crit and not allow_unstable:
            raise SimulationError(f"time step dt = {dt:.3e} s is above the stability limit {self.dt_crit:.3e} s "
                                  f"({self.step_bound} estimate); use dt <= {SAFETY * self.dt_crit:.3e} s or "
                                  f"leave dt unset")
        if beta > 0 and beta_tau <= 0:
            # stiffness-proportional damping lowers the stable step: dt <= 2/w (sqrt(1+xi^2) - xi), xi = beta w/2
            w = 2.0 / self.dt_crit
            xi = 0.5 * beta * w
            limit = 2.0 / w * (math.sqrt(1 + xi * xi) - xi)
            if dt > SAFETY * limit and not allow_unstable:
                dt = SAFETY * limit
        self.dt = float(dt)
        self.beta = float(beta)
        self.beta_tau = float(beta_tau)
        self.alpha = float(alpha)
        self._d_f = np.zeros((model.conn.shape[0], 6))  # filter state of the low-passed beta damping
        n = model.n_dof
        self.damping_reference = (np.zeros(n) if damping_reference is None
                                  else np.ascontiguousarray(damping_reference, dtype=float))
        if self.damping_reference.shape != (n,):
            raise ValueError(f"damping_reference has shape {self.damping_reference.shape}; expected ({n},)")
        self._f_int = np.zeros(n)
        self._f_net = np.zeros(n)
        self._eint = np.zeros(2)
        self._f_c = np.zeros(n)
        self._beam = Beam(model.X0, model.conn, model.l0, model.c0, model.s0, model.EA, model.EI, model.GAs)
        self._no_contact = no_contact() if model.contact is None else None
        self._coupling = coupling_factors(model)
        self._no_coupling = (np.zeros(0),) * 3

    @property
    def last_net_force(self) -> np.ndarray:
        """Net nodal force (external + contact - internal - damping) of the last step computed, (3n,)."""
        return self._f_net

    def quasi_static_friction(self, state, on=True, q_conv=None):
        """The quasi-static friction bundle: the converged state an increment's friction is measured from (the
        state's contact history at entry, and its displacements or ``q_conv`` when a predictor has moved them)."""
        if self.model.contact is None or not on:
            z = np.zeros(0)
            return QuasiStaticFriction(False, z, z, z, z, z)
        cs = state.contact
        q = state.q if q_conv is None else np.asarray(q_conv, dtype=float)
        return QuasiStaticFriction(True, q.copy(), cs.T.copy(), cs.energy.copy(), np.zeros(self.model.n_dof),
                                   np.zeros(self.model.contact.n_slaves))

    def _contact(self, state):
        if self.model.contact is None:
            return self._no_contact
        return self.model.contact.kernel_bundle(self.model.friction, state.contact)

    def run(self, state: State, n_steps: int, *, mode=0, drive=None, f_ext=None, load=None, sample_every=1,
            dr_tol=0.0, kinetic_damping=False, dt=None, mass=None, check_energy=True, qs_friction=None):
        """Advance ``state`` in place by ``n_steps`` steps and return a :class:`Record`.

        drive : callable t -> clamp uy (mode 0) or applied clamp force (mode 1), vectorised over t.
        f_ext : (3n,) force pattern scaled by load(t) (callable, vectorised), default none.
        For dynamic relaxation pass ``dt=1``, fictitious ``mass``, ``dr_tol`` and ``kinetic_damping``;
        the run then stops early once converged (``Record.n_steps`` tells). ``qs_friction``: the relaxation's
        converged state (:meth:`quasi_static_friction`; default: the state at entry of each kernel call).
        """
        m = self.model
        dt = self.dt if dt is None else dt
        # the damping acts on the physical masses (the same array unless selectively scaled); a fictitious
        # relaxation mass carries its own damping, as before, and no mass coupling
        damp_mass = self.damping_mass if mass is None else mass
        coupling = self._coupling if mass is None else self._no_coupling
        mass = m.mass if mass is None else mass
        f_pat = np.zeros(m.n_dof) if f_ext is None else np.asarray(f_ext, dtype=float)
        n_samples = n_steps // sample_every + 1
        out = [np.empty(n_samples) for _ in range(5)]
        n_out = 0
        done = 0
        status = STATUS_OK
        fields = Fields(state.q, state.v, state.energy, self._f_int, self._f_net, self._eint, self._f_c)
        contact = self._contact(state)
        while done < n_steps:
            k = min(self.CHUNK - self.CHUNK % sample_every or sample_every, n_steps - done)
            t = state.t + dt * np.arange(k + 1)
            if drive is None:
                dv = np.zeros(k)
            elif mode == 0:
                dv = np.asarray(drive(t[1:]), dtype=float)  # displacement at the end of each step
            else:
                dv = np.asarray(drive(t[:-1]), dtype=float)
            lv = np.asarray(load(t[:-1]), dtype=float) if load is not None else np.zeros(k)
            status, steps, ns = _run(Steps(k, dt, state.t, sample_every, dr_tol, kinetic_damping), self._beam,
                                     Inertia(mass, self.alpha, self.beta, self._beta_weight(dt),
                                             self.damping_reference, self._d_f, damp_mass, *coupling),
                                     Rig(m.fixed, m.group, m.group_mass, mode, dv, f_pat, lv), fields,
                                     Samples(*(o[n_out:] for o in out)), contact,
                                     qs_friction if qs_friction is not None
                                     else self.quasi_static_friction(state, dr_tol > 0.0))
            n_out += ns
            done += steps
            state.t += steps * dt
            state.n_steps += steps
            if status == STATUS_NAN:
                raise SimulationError(self._nan_message(state, dt))
            if check_energy and dr_tol == 0.0:
                err = state.energy_balance_error()
                if err > BLOWUP_FACTOR:
                    raise SimulationError(
                        f"energy blow-up at step {state.n_steps}, t = {state.t:.6g} s: energy-balance error "
                        f"{err:.2%} of the largest energy. Likely cause: " + self._likely_cause(dt))
            if status == STATUS_CONVERGED:
                break
        t, u, f, a, r = (o[:n_out].copy() for o in out)
        return Record(t, u, f, a, dt=dt, n_steps=done, energy_balance_error=state.energy_balance_error(),
                      support_force=r), status

    def _beta_weight(self, dt):
        """Low-pass weight 1 - exp(-dt / tau) of the beta damping's deformation rates (1: no filter)."""
        return 1.0 if self.beta_tau <= 0.0 else -math.expm1(-dt / self.beta_tau)

    def _likely_cause(self, dt):
        if dt > self.dt_crit:
            return (f"the time step {dt:.3e} s is above the stability limit {self.dt_crit:.3e} s; "
                    f"use the default time step")
        return ("a contact penalty or damping setting too stiff for the time step, or a load far beyond "
                "the spring's range (check the preload and amplitude)")

    def _nan_message(self, state, dt):
        return (f"NaN in the state at step {state.n_steps} (t = {state.t:.6g} s). Likely cause: "
                + self._likely_cause(dt))
