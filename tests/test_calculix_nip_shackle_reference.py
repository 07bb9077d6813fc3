"""The CalculiX full-spring reference of the issue-16 example springs (benchmarks/calculix).

No CalculiX run here: the deck writer's geometry (built from the spring file with tomllib, independently of
leafspring's loader and beam model), the decks it writes, and the committed result files, whose figures
benchmarks/calculix/README.md quotes.
"""

from __future__ import annotations

import csv
import math
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
CCX = ROOT / "benchmarks" / "calculix"
sys.path.insert(0, str(CCX))

import deck  # noqa: E402
from leafspring.fem.rig import static_summary  # noqa: E402

DATA = ROOT / "leafspring" / "data"
NIP = DATA / "wagon-spring-nip-shackle.toml"
ASYM = DATA / "asymmetric-spring.toml"
REF = DATA / "reference-spring.toml"
RESULTS = CCX / "results"


def test_default_free_cambers_are_the_concentric_stack():
    """Leaf 2 and 3 of the reference spring, concentric with leaf 1: the rises the nip file quotes (0.02509, 0.02065)."""
    sp = deck.read_full_spring(REF)
    R, yc, R_free, kappa = deck.full_geometry(sp)
    rises = [deck.arc_rise(R[k], sp.leaves[k].front, sp.leaves[k].rear) for k in range(3)]
    assert rises[0] == pytest.approx(0.030, abs=1e-12)
    assert rises[1] == pytest.approx(0.02509, abs=5e-6)
    assert rises[2] == pytest.approx(0.02065, abs=5e-6)
    assert kappa == (0.0, 0.0, 0.0)


def test_nip_spring_eigen_curvature_gives_each_leaf_its_free_camber():
    sp = deck.read_full_spring(NIP)
    R, yc, R_free, kappa = deck.full_geometry(sp)
    for k, lf in enumerate(sp.leaves[1:], start=1):
        assert deck.arc_rise(R_free[k], lf.front, lf.rear) == pytest.approx(lf.free_camber, abs=1e-12)
        assert kappa[k] == pytest.approx(1 / R_free[k] - 1 / R[k])
        assert kappa[k] > 0  # more camber than concentric: the tips press on the leaf below (the nip)
    assert (sp.front, sp.rear) == ("pin", "shackle")
    assert deck.clamp_x_free_default(sp)


def test_asymmetric_spring_rise_is_above_the_tilted_chord():
    sp = deck.read_full_spring(ASYM)
    R, *_ = deck.full_geometry(sp)
    l0 = sp.leaves[0]
    assert (l0.front, l0.rear) == (0.560, 0.640)
    assert deck.arc_rise(R[0], l0.front, l0.rear) == pytest.approx(0.030, abs=1e-12)
    l3 = sp.leaves[2]
    assert (l3.front, l3.rear, l3.h0) == pytest.approx((0.460, 0.540, 0.028))
    assert float(l3.thickness(-0.300, 0.06)) == pytest.approx(0.0157)
    assert not deck.clamp_x_free_default(sp)


def _positive_quads(m):
    X = np.array(m.nodes)
    for c in m.elements:
        p = X[np.array(c[:4]) - 1]
        area = 0.5 * np.sum(p[:, 0] * np.roll(p[:, 1], -1) - np.roll(p[:, 0], -1) * p[:, 1])
        assert area > 0


@pytest.mark.parametrize("spring", [NIP, ASYM, REF])
def test_full_deck_is_written_for_the_spring_files(spring, tmp_path):
    sp = deck.read_full_spring(spring)
    m = deck.write_full_deck(tmp_path / "s.inp", np.linspace(0, 1e-3, 3)[1:], sp)
    text = (tmp_path / "s.inp").read_text()
    _positive_quads(m)
    assert text.count("*CONTACT PAIR") == 2 * (sp.n_leaves - 1)
    if any(m.kappa):  # assembly step, then the test step with the supports fixed where the assembly left them
        assert "*TEMPERATURE" in text and "*EXPANSION" in text
        assert text.count("*STEP") == 2 and "*BOUNDARY, FIXED" in text and m.t_test0 == 1.0
    else:  # concentric leaves: nothing to assemble
        assert text.count("*STEP") == 1 and "*TEMPERATURE" not in text and m.t_test0 == 0.0
    if spring == NIP:
        assert "EYES" in m.elsets and "SHACKLES" in m.elsets and "*EQUATION" in text
        # eye centre (eye_diameter + h_tip)/2 above the tip's mid-line
        for side in (-1, 1):
            x, y = m.eye_centre[side]
            assert y == pytest.approx(0.5 * (0.040 + 0.012), abs=1e-12)  # leaf 1's tips are at y = 0
            assert m.nodes[m.support_nodes[side] - 1] == pytest.approx((x, y))
        top = m.nodes[m.shackle_top[1] - 1]
        ex, ey = top[0] - m.eye_centre[1][0], top[1] - m.eye_centre[1][1]
        assert math.hypot(ex, ey) == pytest.approx(0.100)
        assert math.degrees(math.atan2(ex, ey)) == pytest.approx(10.0)  # from the vertical, top pin outboard


