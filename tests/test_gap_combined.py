"""Several effects at once: names, the joint prediction, and the diagnosis of two withheld effects (surrogate)."""
import json

import numpy as np
import pytest

from leafspring.cli import main
from leafspring.fem.spring import load_spring
from leafspring.gap.campaign import read_campaign
from leafspring.gap.diagnose import calibration, diagnose
from leafspring.gap.effects import combined_name, compatible, effect_def, join_params, split_params
from leafspring.gap.features import FEATURES, record_features
from leafspring.gap.model import SurrogateRig
from leafspring.gap.predict import Problem
from leafspring.gap.report import write_report
from leafspring.gap.synth import make_campaign

# a subset of the library keeps the suite fast; it holds each withheld effect and rivals of each
EFFECTS = ("friction_coefficient", "stribeck_friction", "series_compliance", "signal_delay", "force_gain")
TWO = {
    "friction+gain": {"friction_coefficient.mu": 0.25, "force_gain.gain": 1.03},
    "series+delay": {"series_compliance.stiffness": 2e7, "signal_delay.delay": 0.0008},
}


@pytest.fixture(scope="module")
def rig():
    return SurrogateRig(load_spring())


def test_combination_names():
    assert combined_name(["force_gain", "friction_coefficient"]) == "friction_coefficient+force_gain"
    d = effect_def("series_compliance+signal_delay")
    assert [p.name for p in d.params] == ["series_compliance.stiffness", "signal_delay.delay"]
    name, flat = join_params([("signal_delay", {"delay": 1e-3}), ("series_compliance", {"stiffness": 2e7})])
    assert name == "series_compliance+signal_delay"
    assert split_params(name, flat) == [("series_compliance", {"stiffness": 2e7}), ("signal_delay", {"delay": 1e-3})]
    assert not compatible(["friction_coefficient", "stribeck_friction"])  # one friction law
    assert not compatible(["series_compliance", "bushing_viscoelastic", "force_gain"])  # one series element
    assert not compatible(["friction_coefficient", "added_mass", "signal_delay", "force_gain"])  # at most three
    for bad in ("force_gain+friction_coefficient", "friction_coefficient+stribeck_friction", "force_gain+warp"):
        with pytest.raises(ValueError):
            effect_def(bad)


@pytest.mark.parametrize("effect,params", [
    ("friction_coefficient+force_gain", TWO["friction+gain"]),
    ("series_compliance+signal_delay", TWO["series+delay"]),
    ("stribeck_friction+viscous_damping+force_gain", {"stribeck_friction.mu_static": 0.35,
                                                      "stribeck_friction.mu_kinetic": 0.25,
                                                      "stribeck_friction.v_stribeck": 0.05,
                                                      "viscous_damping.damping": 300.0, "force_gain.gain": 0.97}),
])
def test_joint_prediction_is_the_campaign_without_noise(tmp_path, rig, effect, params):
    """With the surrogate as the model the joint prediction at the true parameters is the noise-free record
    make-campaign wrote (the same effects applied to the model in the same order), for static and cyclic tests
    exactly up to the CSV's rounding; impacts through the first-mode map, which keeps their three features."""
    out = tmp_path / "c"
    make_campaign(rig.spring, out, rig, rig.surrogate, effect=effect, params=params, noise=0.0, seed=1, grid="small")
    pb = Problem(read_campaign(out), rig, rig.surrogate)
    moved = 0
    for i, c in enumerate(pb.cases):
        pred, base = pb.predict(i, effect, params), pb.base_feats[i]
        for k in FEATURES[c.test.kind]:
            m = c.meas[k]
            if not np.isfinite(m):
                continue
            # 1e-6 of the scale: the CSV's significant digits. Static tests 1e-4 with a rate effect, which the
            # diagnoser neglects there (quasi-static, as for one effect). Impacts 5e-3 (damping ratio: 0.002, the
            # diagnoser's floor on it): make-campaign's first-mode map is not exact, for one effect alike (a 2e7
            # N/m series spring alone: 0.2 % on the frequency, 0.001 on the damping ratio of impact_2t; 0.34 % on the
            # accelerance with Stribeck friction and a damper).
            rate = any(e in effect for e in ("signal_delay", "viscous_damping", "added_mass"))
            tol = (0.002 if k == "damping_ratio" else 5e-3 * c.scale[k] if c.test.kind == "impact"
                   else (1e-4 if c.test.kind == "static" and rate else 1e-6) * c.scale[k])
            assert abs(pred[k] - m) <= tol, (c.test.name, k, pred[k], m)
            moved += abs(base[k] - m) > 100 * tol
    assert moved >= 5  # the effects did move the features (the check above is not vacuous)


