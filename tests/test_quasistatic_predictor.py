"""The quasi-static path's secant predictor (fem.rig.quasistatic.QuasiStatic, issue 23).

An increment that continues the direction of the last one starts the relaxation from the last two converged
states extrapolated, so the relaxation removes only the predictor's error. The claims checked here:

* the converged path is the one without the predictor, within what the stated residual allows: its stiffness
  and its force curve are compared with a relaxation 20 times tighter (the reference), and the predictor's
  stiffness is as close to it as the plain start's; the work and friction loss of the path, which depend on
  where each branch's last increment lands, with the plain path of the same residual. The residual is ``dr_tol x preload`` at each free DOF; the clamp force sums some 200 of
  them, so a relaxed clamp force is good to about 200 x 1e-5 = 2e-3 of the preload, the tolerance used below;
* friction still dissipates what it did: each increment's friction is measured from the last converged state,
  not from the predicted start (an earlier draft measured it from the start, and the hysteresis vanished);
* the predictor pays: fewer than half the relaxation iterations (a count, not a time);
* no predictor across a reversal, for the first increment, or after the state was changed from outside.
"""
import dataclasses

import numpy as np
import pytest

from leafspring.fem.assembly.assemble import SolverSettings, assemble
from leafspring.fem.rig import quasistatic, static_test
from leafspring.fem.spring import load_spring

SPEC = load_spring()
COARSE = SolverSettings(element_size=0.04)
TIGHT = dataclasses.replace(COARSE, dr_tol=COARSE.dr_tol / 20)
RESIDUAL_SHARE = 2e-3  # the clamp force's share of the stated residual: ~200 DOFs x dr_tol (1e-5)


@pytest.fixture(scope="module")
def paths():
    """The static test with the predictor, without it, and with a 20 x tighter relaxation (the reference)."""
    with_predictor = static_test(SPEC, COARSE)
    reference = static_test(SPEC, TIGHT)
    mp = pytest.MonkeyPatch()
    mp.setattr(quasistatic.QuasiStatic, "_predict", lambda self, d: None)
    try:
        plain = static_test(SPEC, COARSE)
    finally:
        mp.undo()
    return with_predictor, plain, reference


def test_the_predictor_converges_to_the_same_path(paths):
    pred, plain, ref = paths
    P = SPEC.preload
    for key in ("secant_stiffness_N_per_m", "deflection_at_preload_m"):
        e_pred = abs(pred.summary[key] / ref.summary[key] - 1.0)
        e_plain = abs(plain.summary[key] / ref.summary[key] - 1.0)
        assert e_pred < RESIDUAL_SHARE, (key, e_pred)
        assert e_pred <= max(2.0 * e_plain, 2e-4), (key, e_pred, e_plain)
    # the load branch force by force against the reference (its increments are sized from its first one's
    # stiffness, so they sit at slightly other displacements: the reference is interpolated to the predictor's)
    a, b = pred.branch == "load", ref.branch == "load"
    x = pred.displacement[a]
    inside = x <= ref.displacement[b].max()
    F_ref = np.interp(x[inside], ref.displacement[b], ref.force[b])
    assert np.max(np.abs(pred.force[a][inside] - F_ref)) < RESIDUAL_SHARE * P
    # the whole path against the plain start of the same residual: the same first increment, so the same
    # increments and the same reversal points (the branches after a reversal depend on where it was)
    assert np.array_equal(pred.displacement, plain.displacement)
    assert np.max(np.abs(pred.force - plain.force)) < RESIDUAL_SHARE * P
    # what depends on where each branch's last increment lands (its work, friction loss, hysteresis) is
    # compared with the plain path of the same residual, which lands there too
    for key in ("friction_dissipation_J", "external_work_J", "loop_energy_J"):
        assert pred.summary[key] == pytest.approx(plain.summary[key], rel=RESIDUAL_SHARE), key
    assert abs(pred.summary["hysteresis_width_N"] - plain.summary["hysteresis_width_N"]) < RESIDUAL_SHARE * P
    assert pred.summary["friction_dissipation_J"] > 0.1 * pred.summary["external_work_J"]  # friction is there
    assert pred.summary["energy_balance_error"] < 1e-3


def test_the_predictor_takes_fewer_than_half_the_iterations(paths):
    pred, plain, _ = paths
    assert pred.summary["dr_iterations"] < 0.5 * plain.summary["dr_iterations"]


def test_no_predictor_at_a_reversal_the_first_step_or_after_an_outside_change(monkeypatch):
    qs = quasistatic.QuasiStatic(assemble(SPEC, COARSE))
    starts = []
    relax = quasistatic.relax

    def spy(solver, state, **kw):
        starts.append(not np.array_equal(state.q, kw["q_conv"]))  # True: the start was predicted
        return relax(solver, state, **kw)

    monkeypatch.setattr(quasistatic, "relax", spy)
    for d in (1e-3, 2e-3, 3e-3, 2.5e-3, 2e-3):  # first, second (one converged step behind), third, reversal, on
        qs.move_to(d)
    assert starts == [False, True, True, False, True]
    qs.state.q[qs.asm.model.group] -= 1e-5  # a state changed from outside: the secant is no guide
    qs.move_to(1.5e-3)
    assert starts[-1] is False
