"""Reference records, the model-form budget, plausibility flags, calibration (tiny surrogate campaigns)."""
import json
import sys
from pathlib import Path

import numpy as np
import pytest

from leafspring.cli import main
from leafspring.fem.spring import load_spring
from leafspring.gap.budget import budget_path, load_budget, measure_budget, write_budget
from leafspring.gap.campaign import read_campaign
from leafspring.gap.diagnose import calibration, diagnose
from leafspring.gap.features import cyclic_features, static_features
from leafspring.gap.model import SurrogateRig
from leafspring.gap.reference import loop_record, static_record
from leafspring.gap.synth import make_campaign
from leafspring.gap.verdict import plausibility

EFFECTS = ("series_compliance", "friction_coefficient", "force_gain")


@pytest.fixture(scope="module")
def rig():
    return SurrogateRig(load_spring())


def _loop(n=100, x_pre=0.0276, A=0.005, k=2.7e6, w=6000.0):
    th = 2 * np.pi * np.arange(1, n + 1) / n
    x = x_pre + A * np.sin(th)
    F = 64000 + k * (x - x_pre) + w * np.cos(th)  # an elliptic loop
    return x, F


def test_loop_record_is_the_rig_time_base():
    x, F = _loop()
    r = loop_record(x, F, 0.005, 2.0, n_cycles=4)
    assert r.time[-1] == pytest.approx(2.0)  # 4 cycles at 2 Hz
    assert np.allclose(r.displacement, 0.0276 + 0.005 * np.sin(4 * np.pi * r.time), atol=1e-12)
    f = cyclic_features(r.time, r.displacement, r.force, 2.0)
    assert f["S"] == pytest.approx(0.5 * np.ptp(F) / 0.005, rel=0.01)
    with pytest.raises(ValueError, match="phase"):
        loop_record(x[::-1], F, 0.005)


def test_static_record_from_a_path():
    x = np.concatenate([np.linspace(0, 0.04, 50), np.linspace(0.04, 0.01, 40)[1:], np.linspace(0.01, 0.03, 30)[1:]])
    F = 2.5e6 * x
    r = static_record(x, F)
    assert np.all(np.diff(r.time) > 0) and r.time[-1] == pytest.approx(100.0)
    assert static_features(r.time, r.displacement, r.force, 64000.0)["k_secant"] == pytest.approx(2.5e6, rel=1e-3)


class _FakeFE(SurrogateRig):
    """The surrogate dressed as a cached FE rig (a budget lives with the FE's cache)."""

    name = "fe"

    def __init__(self, spring, cache_dir):
        super().__init__(spring)
        self.cache_dir = Path(cache_dir)
        from leafspring.fem.assembly.assemble import SolverSettings

        self.settings = SolverSettings()


def test_budget_is_measured_stored_and_widens_sigma(tmp_path, rig):
    fe = _FakeFE(rig.spring, tmp_path / "cache")
    cond = {"name": "cyclic_A5_f2", "kind": "cyclic", "preload": rig.spring.preload, "amplitude": 0.005,
            "frequency": 2.0}
    ref = rig.record(cond)
    ref = type(ref)("cyclic", ref.time, displacement=ref.displacement, force=ref.force * 1.01)  # a 1 % "model error"
    b = measure_budget(fe, [(cond, ref)], source="test")
    assert b["relative"]["cyclic"]["S"] == pytest.approx(0.01 / 1.01, rel=0.02)
    assert budget_path(rig) is None and load_budget(rig) is None
    p = write_budget(fe, b)
    assert p.parent.name == rig.spring.content_hash() and load_budget(fe)["relative"] == b["relative"]
    out = tmp_path / "c"
    make_campaign(rig.spring, out, rig, rig.surrogate, effect="force_gain", params={"gain": 1.005}, noise=0.0005,
                  seed=3, grid="small")
    camp = read_campaign(out)
    r0 = diagnose(camp, rig, rig.surrogate, effects=EFFECTS, budget=None)
    r1 = diagnose(camp, rig, rig.surrogate, effects=EFFECTS, budget=b)
    assert r0["model_budget"] is None and r1["model_budget"]["relative"] == b["relative"]
    assert r1["gap_before_noise_only"] == pytest.approx(r0["gap_before"])
    assert r1["gap_before"] < r0["gap_before"]  # a 0.5 % gain hides inside a 1 % model budget on S ...
    assert r0["verdict"] == "force_gain"  # ... that the noise alone resolves
    assert "gap_after_heldout_noise_only" in r1["ranking"][0]


