"""Diagnosis on small surrogate campaigns: none, a library effect, a blind label, the CLI."""
import json
from dataclasses import replace

import numpy as np

import pytest

from leafspring.cli import main
from leafspring.fem.spring import load_spring
from leafspring.gap.campaign import read_campaign
from leafspring.gap.diagnose import diagnose
from leafspring.gap.model import SurrogateRig
from leafspring.gap.synth import make_campaign

EFFECTS = ("series_compliance", "friction_coefficient", "signal_delay")  # a subset keeps CI fast


@pytest.fixture(scope="module")
def rig():
    return SurrogateRig(load_spring())


def _campaign(tmp_path, rig, effect, params, seed, noise=0.002):
    out = tmp_path / f"camp_{effect}_{seed}"
    label = make_campaign(rig.spring, out, rig, rig.surrogate, effect=effect, params=params, noise=noise, seed=seed,
                          grid="small")
    return out, label


def test_effect_free_campaign_is_none(tmp_path, rig):
    out, _ = _campaign(tmp_path, rig, None, {}, seed=101)
    rep = diagnose(read_campaign(out), rig, rig.surrogate, effects=EFFECTS)
    assert rep["verdict"] == "none"


def test_series_compliance_found_and_gap_shrinks(tmp_path, rig):
    out, _ = _campaign(tmp_path, rig, "series_compliance", {"stiffness": 6e7}, seed=102)
    rep = diagnose(read_campaign(out), rig, rig.surrogate, effects=EFFECTS)
    assert rep["verdict"] == "series_compliance"
    best = rep["ranking"][0]
    assert best["shrink"] > 0.8
    assert best["parameters"]["stiffness"] == pytest.approx(6e7, rel=0.1)
    assert set(best) >= {"effect", "parameters", "gap_before", "gap_after_heldout", "shrink"}


def _strip(rep):
    return json.dumps({k: v for k, v in rep.items() if not k.startswith("_") and k != "elapsed_s"},
                      sort_keys=True, default=str)


def test_diagnoser_cannot_read_the_label(tmp_path, rig):
    """The label sits outside the campaign folder; deleting it, or planting a garbled/misleading label
    inside the folder, leaves the diagnosis byte-for-byte the same."""
    out, label = _campaign(tmp_path, rig, "signal_delay", {"delay": 0.002}, seed=103)
    assert label.parent != out and label.exists()
    assert json.loads(label.read_text())["effect"] == "signal_delay"
    ref = _strip(diagnose(read_campaign(out), rig, rig.surrogate, effects=EFFECTS))
    label.unlink()
    assert _strip(diagnose(read_campaign(out), rig, rig.surrogate, effects=EFFECTS)) == ref
    (out / "label.json").write_text('{"effect": "series_compliance", "parameters": {"stiffness": 1e7}}')
    (out / "campaign.label.json").write_bytes(b"\x00garbled\xff")
    assert _strip(diagnose(read_campaign(out), rig, rig.surrogate, effects=EFFECTS)) == ref


def test_cli_make_and_diagnose(tmp_path, capsys):
    camp, rep = tmp_path / "c", tmp_path / "rep"
    assert main(["make-campaign", "--effect", "force_gain", "--param", "gain=1.03", "--noise", "0.002", "--seed", "7",
                 "--out", str(camp), "--grid", "small", "--model", "surrogate"]) == 0
    assert (tmp_path / "c.label.json").exists() and not (camp / "c.label.json").exists()
    assert main(["simulate-campaign", str(camp), "--out", str(tmp_path / "sim"), "--model", "surrogate"]) == 0
    assert len(read_campaign(tmp_path / "sim").tests) == len(read_campaign(camp).tests)
    assert main(["diagnose", str(camp), "--out", str(rep), "--model", "surrogate"]) == 0
    js = json.loads((rep / "report.json").read_text())
    assert js["verdict"] == "force_gain"
    assert {"verdict", "ranking", "localization"} <= set(js)
    assert (rep / "report.md").exists() and (rep / "heatmap.png").exists()
    assert main(["make-campaign", "--effect", "warp_drive", "--out", str(tmp_path / "x"), "--model", "surrogate"]) == 2
    assert "warp_drive" in capsys.readouterr().err


