"""The spring a user actually has (issue 16): whole-spring meshes against closed forms.

Analytic pairs: an asymmetric constant-section leaf on rollers, loaded through a clamp that does not
rotate (each half a cantilever of its own length), and two constant-section leaves of different free
camber bolted at the centre (the tip force of two cantilevers closing a gap). Plus the geometry of the
free arcs, the example files, and that reference-key files keep the half model.
"""
import math

import numpy as np
import pytest
from scipy.optimize import brentq

from leafspring.fem.assembly.assemble import SolverSettings, assemble
from leafspring.fem.rig import QuasiStatic
from leafspring.fem.spring.shapes import arc_curvature, free_arcs, stack_arcs
from leafspring.fem.spring import SpringFileError, default_spring_path, load_spring, loads_spring

E, WIDTH, CLAMP = 206e9, 0.08, 0.10
FINE = SolverSettings(element_size=0.01)


def _spring(leaves, camber=0.0, supports=""):
    text = (f"[material]\nyoungs_modulus = {E}\npoisson_ratio = 0.3\ndensity = 7850.0\n"
            f"[geometry]\nwidth = {WIDTH}\nclamp_length = {CLAMP}\ncamber = {camber}\n")
    for lf in leaves:
        text += "[[leaf]]\n" + "".join(f"{k} = {v!r}\n" for k, v in lf.items())
    # preload 10 N: the relaxation residual dr_tol x preload = 1e-4 N, well below the 15-60 N forces here
    return loads_spring(text + supports + "[contact]\nfriction = 0.3\n[test]\npreload = 10.0\n")


def fun_asymmetric_cantilevers(a, b, h):
    """Clamp force per unit clamp travel of a flat constant-section leaf (halves a, b from the clamp edges
    to the rollers): two cantilevers in parallel, 3EI (1/a^3 + 1/b^3) [N/m]."""
    return 3.0 * E * WIDTH * h**3 / 12.0 * (1.0 / a**3 + 1.0 / b**3)


@pytest.mark.parametrize("supports, eye", [
    ("", 0.0),  # rollers (the default)
    ("", 0.04),  # rollers at eye centres
    ('[supports]\nfront = "pin"\n', 0.0),
    ('[supports]\nfront = "shackle"\nrear = "shackle"\nshackle_length = 0.1\n', 0.04),
    # clamp free in x: the frame (pin, shackle frame pin) moves as one body, so a pin even at an eye no longer
    # holds the tip against rotation through the leaf, and a vertical shackle hardly resists the frame's sway
    ('[supports]\nfront = "pin"\nclamp_x = "free"\n', 0.0),
    ('[supports]\nfront = "pin"\nrear = "shackle"\nshackle_length = 0.1\nclamp_x = "free"\n', 0.04),
])
def test_asymmetric_leaf_on_rollers_is_two_cantilevers(supports, eye):
    """The closed form holds for rollers; rollers at eye centres, a pin at the tip's mid-line and vertical
    shackles at eyes support the same way at small deflection (a vertical support at an eye keeps the
    lever arms; the horizontal restraint of a pin on the mid-line acts at second order in the deflection).
    Not so a pin at an eye: it holds the eye centre, (D + h)/2 off the mid-line, against the tip's rotation
    through the axially stiff leaf (a large rotational restraint; the physics, not a closed form here)."""
    a, b, h = 0.40, 0.55, 0.012
    spec = _spring([{"front_length": a + CLAMP / 2, "rear_length": b + CLAMP / 2,
                     "center_thickness": h, "tip_thickness": h, "eye_diameter": eye}], supports=supports)
    assert spec.needs_full_model
    qs = QuasiStatic(assemble(spec, FINE))
    d = 1e-4  # d / a = 2.5e-4: the flat leaf's membrane stiffening (order (d/a)^2) is negligible
    k = qs.move_to(d) / d
    k_ref = fun_asymmetric_cantilevers(a, b, h)
    print(f"asymmetric leaf {spec.support_front}/{spec.support_rear}: FE {k:.6g} N/m, 3EI(1/a^3 + 1/b^3) = {k_ref:.6g} N/m, {k / k_ref - 1:+.3%}")
    assert k == pytest.approx(k_ref, rel=0.01)


