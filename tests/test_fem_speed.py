"""Speed measures that must not change a result: each is checked bit for bit against the path without it
(same code, same machine, so bit-identity is the right test here).

* the per-process preload cache of ``fem.rig.dynamic_run.preloaded_start``: a point started from a cached preload
  is the point started from a fresh one, and a run cannot alter what the cache hands to the next.
"""
import numpy as np

import leafspring.fem.rig.dynamic_run as dynamic_run
from leafspring.fem.assembly.assemble import SolverSettings
from leafspring.fem.rig import cyclic_test
from leafspring.fem.spring import load_spring

COARSE = SolverSettings(element_size=0.04)


def _point(spec):
    return cyclic_test(spec, 0.004, 8.0, min_cycles=2, max_cycles=2, settings=COARSE, force_channel="supports")


def _same(a, b):
    assert np.array_equal(a.time, b.time)
    assert np.array_equal(a.force, b.force)
    for c in a.channel_forces:
        assert np.array_equal(a.channel_forces[c], b.channel_forces[c])
    assert a.summary == b.summary


def test_cached_preload_gives_the_fresh_result():
    spec = load_spring()
    dynamic_run._PRELOADS.clear()
    fresh = _point(spec)
    assert len(dynamic_run._PRELOADS) == 1  # the preload was stored
    hit = _point(spec)  # from the cache, after a run that moved its own copy
    _same(fresh, hit)
    dynamic_run._PRELOADS.clear()
    _same(fresh, _point(spec))


def test_preload_cache_keys_on_spring_preload_and_settings():
    spec = load_spring()
    dynamic_run._PRELOADS.clear()
    a = dynamic_run.preloaded_start(spec, None, COARSE)
    b = dynamic_run.preloaded_start(spec, 0.9 * spec.preload, COARSE)
    assert len(dynamic_run._PRELOADS) == 2
    assert b[4] < a[4]  # a lower preload, a smaller preload deflection: not the cached one
    c = dynamic_run.preloaded_start(spec, None, SolverSettings(element_size=0.05))
    assert len(dynamic_run._PRELOADS) == 3 and c[2].mesh.n_elem != a[2].mesh.n_elem
    again = dynamic_run.preloaded_start(spec, None, COARSE)
    assert again[6] is not a[6] and np.array_equal(again[6].q, a[6].q)  # a copy, never the object handed out
    a[6].q[:] += 1.0  # a caller's edit of its state ...
    assert not np.array_equal(dynamic_run.preloaded_start(spec, None, COARSE)[6].q, a[6].q)  # ... stays its own


# ---------------------------------------------------------------------------------------------
# mass scaling of slow points (fem.rig.cyclic.cyclic_test's mass_scaling_frequency; the sweep's default)
# ---------------------------------------------------------------------------------------------

def test_mass_scale_is_off_at_and_above_its_frequency():
    from leafspring.fem.rig.cyclic import mass_scale

    assert mass_scale(1.0, 2.0) == 4.0 and mass_scale(1.5, 2.0) == (2.0 / 1.5) ** 2
    assert mass_scale(0.5, 2.0) == 4.0  # at most MASS_SCALE_MAX
    assert mass_scale(2.0, 2.0) == 1.0 and mass_scale(8.0, 2.0) == 1.0
    assert mass_scale(0.5, None) == 1.0 and mass_scale(0.5, 0.0) == 1.0


def test_a_point_at_or_above_the_scaling_frequency_is_the_unscaled_point():
    spec = load_spring()
    plain = _point(spec)
    scaled = cyclic_test(spec, 0.004, 8.0, min_cycles=2, max_cycles=2, settings=COARSE, force_channel="supports",
                         mass_scaling_frequency=8.0)
    assert scaled.summary.pop("mass_scale") == 1.0 and scaled.summary.pop("inertia_bound_N_per_m") == 0.0
    scaled.summary.pop("inertia_bound_fraction")
    for k in ("mass_scale", "inertia_bound_N_per_m", "inertia_bound_fraction"):
        plain.summary.pop(k)
    _same(plain, scaled)