@pytest.mark.parametrize("case", list(TWO))
def test_two_withheld_effects_both_named_and_none_extra(tmp_path, rig, case):
    params = TWO[case]
    effect = combined_name([k.split(".")[0] for k in params])
    out = tmp_path / "camp"
    make_campaign(rig.spring, out, rig, rig.surrogate, effect=effect, params=params, noise=0.002, seed=23,
                  grid="small")
    res = diagnose(read_campaign(out), rig, rig.surrogate, effects=EFFECTS)
    assert res["verdict"] == effect
    assert [e["effect"] for e in res["effects"]] == effect.split("+")
    for e in res["effects"]:
        for k, v in e["parameters"].items():
            true = params[f"{e['effect']}.{k}"]
            assert abs(v - true) <= (0.02 if k == "mu" else 0.1 * abs(true)), (e, true)
            assert e["interval"][k][0] <= v <= e["interval"][k][1]
            assert isinstance(e["weakly_identified"][k], bool)
    steps = res["steps"]
    assert len(steps) == 2 and steps[1]["effects"] == effect.split("+")
    assert steps[1]["gap_after_heldout"] < steps[0]["gap_after_heldout"] - 0.5 < res["gap_before"]
    assert res["unexplained"] is None and res["ranking"][0]["effect"] == effect
    # report.json carries the list; the calibrated spring carries the friction, rig corrections apart
    js = write_report(res, tmp_path / "rep", figures=False)
    assert json.loads((tmp_path / "rep" / "report.json").read_text())["effects"] == json.loads(
        json.dumps(js["effects"]))
    assert effect in (tmp_path / "rep" / "report.md").read_text()
    spec, cal = calibration(res.report, rig.spring)
    fitted = {f"{e['effect']}.{k}": v for e in res["effects"] for k, v in e["parameters"].items()}
    if "friction_coefficient.mu" in params:
        assert spec.friction == pytest.approx(fitted["friction_coefficient.mu"])
        assert cal["spring_properties"] == {"contact.friction": fitted["friction_coefficient.mu"]}
    else:
        assert spec.friction == rig.spring.friction and not cal["spring_properties"]
    assert cal["rig_corrections"] == {k: v for k, v in fitted.items() if not k.startswith("friction")}


def test_cli_makes_a_campaign_of_several_effects(tmp_path, capsys):
    camp = tmp_path / "c"
    assert main(["make-campaign", "--effect", "friction_coefficient+force_gain", "--param",
                 "friction_coefficient.mu=0.25", "--param", "force_gain.gain=1.03", "--grid", "small", "--model",
                 "surrogate", "--out", str(camp)]) == 0
    label = json.loads((tmp_path / "c.label.json").read_text())
    assert label["effect"] == "friction_coefficient+force_gain" and label["in_library"] is True
    assert label["parameters"] == {"friction_coefficient.mu": 0.25, "force_gain.gain": 1.03}
    for argv, msg in ((["--effect", "force_gain+friction_coefficient"], "order"),
                      (["--effect", "friction_coefficient+force_gain", "--param", "mu=0.25"], "unknown parameter")):
        assert main(["make-campaign", *argv, "--model", "surrogate", "--out", str(tmp_path / "x")]) == 2
        err = capsys.readouterr().err
        assert msg in err and "Traceback" not in err


class _PosingAsFE(SurrogateRig):
    """The surrogate posing as the FE, so that the problem runs its friction anchors and bridges from them."""

    name = "fe"


def test_joint_prediction_bridged_from_friction_anchors(tmp_path):
    """With friction anchors (the FE path) a friction law plus rig effects is bridged from the two nearest
    anchors, the rig effects applied to each anchor's record and to the surrogate's; with a model that is the
    surrogate itself every bridge is exact, so the prediction is the transformed record at the law."""
    from leafspring.gap.effects import transform_record

    rig = _PosingAsFE(load_spring())
    out = tmp_path / "c"
    make_campaign(rig.spring, out, rig, rig.surrogate, effect=None, params={}, noise=0.0, seed=1, grid="small")
    pb = Problem(read_campaign(out), rig, rig.surrogate)
    assert len(pb.anchor_sets["friction_coefficient"]) > 1
    mu = 1.05 * pb.mu_nom  # between two anchors
    assert len(pb._weights("friction_coefficient", {"mu": mu})) == 2
    effect = "friction_coefficient+series_compliance+force_gain"
    params = {"friction_coefficient.mu": mu, "series_compliance.stiffness": 3e7, "force_gain.gain": 1.02}
    for i, c in enumerate(pb.cases):
        if c.test.kind == "impact":
            continue
        rec = rig.record(c.cond, friction={"mu": mu})
        rec = transform_record(transform_record(rec, "series_compliance", {"stiffness": 3e7}), "force_gain",
                               {"gain": 1.02})
        want = record_features(c.test.kind, rec, c.cond)
        got = pb.predict(i, effect, params)
        for k in FEATURES[c.test.kind]:
            if np.isfinite(want[k]):  # the same arithmetic on the same records, up to round-off
                assert got[k] == pytest.approx(want[k], rel=1e-9, abs=1e-12 * c.scale[k]), (c.test.name, k)