def test_tie_is_reported_with_a_separating_test(tmp_path, rig):
    """Cyclic tests alone cannot tell a parallel damper from a force channel that leads (negative delay,
    c ~ -k tau); with noise they tie, and an impact test (the damper damps it, the delay does not) separates them."""
    out, _ = _campaign(tmp_path, rig, "viscous_damping", {"damping": 2000.0}, seed=5, noise=0.01)
    m = out / "campaign.toml"
    m.write_text("\n\n".join(b for b in m.read_text().split("\n\n")
                             if 'kind = "impact"' not in b and 'kind = "static"' not in b))
    rep = diagnose(read_campaign(out), rig, rig.surrogate, effects=("viscous_damping", "signal_delay",
                                                                    "series_compliance"))
    assert {rep["verdict"], *rep["ties"]} == {"viscous_damping", "signal_delay"}
    assert rep["separating_test"]["test"]["kind"] == "impact"


def test_effect_outside_the_library_is_unexplained(tmp_path, rig):
    """A slow drift of the displacement sensor is no library effect: the verdict must not name one."""
    out, label = _campaign(tmp_path, rig, "displacement_drift", {"rate": 3e-5}, seed=104)
    assert json.loads(label.read_text())["in_library"] is False
    rep = diagnose(read_campaign(out), rig, rig.surrogate, effects=EFFECTS)
    assert rep["verdict"] == "unexplained"
    assert rep["localization"]["summary"]["worst_test"]


class _AnchoredRig(SurrogateRig):
    """The surrogate posing as the FE (so the diagnosis runs its friction anchors), optionally with an
    impact acceleration that jumps erratically with the friction law, as a stick-slip pulse response can."""

    name = "fe"

    def __init__(self, spring, erratic=0.0):
        super().__init__(spring)
        self.erratic = erratic

    def record(self, cond, friction=None, fixture_mass=0.0):
        r = super().record(cond, friction, fixture_mass)
        if self.erratic and friction and cond["kind"] == "impact":
            u = np.sin(1e4 * sum(friction.values()))  # deterministic, "random" per law, in [-1, 1]
            r = replace(r, acceleration=r.acceleration * (1.0 + self.erratic * u))
        return r


def test_bridged_friction_prediction_uncertainty(tmp_path):
    """Leave-one-anchor-out: a model that the surrogate bridges exactly gives no prediction
    uncertainty; an accelerance that jumps with the friction law gives one of the jumps' size, on
    that feature only, and only for the friction candidates."""
    from leafspring.gap.predict import Problem

    spring = load_spring()
    smooth, erratic = _AnchoredRig(spring), _AnchoredRig(spring, erratic=0.4)
    out, _ = _campaign(tmp_path, smooth, None, {}, seed=7)
    camp = read_campaign(out)
    law = {"mu_static": 0.31, "mu_kinetic": 0.26, "v_stribeck": 0.05}
    pb = Problem(camp, smooth, smooth.surrogate)
    for eff, params in (("friction_coefficient", {"mu": 0.28}), ("stribeck_friction", law)):
        for i in range(len(pb.cases)):
            assert max(pb.prediction_sigma(i, eff, params).values()) < 1e-9 * max(pb.cases[i].scale.values())
    pb = Problem(camp, erratic, erratic.surrogate)
    imp = [i for i, c in enumerate(pb.cases) if c.test.kind == "impact"]
    rest = [i for i, c in enumerate(pb.cases) if c.test.kind != "impact"]
    assert imp and rest
    rel = [pb.prediction_sigma(i, "stribeck_friction", law)["accelerance"] / pb.base_feats[i]["accelerance"] for i in imp]
    # the jumps have a standard deviation 0.4 / sqrt 2 = 0.28; a prediction misses the jump at the law and
    # the blended jumps of the anchors: sqrt(1 + sum w^2) x 0.28 in [0.28, 0.40]; a 13-anchor estimate is rough
    assert all(0.1 < r < 0.6 for r in rel), rel
    for i in rest:
        assert max(pb.prediction_sigma(i, "stribeck_friction", law).values()) < 1e-9 * max(pb.cases[i].scale.values())
    assert pb.prediction_sigma(imp[0], "series_compliance", {"stiffness": 1e8}) == {}
    # the candidate's z-scores carry it: the erratic feature's |z| can only shrink
    for i in imp:
        z_plain = pb.z(i, pb.predict(i, "stribeck_friction", law))
        z_cand = pb.zc(i, "stribeck_friction", law)
        assert np.all(np.abs(z_cand) <= np.abs(z_plain) + 1e-12)