def fun_nip_tip_force(g, l, h1, h2):
    """Tip force [N] of two cantilevers of length l (sections h1, h2) whose tips overlap by g in the free
    state: g / (l^3 / 3EI1 + l^3 / 3EI2)."""
    I1, I2 = WIDTH * h1**3 / 12.0, WIDTH * h2**3 / 12.0
    return g / (l**3 / (3 * E * I1) + l**3 / (3 * E * I2))


def test_camber_mismatch_bolted_at_the_centre_gives_the_cantilever_tip_force():
    """Leaf 1 flat, leaf 2 (shorter, thinner) with a free camber whose tips hang g below the flat stack,
    measured from the clamp edge's tangent. g = 1 mm on l = 0.35 m: the leaves turn by about g/l = 3 mrad,
    so the geometric nonlinearity (order (g/l)^2 = 1e-5) and leaf 2's own curvature (l kappa = 6e-3) leave
    the linear cantilever closed form exact to far better than 2 %. The clamp floats while the bolt closes,
    so by symmetry leaf 1's rollers carry nothing: both leaves are cantilevers from the clamp."""
    h1, h2, L1, L2 = 0.012, 0.010, 1.0, 0.8
    l = 0.5 * (L2 - CLAMP)
    g = 1.0e-3
    kap = brentq(lambda k: (1.0 - math.cos(l * k)) / k - g, 1e-6, 1.0)  # the tip's drop from the tangent
    f2 = (1.0 - math.cos(0.5 * L2 * kap)) / kap  # the rise of that arc above its own chord
    spec = _spring([{"length": L1, "center_thickness": h1, "tip_thickness": h1},
                    {"length": L2, "center_thickness": h2, "tip_thickness": h2, "free_camber": f2}])
    asm = assemble(spec, FINE)
    assert arc_curvature(0.5 * L2, 0.5 * L2, f2) == pytest.approx(kap, rel=1e-12)
    qs = QuasiStatic(asm)
    (both_tips,) = qs.interleaf_preload
    P = fun_nip_tip_force(g, l, h1, h2)
    print(f"nip: FE tip force {both_tips / 2:.5g} N, g/(l^3/3EI1 + l^3/3EI2) = {P:.5g} N, "
          f"{both_tips / 2 / P - 1:+.3%}")
    assert both_tips / 2 == pytest.approx(P, rel=0.02)
    # only the two tips carry it
    closed = np.isfinite(qs.state.contact.gap) & (qs.state.contact.gap < 0)
    assert closed.sum() == 2


def test_free_arc_rise_and_tips():
    """Eq. (1) of fem.spring.shapes: the arc of halves a, b and rise f has its tips on y = 0 at arc lengths a, b."""
    a, b, f = 0.56, 0.64, 0.03
    spec = _spring([{"front_length": a, "rear_length": b, "center_thickness": 0.02, "tip_thickness": 0.01}],
                   camber=f)
    (arc,) = free_arcs(spec)
    P, N = arc.point(np.array([-a, 0.0, b]))
    assert P[0, 1] == pytest.approx(0.0, abs=1e-14) and P[2, 1] == pytest.approx(0.0, abs=1e-14)
    assert P[1] == pytest.approx([0.0, f])
    s = np.linspace(-a, b, 20001)  # arc length by the polygon
    Q, _ = arc.point(s)
    assert np.sum(np.hypot(*np.diff(Q, axis=0).T)) == pytest.approx(a + b, rel=1e-8)
    # symmetric halves: the reference spring's arc, R (1 - cos(a / R)) = f
    k = arc_curvature(0.6, 0.6, 0.03)
    assert (1 - math.cos(0.6 * k)) / k == pytest.approx(0.03, rel=1e-12)


def test_reference_keys_keep_the_half_model():
    spec = load_spring()
    assert not spec.needs_full_model
    asm = assemble(spec)
    assert asm.mesh.full is None and asm.mesh.symmetry_factor == 2.0
    # the spring text, hence every cache key, is what it was before the issue-16 keys (it changed once since,
    # with the band damping's `upper_frequency` line in [damping])
    text = spec.to_toml()
    assert "[supports]" not in text and "free_camber" not in text and "kind" not in text
    assert spec.content_hash() == "7fd161094a8795ae"
    assert loads_spring(spec.to_toml()) == spec