def test_plausibility_flags():
    assert any("bound" in f for f in plausibility("stribeck_friction",
                                                  {"mu_static": 0.4, "mu_kinetic": 0.03, "v_stribeck": 1.0}))
    assert any("kinetic" in f for f in plausibility("stribeck_friction",
                                                    {"mu_static": 0.4, "mu_kinetic": 0.1, "v_stribeck": 0.05}))
    assert plausibility("stribeck_friction", {"mu_static": 0.32, "mu_kinetic": 0.3, "v_stribeck": 0.05}) == []
    assert plausibility("friction_coefficient", {"mu": 0.35}) == []
    assert plausibility("signal_delay", {"delay": 0.01})
    # FE anchors 0.6..1.4 x nominal: flagged at or beyond the outermost ones, not inside (mu 0.2 and 0.4 on 0.3)
    assert any("anchor" in f for f in plausibility("friction_coefficient", {"mu": 0.4199}, 0.3, fe_anchors=True))
    assert any("anchor" in f for f in plausibility("friction_coefficient", {"mu": 0.45}, 0.3, fe_anchors=True))
    assert any("anchor" in f for f in plausibility("friction_coefficient", {"mu": 0.1801}, 0.3, fe_anchors=True))
    for mu in (0.2, 0.33, 0.3599, 0.4024):
        assert plausibility("friction_coefficient", {"mu": mu}, 0.3, fe_anchors=True) == [], mu


def test_calibration_separates_spring_and_rig(rig):
    spring = rig.spring
    rep = {"verdict": "friction_coefficient", "ranking": [{"effect": "friction_coefficient", "parameters": {"mu": 0.37}}]}
    spec, cal = calibration(rep, spring)
    assert spec.friction == 0.37 and cal["rig_corrections"] == {}
    rep = {"verdict": "series_compliance", "ranking": [{"effect": "series_compliance", "parameters": {"stiffness": 2e7}}]}
    spec, cal = calibration(rep, spring)
    assert spec == spring and cal["rig_corrections"] == {"series_compliance.stiffness": 2e7}
    spec, cal = calibration({"verdict": "none", "ranking": []}, spring)
    assert spec == spring


def test_cli_calibrated_spring(tmp_path):
    camp, rep, out = tmp_path / "c", tmp_path / "rep", tmp_path / "cal" / "spring.toml"
    assert main(["make-campaign", "--effect", "friction_coefficient", "--param", "mu=0.36", "--noise", "0.001",
                 "--seed", "5", "--out", str(camp), "--grid", "small", "--model", "surrogate"]) == 0
    assert main(["diagnose", str(camp), "--out", str(rep), "--model", "surrogate", "--no-plots",
                 "--calibrated-spring", str(out)]) == 0
    js = json.loads((rep / "report.json").read_text())
    assert js["verdict"] == "friction_coefficient"
    assert load_spring(out).friction == pytest.approx(0.36, abs=0.02)
    assert js["calibration"]["spring_properties"]["contact.friction"] == pytest.approx(load_spring(out).friction)
    assert "Calibration" in (rep / "report.md").read_text()


def test_independent_campaign_builder(tmp_path):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
    import bench_gap_independent as b

    x, F = _loop()
    spring = load_spring()
    cond = {"name": "cyclic_A5_f2", "kind": "cyclic", "preload": spring.preload, "amplitude": 0.005, "frequency": 2.0}
    recs = [(cond, loop_record(x, F, 0.005)), (dict(cond, name="cyclic_A5b_f2"), loop_record(x, F, 0.005))]
    out = b.build_campaign(tmp_path / "camps" / "k1", recs, "force_gain", {"gain": 1.02}, seed=1,
                           label_path=tmp_path / "labels" / "k1.json")
    camp = read_campaign(out)
    assert [t.name for t in camp.tests] == ["cyclic_A5_f2", "cyclic_A5b_f2"]
    assert not any(p.suffix == ".json" for p in out.iterdir())
    assert json.loads((tmp_path / "labels" / "k1.json").read_text())["effect"] == "force_gain"
    assert np.ptp(camp.tests[0].force) == pytest.approx(1.02 * np.ptp(F), rel=0.02)
    assert len(b.plan("indep1")) >= 30