def test_reference_spring_full_mesh_is_the_half_mesh_on_both_sides():
    from leafspring.fem.spring import load_spring

    half = deck.Mesh(load_spring(None))
    full = deck.FullMesh(deck.read_full_spring(REF))
    assert full.n_elements == 2 * half.n_elements
    assert len(full.nodes) == 2 * len(half.nodes)


def test_issue16_files_take_the_full_model():
    assert deck.needs_full_model(NIP) and deck.needs_full_model(ASYM)
    assert not deck.needs_full_model(REF)


# ---------------------------------------------------------------- committed results
def _read(p):
    with open(p) as fh:
        r = list(csv.DictReader(fh))
    return (np.array([float(v["displacement_m"]) for v in r]), np.array([float(v["force_N"]) for v in r]),
            np.array([v["branch"] for v in r]))


def test_nip_shackle_static_curve_follows_the_static_path():
    x, F, b = _read(RESULTS / "static_nip_shackle.csv")
    assert len(x) == 373 and x[0] == 0.0 and abs(F[0]) < 1.0  # the assembled spring is free
    assert x[b == "load"].max() == pytest.approx(41.3e-3) and x[b == "unload"].min() == pytest.approx(9.0e-3)
    assert x[-1] == pytest.approx(28.0e-3)
    assert np.all(np.abs(np.diff(x)) <= 2.5e-4 + 1e-12)


def test_nip_shackle_figures_are_those_the_readme_quotes():
    x, F, b = _read(RESULTS / "static_nip_shackle.csv")
    s = static_summary(x, F, b, 63743.2)
    assert s["secant_stiffness_N_per_m"] == pytest.approx(NIP_SECANT, rel=1e-4)
    assert s["hysteresis_width_N"] == pytest.approx(NIP_WIDTH, abs=1.0)


def test_nip_shackle_assembly_preload_per_interface():
    with open(RESULTS / "assembly_nip_shackle.csv") as fh:
        rows = list(csv.DictReader(fh))
    N = {(r["interface"], r["side"]): float(r["normal_force_N"]) for r in rows}
    for i, total in NIP_PRELOAD.items():
        assert N[i, "total"] == pytest.approx(total, abs=1.0)
        assert N[i, "front"] + N[i, "rear"] == pytest.approx(N[i, "total"], abs=0.01)
        # the supports do not act during the assembly, so the symmetric leaves share it equally
        assert N[i, "front"] == pytest.approx(N[i, "rear"], rel=1e-3)
        assert N[i, "front"] > 0


def test_reference_spring_full_model_reproduces_the_half_model():
    """The full-spring deck of the reference spring (rollers, no nip) against the committed half-model curve."""
    xh, Fh, bh = _read(RESULTS / "static_mu0.3.csv")
    xf, Ff, bf = _read(RESULTS / "checks" / "static_reference_full_stick1e+15_load30mm.csv")
    P = 63743.2
    load = bh == "load"
    secant_half = P / np.interp(P, Fh[load], xh[load])
    secant_full = P / np.interp(P, Ff, xf)
    assert secant_full == pytest.approx(secant_half, rel=1e-3)
    assert np.max(np.abs(Ff - np.interp(xf, xh[load], Fh[load]))) < 1e-3 * P


# figures of the committed CalculiX run (benchmarks/calculix/README.md, "Full-spring model")
NIP_SECANT = 2.45646e6
NIP_WIDTH = 4664.1
NIP_PRELOAD = {"1-2": 3403.1, "2-3": 2287.3}


def test_asymmetric_static_curve_and_figures():
    x, F, b = _read(RESULTS / "static_asymmetric.csv")
    assert len(x) == 373 and x[0] == 0.0 and F[0] == 0.0
    s = static_summary(x, F, b, 63743.2)
    assert s["secant_stiffness_N_per_m"] == pytest.approx(2.29293e6, rel=1e-4)
    assert s["hysteresis_width_N"] == pytest.approx(4144.4, abs=1.0)
    assert not (RESULTS / "assembly_asymmetric.csv").exists()  # concentric leaves: nothing to assemble
