"""The surrogate's prior for a spring meshed whole: beam theory over each half (closed form), and the fit to the
spring's own FE that ``--model surrogate`` uses for such springs."""
import dataclasses

import numpy as np
import pytest

from leafspring.fem.spring import load_spring
from leafspring.gap.surrogate import Surrogate

DATA = "leafspring/data/"


def _half_closed_form(spec):
    """Sum over leaves and halves of E w h0^3 / (8 l^3): a parabolic half h = h0 sqrt(u / l) under a tip force."""
    k = 0.0
    for lf in spec.leaves:
        for half in lf.half_lengths:
            l = half - 0.5 * spec.clamp_length
            k += spec.youngs_modulus * spec.width * lf.center_thickness ** 3 / (8.0 * l ** 3)
    return k


def test_whole_spring_prior_is_the_parabolic_closed_form_per_half():
    asym = load_spring(DATA + "asymmetric-spring.toml")
    assert asym.needs_full_model
    fronts = {lf.half_lengths[0] for lf in asym.leaves}
    rears = {lf.half_lengths[1] for lf in asym.leaves}
    assert fronts != rears  # the halves really differ
    # its parabolic leaves (leaf 3 is a thickness table), with thin tips, so that the clipping h >= h_tip the
    # closed form ignores is negligible
    parabolic = [lf for lf in asym.leaves if lf.profile is None]
    assert len(parabolic) == 2
    thin = dataclasses.replace(asym, leaves=tuple(dataclasses.replace(lf, tip_thickness=1e-4 * lf.center_thickness)
                                                  for lf in parabolic))
    assert thin.needs_full_model
    s = Surrogate.from_spring(thin)
    assert s.k1 == pytest.approx(_half_closed_form(thin), rel=2e-3)
    # the clipped tips make the real leaves stiffer, by a few per cent
    real = dataclasses.replace(asym, leaves=tuple(parabolic))
    assert 1.0 < Surrogate.from_spring(real).k1 / s.k1 < 1.06


def test_whole_spring_prior_reduces_to_the_reference_closed_form():
    ref = load_spring()
    closed = Surrogate.from_spring(ref)  # the half-model spring keeps its closed form
    assert closed.k1 == pytest.approx(_half_closed_form(ref), rel=1e-12)
    whole = Surrogate._from_whole_spring(ref)
    assert 1.0 < whole.k1 / closed.k1 < 1.06  # the same beam theory; only the tip clipping differs
    assert whole.mass == pytest.approx(closed.mass, rel=1e-3)


def test_surrogate_rig_of_a_whole_spring_is_fitted_to_its_own_fe(tmp_path, monkeypatch):
    pytest.importorskip("leafspring.fem.rig")
    import leafspring.gap.model as gm

    spring = load_spring(DATA + "wagon-spring-nip-shackle.toml")
    static = [c for c in gm.prior_conditions(spring) if c["kind"] == "static"]
    assert len(static) == 1
    monkeypatch.setattr(gm, "prior_conditions", lambda sp: static)  # the static test alone keeps the test short
    rig = gm.make_rig(spring, "surrogate", element_size=0.04, cache_dir=tmp_path)
    rec = gm.make_rig(spring, "fe", element_size=0.04, cache_dir=tmp_path).record(static[0])

    def err(s):
        f = dataclasses.replace(s, mass=0.0, damping=0.0).force(rec.displacement, rec.time)
        return np.sqrt(np.mean((f - rec.force) ** 2)) / np.ptp(rec.force)

    assert err(rig.surrogate) < 0.02
    assert err(Surrogate.from_spring(spring)) > 0.1  # beam theory alone misses the nip and the shackles

    def no_fe(*a, **k):
        raise AssertionError("the FE ran again although its records and the fit are cached")

    monkeypatch.setattr(gm.FERig, "_run", no_fe)
    again = gm.make_rig(spring, "surrogate", element_size=0.04, cache_dir=tmp_path)
    assert dataclasses.asdict(again.surrogate) == dataclasses.asdict(rig.surrogate)
