"""The quasi-static driver of the rig tests: a displacement-controlled path by dynamic relaxation.

Conventions of the spring file: displacement = downward motion of the centre clamp
from the (assembled) free state [m]; force = actuator force on the clamp, positive pushing
down [N]. The half model's forces are doubled (symmetry about x = 0); a whole spring
(``fem.assembly.fullmesh``) is first bolted together (``fem.rig.bolting``), and every test starts there. Gravity is
left out: the spring's weight (about 30 kg) is 0.5 % of the 6.5 t preload.

Besides the driver: the preload step every rig test starts with (:func:`preload_to`), the largest
penetration of a relaxed state and the assembly view the result plots take.
"""
from __future__ import annotations

import math

import numpy as np

from leafspring.contact.model import max_penetration

from leafspring.fem.assembly.assemble import Assembly, contact_dr_stiffness
from leafspring.fem.solver.explicit import E_CONTACT_N, E_CONTACT_T, E_FRICTION, E_STRAIN, ExplicitSolver, SimulationError, State
from leafspring.fem.solver.relaxation import dr_masses, relax

PRELOAD_TOL = 0.002  # the held preload is reached within this fraction


class QuasiStatic:
    """Displacement-controlled quasi-static path by dynamic relaxation (same kernels as the explicit run).

    Each increment is relaxed until the largest out-of-balance force at the free DOFs is below
    ``settings.dr_tol x preload`` (the stated residual). Friction is path dependent: the contact
    history carries over from increment to increment, and each increment's friction is measured from the
    last converged state.

    An increment that continues the direction of the one before starts from the secant predictor (the last two
    converged states extrapolated linearly in the clamp displacement) rather than from the last converged state:
    the relaxation then only removes the predictor's error, not the whole increment's deflection shape, in
    about a third of the iterations (``benchmarks/results/static_speed.md``). The converged state is the same
    within the stated residual; a reversal, the first increment and a state changed from outside start from the
    last converged state.
    """

    def __init__(self, asm: Assembly):
        self.asm = asm
        self.solver = ExplicitSolver(asm.model, contact_omega2=asm.contact_omega2)
        self._contact_k = contact_dr_stiffness(asm)
        self.state = State.zero(asm.model)
        self.tol = asm.settings.dr_tol * asm.spec.preload
        self.iterations = 0
        self.max_penetration = 0.0  # largest penetration / local thickness along the path
        self.factor = asm.mesh.symmetry_factor  # full-spring / model forces (2: half model)
        # the assembly step (a whole spring: the bolt closes the leaves, fem.rig.bolting); the half model's
        # free state is its bolted state (concentric leaves, zero-gap liners: no nip)
        self.bolted = None
        self.u_ref = 0.0  # clamp uy of the assembled free state: the zero of the rig displacement
        self._e0 = self._f0 = 0.0
        if asm.mesh.full is not None:
            from .bolting import bolt

            self.bolted = bolt(asm, self.solver, self.state, self.tol, self._contact_k)
            self.iterations += self.bolted.iterations
            self.u_ref = self.bolted.u_ref
            self._e0, self._f0 = self.bolted.stored_energy, self.bolted.friction_dissipation
        self._path = [(0.0, self.state.q.copy())]  # the last two converged increments (d, q): the secant

    @property
    def interleaf_preload(self) -> list:
        """Contact normal force of the assembled spring per interface (leaf k on the one below) [N]."""
        if self.bolted is None:
            return [0.0] * (self.asm.spec.n_leaves - 1)
        return list(self.bolted.interleaf_preload_N)

    @property
    def q_assembled(self):
        """Displacements of the assembled free state (3n,) [m, rad] (zeros for the half model)."""
        return np.zeros(self.asm.model.n_dof) if self.bolted is None else self.bolted.q

    def clamp_uy(self, d):
        """Clamp uy [m] at rig displacement ``d`` (down positive) from the assembled free state."""
        return -d if self.u_ref == 0.0 else self.u_ref - d

    def rig_displacement(self, uy):
        """Rig displacement (down positive) [m] of clamp uy values ``uy`` [m]."""
        return -uy if self.u_ref == 0.0 else self.u_ref - uy

    def displacement(self) -> float:
        return float(self.rig_displacement(self.state.q[self.asm.model.group[0]]))

    def _predict(self, d: float) -> None:
        """Move ``state.q`` to the secant predictor of the increment to ``d`` where the class docstring says so."""
        if len(self._path) < 2 or not np.array_equal(self._path[-1][1], self.state.q):
            return  # the first increment, or the state was changed since the last one
        (d1, q1), (d2, q2) = self._path
        if d2 == d1 or (d - d2) * (d2 - d1) <= 0.0:
            return  # a reversal (or no step): the secant of the other direction is no guide
        dq = (q2 - q1) * ((d - d2) / (d2 - d1))
        dq[self.asm.model.fixed] = 0.0
        self.state.q += dq

    def move_to(self, d: float) -> float:
        """Relax at clamp displacement ``d`` (down positive) [m]; returns the rig force [N]."""
        q_conv = self.state.q.copy()
        self._predict(d)
        # masses refreshed from the current geometry at every increment (the leaves turn as they bend)
        mass = dr_masses(self.asm.model, self._contact_k, q=self.state.q)
        self.iterations += relax(self.solver, self.state, mode=0, drive_value=self.clamp_uy(d), tol=self.tol,
                                 mass=mass, q_conv=q_conv)
        self._path = [self._path[-1], (d, self.state.q.copy())]
        if self.asm.model.contact is not None:
            self.max_penetration = max(self.max_penetration, penetration_fraction(self.asm, self.state))
        return self.force()

    def force(self) -> float:
        """Actuator force of the relaxed state (full spring, down positive) [N]."""
        # at convergence the solver's last net force (elastic + contact, no damping) at the clamp DOFs is
        # the structure's push on the clamp; the actuator balances it (x2 for the half model)
        return self.factor * float(np.sum(self.solver.last_net_force[self.asm.model.group]))

    def stored_energy(self) -> float:
        """Strain + stored contact energy of the full spring [J], from the assembled free state."""
        e = self.state.energy
        return self.factor * float(e[E_STRAIN] + e[E_CONTACT_N] + e[E_CONTACT_T]) - self._e0

    def friction_dissipation(self) -> float:
        """Friction dissipation of the full spring since the assembled free state [J]."""
        return self.factor * float(self.state.energy[E_FRICTION]) - self._f0