def test_mass_scaling_changes_the_loop_by_less_than_its_bound():
    # 0.8 Hz scaled to the inertia of 1.6 Hz (M = 4, a step twice as long): the actuator's S may fall by
    # at most the stiffness the added inertia implies, (M - 1) m_c w^2 (the point's inertia_bound_fraction);
    # the loop energy is friction and the real masses' damping: D within 2 %
    spec = load_spring()
    kw = dict(min_cycles=2, max_cycles=2, settings=COARSE)
    plain = cyclic_test(spec, 0.006, 0.8, **kw)
    scaled = cyclic_test(spec, 0.006, 0.8, mass_scaling_frequency=1.6, **kw)
    s, p = scaled.summary, plain.summary
    assert s["mass_scale"] == 4.0
    assert abs(s["time_step_s"] / p["time_step_s"] - 2.0) < 0.01  # sqrt(M), up to whole steps per cycle
    bound = s["inertia_bound_fraction"]
    assert 0.0005 < bound < 0.02  # a real bound at this frequency, not zero
    dS = s["stiffness_N_per_m"] / p["stiffness_N_per_m"] - 1.0
    assert -bound <= dS <= 0.1 * bound  # the added inertia lowers the actuator's S, by no more than the bound
    for c in ("actuator", "supports", "compensated"):
        assert abs(s["channels"][c]["damping_D"] / p["channels"][c]["damping_D"] - 1.0) < 0.02
    assert s["energy_balance_error"] < 0.01


def test_sweep_refuses_a_negative_mass_scaling_frequency(tmp_path, capsys):
    from leafspring.cli import main

    code = main(["sweep", "--amplitudes", "0.005", "--frequencies", "1", "--mass-scaling-frequency", "-1",
                 "--out", str(tmp_path / "s")])
    err = capsys.readouterr().err
    assert code == 2 and "--mass-scaling-frequency" in err and not (tmp_path / "s").exists()


def test_preload_cache_can_be_turned_off(monkeypatch):
    monkeypatch.setattr(dynamic_run, "PRELOAD_CACHE_SIZE", 0)
    dynamic_run._PRELOADS.clear()
    dynamic_run.preloaded_start(load_spring(), None, COARSE)
    assert not dynamic_run._PRELOADS
    import pytest

    with pytest.raises(ValueError, match="LEAFSPRING_PRELOAD_CACHE='four'"):
        dynamic_run._cache_size("four")


def test_sweep_help_states_the_largest_mass_scale():
    # the parser is built without importing the FE (fast --help), so its help text writes the cap out
    from leafspring.cli import build_parser
    from leafspring.fem.rig.cyclic import MASS_SCALE_MAX

    sweep = build_parser()._subparsers._group_actions[0].choices["sweep"]
    text = next(a.help for a in sweep._actions if "--mass-scaling-frequency" in a.option_strings)
    assert f"at most {MASS_SCALE_MAX:g}," in text


# ---------------------------------------------------------------------------------------------
# the horizontal (ux) mass scaling and the assembled step bound (the sweep's defaults)
# ---------------------------------------------------------------------------------------------

def test_horizontal_scale_one_and_the_element_bound_are_the_point_as_it_was():
    """Off (scale 1, element bound: the rig commands' defaults) the point is bit for bit the point without the
    options; and a scale above the point's frequency limit is off too."""
    spec = load_spring()
    plain = _point(spec)
    for kw in ({"horizontal_mass_scale": 1.0, "step_bound": "element"},
               {"horizontal_mass_scale": 4.0, "horizontal_scaling_frequency": 5.0}):
        other = cyclic_test(spec, 0.004, 8.0, min_cycles=2, max_cycles=2, settings=COARSE, force_channel="supports",
                            **kw)
        _same(plain, other)


def test_horizontal_mass_scaling_keeps_the_loop_and_lengthens_the_step():
    """ux masses x 4 with the assembled bound at 4 Hz, A = 4 mm: the step is at least 1.5 x the element one,
    and S and D of every channel move by less than the sweep's goals (0.5 %, 2 %); the horizontal inertia's
    own bound on S is recorded and small."""
    spec = load_spring()
    kw = dict(min_cycles=3, max_cycles=3, settings=COARSE)
    plain = cyclic_test(spec, 0.004, 4.0, **kw)
    fast = cyclic_test(spec, 0.004, 4.0, horizontal_mass_scale=4.0, step_bound="assembled", **kw)
    p, s = plain.summary, fast.summary
    assert s["time_step_s"] > 1.5 * p["time_step_s"]
    assert s["horizontal_mass_scale"] == 4.0 and s["step_bound"] == "assembled"
    assert 0.0 < s["horizontal_inertia_bound_fraction"] < 1e-4
    for c in ("actuator", "supports", "compensated"):
        assert abs(s["channels"][c]["stiffness_N_per_m"] / p["channels"][c]["stiffness_N_per_m"] - 1.0) < 0.005
        assert abs(s["channels"][c]["damping_D"] / p["channels"][c]["damping_D"] - 1.0) < 0.02
    assert s["energy_balance_error"] < 0.01