def test_cyclic_budget_by_amplitude():
    from leafspring.gap.budget import relative_for

    b = {"relative": {"cyclic": {"E": 0.06}, "static": {"k_secant": 0.003}},
         "cyclic_by_amplitude": {"0.0005": {"E": 0.06}, "0.005": {"E": 0.005}, "0.01": {"E": 0.004}}}
    assert relative_for(b, "cyclic", {"amplitude": 0.007})["E"] == 0.005  # the larger of the bracketing two
    assert relative_for(b, "cyclic", {"amplitude": 0.02})["E"] == 0.004  # the nearest outside the range
    assert relative_for(b, "cyclic", {"amplitude": 0.001})["E"] == 0.06
    assert relative_for(b, "static", {}) == {"k_secant": 0.003}
    assert relative_for(None, "cyclic", {"amplitude": 0.01}) == {} and relative_for(b, "impact", {}) == {}


class _ScaledFE(_FakeFE):
    """A fake FE whose force is the surrogate's times ``gain`` (a stand-in for a finer mesh or another penalty)."""

    def __init__(self, spring, cache_dir, gain, **settings):
        super().__init__(spring, cache_dir)
        from dataclasses import replace

        self.gain = gain
        self.settings = replace(self.settings, **settings)

    def record(self, cond, friction=None, fixture_mass=0.0):
        r = super().record(cond, friction, fixture_mass)
        return type(r)(r.kind, r.time, displacement=r.displacement, force=r.force * self.gain)


def test_budget_parts_add_as_root_sum_of_squares(tmp_path, rig):
    fe = _FakeFE(rig.spring, tmp_path / "cache")
    cond = {"name": "cyclic_A5_f2", "kind": "cyclic", "preload": rig.spring.preload, "amplitude": 0.005,
            "frequency": 2.0}
    r = rig.record(cond)
    ref = type(r)("cyclic", r.time, displacement=r.displacement, force=r.force * 1.01)
    mesh = _ScaledFE(rig.spring, tmp_path / "cache", 1.004, element_size=0.01)
    pens = [_ScaledFE(rig.spring, tmp_path / "cache", g) for g in (0.997, 1.002)]
    b0 = measure_budget(fe, [(cond, ref)])
    b = measure_budget(fe, [(cond, ref)], mesh_rig=mesh, penalty_rigs=pens)
    parts = b["per_test"]["cyclic_A5_f2"]["components"]
    assert set(parts) == {"reference", "mesh", "penalty"} and b["components"] == ["reference", "mesh", "penalty"]
    assert parts["mesh"]["S"] == pytest.approx(0.004, rel=0.02)
    assert parts["penalty"]["S"] == pytest.approx(0.003, rel=0.02)  # the larger of the two penalty changes
    want = np.sqrt(parts["reference"]["S"] ** 2 + 0.004 ** 2 + 0.003 ** 2)
    assert b["relative"]["cyclic"]["S"] == pytest.approx(want, rel=0.02)
    assert b["relative"]["cyclic"]["S"] > b0["relative"]["cyclic"]["S"] == pytest.approx(parts["reference"]["S"])
    assert b0["components"] == ["reference"] and b["version"] == 2
    assert b["per_test"]["cyclic_A5_f2"]["reference_signed"]["S"] < 0  # FE - reference: the reference is 1 % higher


