"""Dynamic relaxation (Underwood 1983) on the explicit solver's own loop: fictitious masses that make
dt = 1 stable (:func:`dr_masses`) and the relaxation of a load step to static equilibrium (:func:`relax`),
the quasi-static path of the static test, the preload and the assembly step.
"""
from __future__ import annotations

import numpy as np

from .beam import local_stiffness
from .explicit import (E_CONTACT_DAMP, E_CONTACT_N, E_CONTACT_T, E_EXTERNAL, E_FRICTION, E_MAX, E_STRAIN,
                       STATUS_CONVERGED, STATUS_OK, ExplicitSolver, SimulationError, State)
from .model import Model

DR_MASS_MARGIN = 2.5  # DR masses x Gershgorin bound: with kinetic damping a reset every step is gradient descent, stable only for dt^2 lambda < 2


def dr_masses(model: Model, extra_translational=None, q=None, isotropic=False) -> np.ndarray:
    """Fictitious nodal masses for dynamic relaxation with dt = 1 (Underwood 1983).

    m_i = DR_MASS_MARGIN * (1/4) * sum_j |K_ij| of the assembled small-strain stiffness (Gershgorin), which
    makes dt = 1 stable; ``extra_translational`` (3n,) adds stiffness sums of contact springs. The element
    directions are those of the configuration ``q`` (default: the initial one): the bound is per direction,
    so it holds while the elements turn little from there; refresh the masses as a path rotates them.
    ``isotropic`` gives both translational DOFs of a node the larger of the two: rotation invariant, stable
    for any rotation within the relaxation (large-rotation problems such as the elastica), but slower.
    """
    K = local_stiffness(model.l0, model.EA, model.EI, model.GAs)
    if q is None:
        c, s = model.c0, model.s0
    else:
        x = model.X0 + q.reshape(-1, 3)[:, :2]
        d = x[model.conn[:, 1]] - x[model.conn[:, 0]]
        ln = np.hypot(d[:, 0], d[:, 1])
        c, s = d[:, 0] / ln, d[:, 1] / ln
    T = np.zeros((len(c), 6, 6))
    for a in (0, 3):
        T[:, a, a], T[:, a, a + 1], T[:, a + 1, a], T[:, a + 1, a + 1], T[:, a + 2, a + 2] = c, s, -s, c, 1.0
    Kg = np.einsum("eki,ekl,elj->eij", T, K, T)
    rows = np.abs(Kg).sum(axis=2)
    m = np.zeros(model.n_dof)
    for a in (0, 1):
        for d in range(3):
            np.add.at(m, 3 * model.conn[:, a] + d, rows[:, 3 * a + d])
    if extra_translational is not None:
        m += extra_translational
    if isotropic:
        mt = np.maximum(m[0::3], m[1::3])
        m[0::3] = mt
        m[1::3] = mt
    return DR_MASS_MARGIN * 0.25 * m


def relax(solver: ExplicitSolver, state: State, *, mode=0, drive_value=0.0, f_ext=None, load_value=0.0,
          tol=1e-3, max_iter=200000, mass=None, q_conv=None):
    """Dynamic relaxation to static equilibrium with the same kernels (kinetic damping, dt = 1).

    Converged when the largest out-of-balance force at the free DOFs is below ``tol`` [N or N m].
    Returns the number of iterations; raises :class:`SimulationError` if not converged in ``max_iter``.
    The pseudo-dynamics carry no physical energy: the state's accumulators are restored, the strain and
    stored contact energy are those of the relaxed state, and the external work is credited with the
    change of stored energy plus friction loss (a quasi-static path: work in = energy stored + dissipated).

    Friction is incremental from the converged state at entry, over the whole relaxation (as an implicit code
    would): its contact history and its displacements, or ``q_conv`` when the caller has moved ``state.q`` to
    a predicted start (:meth:`leafspring.fem.rig.quasistatic.QuasiStatic.move_to`); the state's energies are
    still those of the converged state then.
    """
    mass = dr_masses(solver.model, q=state.q) if mass is None else mass
    saved = state.energy.copy()
    t_saved = state.t
    state.energy[:] = 0.0
    state.v[:] = 0.0
    done = 0
    status = STATUS_OK
    qsf = solver.quasi_static_friction(state, True, q_conv)  # one increment: from the same converged state
    try:
        while done < max_iter:
            n = min(ExplicitSolver.CHUNK, max_iter - done)
            rec, status = solver.run(state, n, mode=mode, drive=lambda t: np.full(len(t), drive_value),
                                     f_ext=f_ext, load=(lambda t: np.full(len(t), load_value)),
                                     sample_every=n, dr_tol=tol, kinetic_damping=True, dt=1.0, mass=mass,
                                     check_energy=False, qs_friction=qsf)
            done += rec.n_steps
            if status == STATUS_CONVERGED:
                break
    finally:
        strain = state.energy[E_STRAIN]
        before = saved[E_STRAIN] + saved[E_CONTACT_N] + saved[E_CONTACT_T] + saved[E_FRICTION] + saved[E_CONTACT_DAMP]
        state.energy[:] = saved
        state.energy[E_STRAIN] = strain
        if state.contact is not None:  # stored contact energy and friction loss of the relaxed path are real
            state.energy[E_CONTACT_N:E_CONTACT_DAMP + 1] = state.contact.energy
        after = (state.energy[E_STRAIN] + state.energy[E_CONTACT_N] + state.energy[E_CONTACT_T]
                 + state.energy[E_FRICTION] + state.energy[E_CONTACT_DAMP])
        state.energy[E_EXTERNAL] += after - before
        state.energy[E_MAX] = max(state.energy[E_MAX], abs(state.energy[E_EXTERNAL]), strain)
        state.t = t_saved
        state.v[:] = 0.0
    if status != STATUS_CONVERGED:
        raise SimulationError(f"dynamic relaxation did not reach the residual {tol:.3g} in {max_iter} iterations "
                              f"(clamp value {drive_value:.6g}); refine the load increments or raise max_iter")
    return done