@pytest.mark.parametrize("name", ["wagon-spring-nip-shackle", "asymmetric-spring", "rebound-polymer-spring"])
def test_example_files_load_mesh_and_round_trip(name):
    path = default_spring_path().with_name(f"{name}.toml")
    spec = load_spring(path)
    assert spec.needs_full_model
    assert loads_spring(spec.to_toml()) == spec
    asm = assemble(spec)
    info = asm.mesh.full
    assert len(info.interfaces) == spec.n_leaves - 1
    # leaf 1 sets the clamp: it never moves in the bolting step
    assert np.max(np.abs(info.clamp_targets[:2])) < 1e-12
    if name == "wagon-spring-nip-shackle":
        assert spec.support_front == "pin" and spec.support_rear == "shackle"
        # leaves 2, 3 have more free camber than the concentric stack: lifted onto their tips, then bolted down
        assert info.lift[1] > 3e-3 and info.lift[2] > info.lift[1]
        # the eyes: support nodes (eye centres) above the tips by (D + h_tip) / 2
        tip = info.halves[0][0][0]
        eye = info.support_nodes[0]
        assert np.hypot(*(asm.mesh.X0[eye] - asm.mesh.X0[tip])) == pytest.approx(0.5 * (0.040 + 0.012))
    elif name == "rebound-polymer-spring":
        assert info.interfaces == ((0, 1), (1, 2), (3, 0))  # the rebound leaf under leaf 1
        assert info.lift[1] == pytest.approx(0.001, abs=2e-5)  # the pad 1 mm thicker than the free gap
        assert np.all(asm.mesh.X0[asm.mesh.leaf_of_node == 3, 1] < asm.mesh.X0[asm.mesh.leaf_nodes[0], 1].max())
        # polymer pads: contact stiffness E A / t on the pad points, below the steel penalty elsewhere
        cs = asm.model.contact
        on_pad = info.on_liner[cs.sp_node]
        assert on_pad.any() and np.all(cs.sp_kn[on_pad] < cs.sp_kn[~on_pad].max())
    else:
        # concentric defaults: the free stack is the bolted one (no nip)
        assert np.max(np.abs(info.clamp_targets)) < 1e-12


def test_stack_arcs_are_concentric_with_leaf_one():
    spec = load_spring(default_spring_path().with_name("wagon-spring-nip-shackle.toml"))
    st = stack_arcs(spec)
    R = [1.0 / a.kappa for a in st]
    assert R[1] - R[0] == pytest.approx(0.028) and R[2] - R[1] == pytest.approx(0.028)
    fr = free_arcs(spec)
    assert fr[1].kappa > st[1].kappa  # leaf 2 is given more camber than the concentric stack


def _nip_pair(g, kind="graduated", **upper_keys):
    """Leaf 1 flat 12 mm x 1.0 m; a second 10 mm x 0.8 m leaf whose tips overlap the bolted stack by g in
    the free state (from its clamp edge's tangent): a free camber for ``kind`` graduated, a sag (negative
    free camber) for a rebound leaf below leaf 1."""
    h1, h2, L1, L2 = 0.012, 0.010, 1.0, 0.8
    l = 0.5 * (L2 - CLAMP)
    kap = brentq(lambda k: (1.0 - math.cos(l * k)) / k - g, 1e-6, 1.0) if g > 0 else 0.0
    f2 = (1.0 - math.cos(0.5 * L2 * kap)) / kap if g > 0 else 0.0
    second = {"kind": kind, "length": L2, "center_thickness": h2, "tip_thickness": h2, **upper_keys}
    if g > 0:
        second["free_camber"] = -f2 if kind == "rebound" else f2
    return _spring([{"length": L1, "center_thickness": h1, "tip_thickness": h1}, second]), l, h1, h2


def test_rebound_leaf_with_sag_presses_up_on_the_main_leaf():
    """A rebound leaf below leaf 1 whose free tips rise g above the stack (negative free camber): the same
    two-cantilever tip force as a graduated leaf with the mirrored mismatch."""
    g = 1.0e-3
    spec, l, h1, h2 = _nip_pair(g, kind="rebound")
    asm = assemble(spec, FINE)
    assert asm.mesh.full.interfaces == ((1, 0),)  # the rebound leaf's top against leaf 1's bottom
    y = asm.mesh.X0[:, 1]
    assert np.all(y[asm.mesh.leaf_of_node == 1] < 0.0)  # it lies below leaf 1
    (both_tips,) = QuasiStatic(asm).interleaf_preload
    P = fun_nip_tip_force(g, l, h1, h2)
    print(f"rebound nip: FE tip force {both_tips / 2:.5g} N, closed form {P:.5g} N, {both_tips / 2 / P - 1:+.3%}")
    assert both_tips / 2 == pytest.approx(P, rel=0.02)