def test_penalty_and_mesh_settings_of_the_sensitivity():
    from dataclasses import asdict

    from leafspring.fem.assembly.assemble import SolverSettings
    from leafspring.gap.budget import penalty_shrink, sensitivity_settings

    s0 = SolverSettings()
    for f in (2.0, 0.5):
        s = penalty_shrink(f, s0.contact_dt_shrink)  # k_n ~ 1/shrink^2 - 1 (contact.model.penalty_stiffness)
        assert (1 / s ** 2 - 1) / (1 / s0.contact_dt_shrink ** 2 - 1) == pytest.approx(f)
    assert penalty_shrink(1.0, 0.9) == pytest.approx(0.9)
    st = sensitivity_settings(s0)
    assert st["mesh"].element_size == pytest.approx(0.5 * s0.element_size)
    assert st["penalty"][0].contact_dt_shrink < s0.contact_dt_shrink < st["penalty"][1].contact_dt_shrink
    for s in [st["mesh"], *st["penalty"]]:  # nothing else changes
        diff = {k for k, v in asdict(s).items() if asdict(s0)[k] != v}
        assert diff <= {"element_size", "contact_dt_shrink"} and len(diff) == 1


def test_stale_budget_is_used_with_a_note_and_replaced_by_a_current_one(tmp_path, rig, caplog, monkeypatch):
    import leafspring.gap.budget as budget
    from leafspring.gap.budget import BUDGET_VERSION
    from leafspring.io import write_json

    monkeypatch.setattr(budget, "SHIPPED_DIR", tmp_path / "none-shipped")  # a spring without a shipped budget

    fe = _FakeFE(rig.spring, tmp_path / "cache")
    assert budget_path(fe, 1) != budget_path(fe) and BUDGET_VERSION == 2
    old = {"version": 1, "relative": {"cyclic": {"S": 0.01}}, "cyclic_by_amplitude": {}}
    budget_path(fe, 1).parent.mkdir(parents=True)
    write_json(budget_path(fe, 1), old)
    got = load_budget(fe)
    assert got["relative"] == old["relative"] and "mesh" in got["stale"] and "--budget" in got["stale"]
    assert "version 1" in caplog.text
    cond = {"name": "cyclic_A5_f2", "kind": "cyclic", "preload": rig.spring.preload, "amplitude": 0.005,
            "frequency": 2.0}
    write_budget(fe, measure_budget(fe, [(cond, rig.record(cond))]))
    got = load_budget(fe)
    assert got["version"] == 2 and "stale" not in got


def test_floor_is_the_verdict_rule():
    from leafspring.gap.verdict import DEFAULTS, within_floor

    assert within_floor(DEFAULTS["none_rms"], DEFAULTS["none_zmax"])
    assert not within_floor(DEFAULTS["none_rms"] + 0.01, 1.0)
    assert not within_floor(1.0, DEFAULTS["none_zmax"] + 0.01)
    assert within_floor(3.0, 9.0, dict(DEFAULTS, none_rms=4.0, none_zmax=10.0))
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
    import bench_gap_blind
    import bench_gap_independent

    for m in (bench_gap_blind, bench_gap_independent):  # no second floor left to score with
        assert not hasattr(m, "VISIBLE_RMS") and not hasattr(m, "VISIBLE_ZMAX")


def test_parameter_interval_covers_the_truth_and_grows_with_the_budget(tmp_path, rig):
    from leafspring.gap.fit import parameter_uncertainty
    from leafspring.gap.predict import Problem

    out = tmp_path / "c"
    make_campaign(rig.spring, out, rig, rig.surrogate, effect="signal_delay", params={"delay": 4e-4}, noise=0.0005,
                  seed=4, grid="small")
    camp = read_campaign(out)
    res = {}
    for name, b in (("none", None), ("budget", {"relative": {"cyclic": {"E": 0.01, "phase": 0.02, "D": 0.01}}})):
        pb = Problem(camp, rig, rig.surrogate, budget=b)
        idx = list(range(len(pb.cases)))
        p, _ = pb.fit("signal_delay", idx)
        res[name] = parameter_uncertainty(pb, "signal_delay", p, idx)["delay"]
    assert res["none"]["model_form_bound"] == 0.0 and res["budget"]["model_form_bound"] > 0
    assert res["none"]["noise_sd"] > 0
    for u in res.values():
        assert u["interval"][0] <= 4e-4 <= u["interval"][1]
    assert np.ptp(res["budget"]["interval"]) > np.ptp(res["none"]["interval"])
    assert not res["none"]["weakly_identified"]


# --- the budget shipped for the reference spring: a first diagnosis on a fresh cache carries it

#: the springs a budget is shipped for: the reference (None) and the asymmetric spring meshed whole
SHIPPED_SPRINGS = (None, "asymmetric-spring.toml")