VELOCITY = ("friction_coefficient", "stribeck_friction", "viscous_damping", "signal_delay")


@pytest.mark.parametrize("effect,params", [
    ("stribeck_friction", {"mu_static": 0.36, "mu_kinetic": 0.26, "v_stribeck": 0.02}),
    ("friction_coefficient+viscous_damping", {"friction_coefficient.mu": 0.24, "viscous_damping.damping": 2000.0}),
])
def test_stribeck_law_against_a_coulomb_mu_with_a_velocity_like_rig_effect(tmp_path, rig, effect, params):
    """A verdict with a Stribeck law is checked against a Coulomb mu plus a viscous damping or a signal delay
    (fewer parameters): each truth keeps its own name, and the Stribeck verdict lists the alternatives it beat."""
    out = tmp_path / "camp"
    make_campaign(rig.spring, out, rig, rig.surrogate, effect=effect, params=params, noise=0.002, seed=29,
                  grid="small")
    res = diagnose(read_campaign(out), rig, rig.surrogate, effects=VELOCITY)
    assert res["verdict"] == effect
    if effect == "stribeck_friction":
        scored = {r["effect"] for r in res["ranking"]}
        assert {"friction_coefficient+viscous_damping", "friction_coefficient+signal_delay"} <= scored


def _candidate(effect, gap, params, n=4, shrink=1.0, zmax=1.0):
    from leafspring.gap.verdict import Candidate

    row = {"effect": effect, "parameters": params, "gap_after_heldout": gap, "zmax_after": zmax, "shrink": shrink,
           "plausibility": []}
    return Candidate(row, np.full(n, gap ** 2), [None] * n)


@pytest.mark.parametrize("alternatives,expect", [("rig", "friction_coefficient+force_gain"),
                                                  ("velocity", "stribeck_friction")])
def test_stribeck_check_takes_a_coulomb_mu_with_any_one_parameter_rig_effect(monkeypatch, alternatives, expect):
    """The rule of the check, its fits stubbed: a Stribeck law (three parameters, held-out gap 0.44) against a
    Coulomb mu with a force gain (two parameters) that leaves no held-out gap in excess of the noise (0.8 <= 1)
    but is not tied with it by the tie margin and a paired bootstrap. The check with every one-parameter rig
    effect takes the set of fewer parameters; the check of viscous damping and signal delay only (the rule
    before) keeps the Stribeck law, whose alternatives it fits (0.93, 3.9) lose by more than the tie margin."""
    from leafspring.gap import diagnose as dg
    from leafspring.gap.verdict import DEFAULTS, Choice

    best = _candidate("stribeck_friction", 0.44, {"mu_static": 0.26, "mu_kinetic": 0.19, "v_stribeck": 0.006})
    singles = [best] + [_candidate(e, g, {}) for e, g in (("friction_coefficient", 4.5), ("force_gain", 18.8),
                                                          ("signal_delay", 13.3), ("viscous_damping", 18.7),
                                                          ("series_compliance", 15.7), ("added_mass", 19.2))]
    gaps = {"friction_coefficient+force_gain": 0.8, "friction_coefficient+signal_delay": 0.93,
            "friction_coefficient+viscous_damping": 3.9, "friction_coefficient+series_compliance": 4.4,
            "friction_coefficient+added_mass": 4.5}
    fitted = []

    def score(pb, name, boots, ss_before, cnt, gap_before, seeds=None):
        fitted.append(name)
        return _candidate(name, gaps[name], {})

    monkeypatch.setattr(dg, "_score", score)
    boots = np.random.default_rng(0).integers(0, 4, size=(200, 4))
    opt = dict(DEFAULTS, stribeck_alternatives=alternatives)
    ch, alts, chain = dg._velocity_alternatives(type("P", (), {"mu_nom": 0.3})(), Choice("stribeck_friction", best, []),
                                                [best], singles, boots, None, None, 18.7, 41.6, opt)
    assert ch.verdict == expect and ch.best.effect == expect
    want = {"friction_coefficient+viscous_damping", "friction_coefficient+signal_delay"}
    assert set(fitted) == (want | {"friction_coefficient+force_gain", "friction_coefficient+series_compliance",
                                   "friction_coefficient+added_mass"} if alternatives == "rig" else want)
    assert chain[-1] is ch.best


def test_unknown_diagnosis_option_is_refused(tmp_path, rig):
    out = tmp_path / "camp"
    make_campaign(rig.spring, out, rig, rig.surrogate, effect=None, params={}, noise=0.002, seed=3, grid="small")
    with pytest.raises(ValueError, match="stribeck_alternatives"):
        diagnose(read_campaign(out), rig, rig.surrogate, effects=VELOCITY, options={"stribeck_alternatives": "all"})
    with pytest.raises(ValueError, match="no_such_option"):
        diagnose(read_campaign(out), rig, rig.surrogate, effects=VELOCITY, options={"no_such_option": 1})