def test_polymer_liner_thicker_than_the_gap_is_a_spring_in_series():
    """Flat leaves, leaf 2 with a 20 mm liner pad 1 mm thicker than the free gap: the nip is
    g / (l_c^3/3EI1 + l_c^3/3EI2 + t / (E_l b L_liner)), l_c the arm to the pad's middle. The pad is made
    soft (E_l = 50 kPa) so that it carries about half the compliance: the point checked is its stiffness
    E_l A / t, and the pressure along it is then nearly uniform (a stiff pad under two diverging cantilevers
    loads its inner edge more, which a resultant at the middle does not describe: +5 % at 1 MPa)."""
    g, E_l, L_pad = 1.0e-3, 5.0e4, 0.020
    # flat constant-section leaves touching at the centre have no free gap at the tips: a pad of thickness g
    # overlaps by g
    spec, l, h1, h2 = _nip_pair(0.0, liner_length=L_pad, liner_thickness=g, liner_modulus=E_l)
    free_gap = 0.0
    asm = assemble(spec, FINE)
    assert asm.mesh.full.lift[1] == pytest.approx(g)
    (both,) = QuasiStatic(asm).interleaf_preload
    l_c = l - 0.5 * L_pad
    I1, I2 = WIDTH * h1**3 / 12.0, WIDTH * h2**3 / 12.0
    k_pad = E_l * WIDTH * L_pad / (free_gap + g)
    P = g / (l_c**3 / (3 * E * I1) + l_c**3 / (3 * E * I2) + 1.0 / k_pad)
    print(f"polymer liner nip: FE {both / 2:.5g} N per tip, closed form {P:.5g} N, {both / 2 / P - 1:+.3%} "
          f"(pad share of the compliance {1 / k_pad / (g / P):.0%})")
    assert both / 2 == pytest.approx(P, rel=0.02)


def _reference_as_whole_spring():
    """The reference spring with its concentric free cambers written out: the whole-spring path (both halves
    meshed, the bolting step, supports, contact per half) for the very same spring."""
    import dataclasses

    ref = load_spring()
    arcs = stack_arcs(ref)
    leaves = [ref.leaves[0]]
    for k in range(1, ref.n_leaves):
        R, half = 1.0 / arcs[k].kappa, 0.5 * ref.leaves[k].length
        leaves.append(dataclasses.replace(ref.leaves[k], free_camber=R * (1.0 - math.cos(half / R))))
    whole = dataclasses.replace(ref, leaves=tuple(leaves))
    assert whole.needs_full_model
    return ref, whole


def test_whole_spring_model_of_the_reference_spring_equals_its_half_model():
    """Static test of the reference spring, whole-spring path against the symmetric half model: the same
    figures (the same stations; the relaxation takes the same path)."""
    from leafspring.fem.rig import static_test

    ref, whole = _reference_as_whole_spring()
    a, b = static_test(ref).summary, static_test(whole).summary
    assert b["interleaf_preload_N"] == pytest.approx([0.0, 0.0], abs=1.0)
    # measured: 2e-11 (stiffnesses) to 8e-10 (loop energy)
    for key in ("secant_stiffness_N_per_m", "deflection_at_preload_m", "tangent_stiffness_load_N_per_m",
                "tangent_stiffness_unload_N_per_m", "hysteresis_width_N", "loop_energy_J"):
        print(f"{key}: half {a[key]:.6g}, whole {b[key]:.6g}, {b[key] / a[key] - 1:+.2e}")
        assert b[key] == pytest.approx(a[key], rel=1e-7), key


def test_cli_static_reports_the_interleaf_preload_and_plots_the_assembly(tmp_path):
    """`leafspring static` on a bolted pair: summary.json's interleaf_preload_N (one value per interface) is
    the bolting step's nip, and assembly.png shows the assembled spring."""
    import json

    from leafspring.cli import main

    g = 1.0e-3
    spec, l, h1, h2 = _nip_pair(g)
    path = tmp_path / "pair.toml"
    path.write_text(spec.to_toml())
    out = tmp_path / "static"
    assert main(["static", "--spring", str(path), "--element-size", "0.01", "--out", str(out)]) == 0
    s = json.loads((out / "summary.json").read_text())
    (nip,) = s["interleaf_preload_N"]
    assert nip / 2 == pytest.approx(fun_nip_tip_force(g, l, h1, h2), rel=0.02)
    assert (out / "assembly.png").stat().st_size > 10_000
    assert s["energy_balance_error"] < 1e-3