def _spring_file(name):
    return None if name is None else str(Path(__file__).resolve().parents[1] / "leafspring" / "data" / name)


def _shipped(name=None):
    from leafspring.gap.budget import shipped_budget_path
    from leafspring.gap.model import FERig

    rig = FERig(load_spring(_spring_file(name)), cache_dir="/nonexistent-leafspring-cache")  # default settings; nothing is run
    p = shipped_budget_path(rig)
    assert p is not None and p.exists(), f"no budget shipped for {name or 'the reference spring'} at the default settings: {p}"
    return rig, p, json.loads(p.read_text())


@pytest.mark.parametrize("name", SHIPPED_SPRINGS)
def test_shipped_budget_is_tied_to_the_inputs_it_was_measured_from(name):
    """The shipped file names the spring hash, solver settings, versions, features and the SHA-256 of every
    CalculiX result file it was measured from; all must still be those of this repository (otherwise
    re-measure: python benchmarks/bench_gap_independent.py --budget --ship [--spring FILE])."""
    from leafspring.gap.budget import BUDGET_VERSION, budget_inputs

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
    import bench_gap_independent as bench

    rig, p, b = _shipped(name)
    amps = tuple(b["amplitudes_m"])
    files = bench.calculix_files(0.3, amps, spring_file=_spring_file(name))
    assert sorted(f.name for f in files) == sorted(b["inputs"]["calculix_sha256"])  # the files the bench reads now
    assert b["inputs"] == budget_inputs(rig, files)
    assert b["version"] == BUDGET_VERSION and set(b["components"]) == {"reference", "mesh", "penalty"}
    assert sorted(b["per_test"]) == sorted(c["name"] for c, _ in bench.base_records(0.3, amps, spring_file=_spring_file(name)))


@pytest.mark.parametrize("name", SHIPPED_SPRINGS)
def test_shipped_budget_is_consistent_in_itself(name):
    """Per test and feature the combined value is the root sum of squares of its stored parts, and the
    per-kind maxima are the maxima over the tests (stored numbers re-derived: rel 1e-12 covers the last
    bit of a sqrt)."""
    _, _, b = _shipped(name)
    for name, t in b["per_test"].items():
        for k, v in t["relative_error"].items():
            rss = np.sqrt(sum(t["components"].get(c, {}).get(k, 0.0) ** 2 for c in ("reference", "mesh", "penalty")))
            assert v == pytest.approx(rss, rel=1e-12), (name, k)
            assert t["components"]["reference"][k] == pytest.approx(abs(t["reference_signed"][k]), rel=1e-12)
    for kind, d in b["relative"].items():
        for k, v in d.items():
            assert v == pytest.approx(max(t["relative_error"][k] for t in b["per_test"].values()
                                          if t["kind"] == kind and k in t["relative_error"]), rel=1e-12)


def test_a_fresh_cache_uses_the_shipped_budget_and_the_report_says_so(tmp_path, rig):
    from leafspring.gap.budget import load_budget, write_budget
    from leafspring.gap.model import FERig
    from leafspring.gap.report import write_report

    fe = FERig(load_spring(), cache_dir=tmp_path / "fresh")
    got = load_budget(fe)
    _, p, shipped = _shipped()
    assert got is not None and got["origin"] == "shipped" and got["relative"] == shipped["relative"]
    out = tmp_path / "c"
    make_campaign(rig.spring, out, rig, rig.surrogate, effect=None, params={}, noise=0.002, seed=5, grid="small")
    res = diagnose(read_campaign(out), rig, rig.surrogate, effects=EFFECTS, budget=got)
    assert res["model_budget"]["origin"] == "shipped"
    write_report(res, tmp_path / "rep", figures=False)
    md = (tmp_path / "rep" / "report.md").read_text()
    assert f"Model-form budget: shipped with leafspring for this spring and solver settings (`{p.name}`" in md
    assert "not measured" not in md
    # a budget measured into the cache (the user's own) takes precedence over the shipped one
    mine = dict(shipped, relative={"cyclic": {"S": 0.5}})
    write_budget(fe, mine)
    got = load_budget(fe)
    assert got["origin"] == "cache" and got["relative"] == {"cyclic": {"S": 0.5}}