def test_a_bad_horizontal_scale_or_step_bound_is_refused():
    import pytest

    spec = load_spring()
    with pytest.raises(ValueError, match="horizontal_mass_scale"):
        cyclic_test(spec, 0.004, 4.0, horizontal_mass_scale=0.5, settings=COARSE)
    with pytest.raises(ValueError, match="step_bound"):
        cyclic_test(spec, 0.004, 4.0, step_bound="fastest", settings=COARSE)


# ---------------------------------------------------------------------------------------------
# continuation: a point started from the top of the stroke of the point before (the sweep's default)
# ---------------------------------------------------------------------------------------------

def test_a_continued_point_is_the_point_in_half_the_cycles():
    """4 mm: 5 Hz continued from the 4 Hz loop's top against 5 Hz from the preload. The continued one needs no
    run-in (its first cycle counts), so fewer cycles; S within 0.5 % and D within 2 % of the standalone point
    (the issue's bounds), every channel. The state survives its JSON form exactly."""
    import json

    from leafspring.fem.rig.cyclic import Continuation

    spec = load_spring()
    kw = dict(settings=COARSE, max_cycles=6)
    plain = cyclic_test(spec, 0.004, 5.0, **kw)
    first = cyclic_test(spec, 0.004, 4.0, hand_over=True, **kw)
    c = first.continuation
    back = Continuation.from_json(json.loads(json.dumps(c.as_json())))
    assert back.arrays.keys() == c.arrays.keys()
    for k in c.arrays:
        assert back.arrays[k].dtype == c.arrays[k].dtype and np.array_equal(back.arrays[k], c.arrays[k])
    cont = cyclic_test(spec, 0.004, 5.0, start=back, hand_over=True, **kw)
    assert cont.summary["cycles"] < plain.summary["cycles"]
    for ch in ("actuator", "supports", "compensated"):
        p, q = plain.summary["channels"][ch], cont.summary["channels"][ch]
        assert abs(q["stiffness_N_per_m"] / p["stiffness_N_per_m"] - 1.0) < 0.005
        assert abs(q["damping_D"] / p["damping_D"] - 1.0) < 0.02
    assert cont.continuation is not None and cont.summary["energy_balance_error"] < 0.01


def test_a_continuation_refuses_another_amplitude():
    import pytest

    spec = load_spring()
    c = cyclic_test(spec, 0.004, 4.0, settings=COARSE, max_cycles=3, hand_over=True).continuation
    with pytest.raises(ValueError, match="amplitude"):
        cyclic_test(spec, 0.005, 5.0, settings=COARSE, max_cycles=3, start=c)


def test_the_sweep_command_continues_and_records_its_settings(tmp_path):
    """`leafspring sweep` on the FE rig: continuation on, the assembled step, the horizontal, rotary and transverse
    scales (8, 4, 4) up to 5 Hz and the continued points' mass-scale cap in every point's key (surfaces.json's
    point_kwargs); the points of an
    amplitude hand their state on (each file holds it) and the later ones need no run-in."""
    import json

    from leafspring.cli import main

    out = tmp_path / "s"
    assert main(["sweep", "--amplitudes", "0.004", "--frequencies", "1", "6", "--element-size", "0.04",
                 "--workers", "1", "--no-plots", "--force-channel", "supports", "--out", str(out)]) == 0
    meta = json.loads((out / "surfaces.json").read_text())
    assert meta["continuation"] is True
    kw = meta["point_kwargs"]
    assert kw["step_bound"] == "assembled" and kw["horizontal_mass_scale"] == 8.0
    assert kw["rotary_mass_scale"] == 4.0 and kw["transverse_mass_scale"] == 4.0
    assert kw["horizontal_scaling_frequency"] == 5.0 and kw["mass_scale_max"] == 16.0
    pts = {p.name: json.loads(p.read_text()) for p in (out / "points").glob("*.json")}
    assert len(pts) == 2 and all(isinstance(p["end_state"], dict) for p in pts.values())
    first, later = pts["A0.004m_f6.0Hz.json"], pts["A0.004m_f1.0Hz.json"]  # from the highest frequency down
    assert later["row"]["cycles"] < first["row"]["cycles"]
    off = tmp_path / "off"
    assert main(["sweep", "--amplitudes", "0.004", "--frequencies", "6", "--element-size", "0.04", "--workers", "1",
                 "--no-plots", "--no-continuation", "--out", str(off)]) == 0
    meta = json.loads((off / "surfaces.json").read_text())
    assert meta["continuation"] is False and "mass_scale_max" not in meta["point_kwargs"]