def test_liner_friction_acts_on_the_pad_points_only():
    spec, *_ = _nip_pair(1e-3, liner_length=0.02, liner_friction=0.15)
    asm = assemble(spec, FINE)
    cs = asm.model.contact
    on_pad = asm.mesh.full.on_liner[cs.sp_node]
    assert on_pad.sum() == 6  # three nodes under each 20 mm pad at 10 mm spacing
    np.testing.assert_array_equal(cs.sp_mu[on_pad], 0.5)  # 0.15 / [contact] friction 0.3
    np.testing.assert_array_equal(cs.sp_mu[~on_pad], 1.0)


def test_polymer_liner_without_thickness_on_a_zero_gap_is_refused_before_any_run(tmp_path, capsys):
    from leafspring.cli import main

    spec, *_ = _nip_pair(0.0, liner_length=0.02, liner_modulus=3e9)
    path = tmp_path / "zero-gap.toml"
    path.write_text(spec.to_toml())
    assert main(["static", "--spring", str(path), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "leaf[2].liner_thickness" in err and "give liner_thickness" in err
    assert not (tmp_path / "o" / "summary.json").exists()


def test_whole_spring_cyclic_and_impact_of_the_reference_spring_equal_the_half_model():
    """The dynamic protocols likewise (explicit steps, structural damping relative to the rig's motion from
    the assembled state, held force and hammer on the whole clamp): measured 4e-10 (S, D) and 5e-10 (f_n)."""
    from leafspring.fem.rig import cyclic_test, impact_test

    ref, whole = _reference_as_whole_spring()
    a, b = (cyclic_test(s, 0.005, 5.0, max_cycles=3, min_cycles=3).summary for s in (ref, whole))
    for key in ("stiffness_N_per_m", "damping_D", "loop_energy_J"):
        assert b[key] == pytest.approx(a[key], rel=1e-7), key
    a, b = (impact_test(s).summary for s in (ref, whole))
    assert b["natural_frequency_Hz"] == pytest.approx(a["natural_frequency_Hz"], rel=1e-7)
    assert b["damping_ratio"] == pytest.approx(a["damping_ratio"], rel=1e-6)


def test_clamp_x_is_checked():
    with pytest.raises(SpringFileError, match="supports.clamp_x"):
        _spring([{"length": 1.0, "center_thickness": 0.012, "tip_thickness": 0.012}],
                supports='[supports]\nfront = "pin"\nclamp_x = "sliding"\n')
    rollers = _spring([{"length": 1.0, "center_thickness": 0.012, "tip_thickness": 0.012, "free_camber": 0.0}],
                      supports='[supports]\nclamp_x = "free"\n')
    with pytest.raises(SpringFileError, match="nothing to locate the spring"):
        assemble(rollers)


def test_nip_and_shackle_example_static_test_matches_calculix():
    """Against the independent CalculiX full-spring continuum (benchmarks/calculix, results committed): the shipped
    wagon spring with its nip, eyes, a pin and a shackle, clamp free in x. Goals (issue 16): secant at the
    preload within 3 %, hysteresis width within 15 %; the assembly's interleaf preload is reported beside it
    (benchmarks/results/accuracy_spring_shapes.md)."""
    import csv

    from leafspring.fem.rig import static_summary, static_test

    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    rows = list(csv.DictReader(open(root / "benchmarks" / "calculix" / "results" / "static_nip_shackle.csv")))
    x = np.array([float(r["displacement_m"]) for r in rows])
    F = np.array([float(r["force_N"]) for r in rows])
    spec = load_spring(default_spring_path().with_name("wagon-spring-nip-shackle.toml"))
    ref = static_summary(x, F, np.array([r["branch"] for r in rows]), spec.preload)
    s = static_test(spec).summary
    assert s["secant_stiffness_N_per_m"] == pytest.approx(ref["secant_stiffness_N_per_m"], rel=0.03)
    assert s["hysteresis_width_N"] == pytest.approx(ref["hysteresis_width_N"], rel=0.15)
    assert min(s["interleaf_preload_N"]) > 1000.0  # the nip is there: kN at both interfaces