def check_preload(P: float) -> None:
    """Raise ``ValueError`` unless the preload ``P`` [N] is a finite positive force."""
    if not (math.isfinite(P) and P > 0):
        raise ValueError(f"preload = {float(P)!r} N must be a positive force (e.g. 29420)")


def preload_to(qs: QuasiStatic, P: float):
    """Load the clamp quasi-statically (monotonic, displacement control) until the force is P (within PRELOAD_TOL).

    Returns (d_pre, F_pre, W_pre) with W_pre the external work of the path [J].
    """
    d, F, W = 0.0, 0.0, 0.0
    d_try = 1e-4
    F_try = qs.move_to(d_try)
    W += 0.5 * F_try * d_try
    d, F = d_try, F_try
    k = F / d
    for _ in range(200):
        if abs(F - P) <= PRELOAD_TOL * P:
            return d, F, W
        step = (P - F) / k
        if step > 0:
            step = min(step, 0.1 * P / k) if F < 0.8 * P else step * 0.98  # approach from below
        d_new = d + step
        F_new = qs.move_to(d_new)
        W += 0.5 * (F + F_new) * (d_new - d)
        if d_new != d:
            k = max((F_new - F) / (d_new - d), 0.1 * k)
        d, F = d_new, F_new
    raise SimulationError(f"preload {P:.6g} N not reached (force {F:.6g} N at {d:.6g} m)")


def penetration_fraction(asm, state) -> float:
    """Largest penetration / local thickness of a state's slave points (the thickness of their nodes)."""
    h = asm.mesh.node_thickness[asm.model.contact.sp_node]
    return max_penetration(state.contact.gap, h).fraction


def assembly_view(asm, qs):
    """What the assembly plot needs: the mesh, the assembled displacements, the interface forces."""
    view = {"mesh": asm.mesh, "q": qs.q_assembled, "interleaf_preload_N": qs.interleaf_preload}
    if qs.bolted is not None:
        view.update(points=qs.bolted.contact_points, point_forces=qs.bolted.contact_forces,
                    point_interfaces=qs.bolted.contact_interfaces)
    return view
