"""Tests of what the plots show: the facts a reader takes from them (axes, labels, lines drawn or not).

Each test inspects the matplotlib figure a plotting function returns (saved and closed: its artists stay
readable), or the pixels it renders, against a fact that does not come from the plot itself.
"""
from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
import pytest  # noqa: E402

DATA = Path(__file__).resolve().parents[1] / "leafspring" / "data"


# ------------------------------------------------------------------------------------------
# sweep surfaces
# ------------------------------------------------------------------------------------------

def _surfaces(amps, freqs):
    from leafspring.fem.surfaces import Surfaces

    A, f = np.meshgrid(amps, freqs, indexing="ij")
    S = 2.3e6 * (1.0 + 1.5 / (1.0 + A / 1e-3)) * (1 - 0.005 * f)      # stick-to-slip drop around 1 mm
    D = 1.0 - np.exp(-A / 1e-3)
    return Surfaces(np.asarray(amps, float), np.asarray(freqs, float),
                    {"stiffness_N_per_m": S, "damping_D": D, "steady": np.ones_like(S),
                     "cycle_scatter": np.zeros_like(S)})


def test_amplitude_axis_is_log_for_log_spaced_amplitudes_and_the_legend_serves_both_panels():
    from leafspring.fem.surfaces.plots import surface_figures

    figs = surface_figures(_surfaces(np.geomspace(5e-5, 0.02, 6), [2.0, 8.0, 14.0]))
    amp = figs["S_D_vs_amplitude.png"]
    assert [ax.get_xscale() for ax in amp.axes] == ["log", "log"]
    # the two smallest amplitudes (0.05 and 0.166 mm) are apart on the axis: at least 1/6 of its width
    ax = amp.axes[0]
    x0, x1 = np.log10(ax.get_xlim())
    assert (np.log10(0.166) - np.log10(0.05)) / (x1 - x0) > 1 / 6
    for name, n in (("S_D_vs_amplitude.png", 3), ("S_D_vs_frequency.png", 6)):   # one entry per curve
        (legend,) = figs[name].legends       # one legend for both panels (S and D share the curves)
        assert len(legend.get_texts()) == n and legend.get_title().get_text() == "both panels", name
    maps = figs["S_D_maps.png"]
    assert sum(a.get_label() == "<colorbar>" for a in maps.axes) == 2
    assert [a.get_xscale() for a in maps.axes if a.get_label() != "<colorbar>"] == ["log", "log"]
    # a grid spanning less than a decade stays linear
    lin = surface_figures(_surfaces([0.005, 0.01, 0.015], [2.0, 8.0]))["S_D_vs_amplitude.png"]
    assert [a.get_xscale() for a in lin.axes] == ["linear", "linear"]


# ------------------------------------------------------------------------------------------
# assembly
# ------------------------------------------------------------------------------------------

def _segments(fig):
    """Every straight piece drawn: consecutive vertices of every Line2D drawn as a line (not markers only)
    and of every patch outline, in mm."""
    out = []
    for ax in fig.axes:
        for ln in ax.lines:
            if ln.get_linestyle() in ("None", "", " "):
                continue
            xy = np.column_stack(ln.get_data())
            out += list(zip(xy[:-1], xy[1:]))
        for p in ax.patches:
            xy = p.get_path().vertices if not hasattr(p, "get_xy") else np.asarray(p.get_xy())
            out += list(zip(xy[:-1], xy[1:]))
        for c in ax.collections:
            for path in c.get_paths():
                xy = path.vertices
                out += list(zip(xy[:-1], xy[1:]))
    return out


def test_assembly_draws_no_line_from_the_front_eye_to_the_rear_shackle_pin(tmp_path):
    """The nip-and-shackle spring's mesh has a frame tie between the front pin (in the front eye) and the
    rear shackle's frame pin: an element of the model, not a part of the spring; the plot used to draw it
    as a straight line across the whole spring."""
    from leafspring.fem.assembly.fullmesh import build_full_mesh
    from leafspring.fem.rig.plots import assembly_parts, plot_assembly
    from leafspring.fem.spring import load_spring

    spec = load_spring(DATA / "wagon-spring-nip-shackle.toml")
    mesh = build_full_mesh(spec, 0.04)
    eye_front = mesh.X0[mesh.full.support_nodes[0]] * 1e3
    parts = assembly_parts(mesh)
    (tie,) = parts["frame"]            # the premise: the mesh holds that tie, front eye to a frame pin
    pin_rear = next(p for p in tie * 1e3 if not np.allclose(p, eye_front))
    assert pin_rear[0] > 550 and eye_front[0] < -550
    assert len(parts["links"]) == 1 and len(parts["eyes"]) == 2
    fig = plot_assembly({"mesh": mesh, "q": None, "interleaf_preload_N": (0.0, 0.0)}, tmp_path / "a.png")
    assert (tmp_path / "a.png").stat().st_size > 10_000
    segs = _segments(fig)
    assert len(segs) > 50
    span = [(a, b) for a, b in segs if abs(a[0] - b[0]) > 300.0]   # no drawn piece is 300 mm long in x
    assert not span, span[:3]
    ends = {tuple(np.round(p, 6)) for p in (eye_front, pin_rear)}
    assert not [(a, b) for a, b in segs if {tuple(np.round(a, 6)), tuple(np.round(b, 6))} == ends]


def test_assembly_labels_name_the_interface_and_keep_off_the_dots(tmp_path):
    from leafspring.fem.assembly.fullmesh import build_full_mesh
    from leafspring.fem.rig.plots import plot_assembly
    from leafspring.fem.spring import load_spring

    spec = load_spring(DATA / "wagon-spring-nip-shackle.toml")
    mesh = build_full_mesh(spec, 0.04)
    # four closed points per interface near the liners (two per end), interface 0 = leaf 1/2, 1 = leaf 2/3
    P = np.array([[-0.55, 0.011], [-0.51, 0.015], [0.51, 0.015], [0.55, 0.011],
                  [-0.50, 0.043], [-0.46, 0.048], [0.46, 0.048], [0.50, 0.043]])
    F = np.array([400.0, 1240.0, 1245.0, 405.0, 870.0, 230.0, 237.0, 860.0])
    view = {"mesh": mesh, "q": None, "interleaf_preload_N": (3290.0, 2197.0), "points": P, "point_forces": F,
            "point_interfaces": np.array([0, 0, 0, 0, 1, 1, 1, 1])}
    fig = plot_assembly(view, tmp_path / "a.png")
    ax = fig.axes[0]
    labels = [t for t in ax.texts if "kN" in t.get_text()]
    texts = sorted(t.get_text() for t in labels)
    assert texts == ["leaf 1/2: 1.64 kN", "leaf 1/2: 1.65 kN", "leaf 2/3: 1.10 kN", "leaf 2/3: 1.10 kN"]
    assert "leaf 1/2: 3.29 kN" in ax.get_title() and "leaf 2/3: 2.20 kN" in ax.get_title()
    fig.canvas.draw()
    dots = ax.transData.transform(P * 1e3)
    boxes = [t.get_bbox_patch().get_window_extent() for t in labels]
    for box in boxes:
        assert not any(box.x0 - 4 <= x <= box.x1 + 4 and box.y0 - 4 <= y <= box.y1 + 4 for x, y in dots)
    for i, a in enumerate(boxes):                   # and off each other
        assert not any(a.overlaps(b) for b in boxes[i + 1:])


# ------------------------------------------------------------------------------------------
# cyclic loop
# ------------------------------------------------------------------------------------------

def test_loop_plot_draws_the_force_filtered_as_s_is_taken():
    """A loop with a 220 Hz ring on it: the thick line is the 100 Hz low-pass, whose gain at 220 Hz is
    1 / (1 + (220 / f_d)^4) = 0.094 (f_d = 100 Hz / (sqrt(2) - 1)^(1/4), fem.metrics.loops), and says so."""
    from leafspring.fem.rig.plots import plot_loop

    f, n, cycles = 5.0, 400, 2
    t = np.arange(cycles * n) / (n * f)
    x = 0.025 + 0.002 * np.sin(2 * np.pi * f * t)
    ring = 500.0 * np.sin(2 * np.pi * 220.0 * t)
    F = 6.4e4 + 3.3e6 * (x - 0.025) + ring
    s = {"frequency_Hz": f, "force_cutoff_Hz": 100.0, "commanded_amplitude_m": 0.002,
         "stiffness_N_per_m": 3.3e6, "stiffness_unfiltered_N_per_m": 3.55e6, "damping_D": 0.0}
    r = SimpleNamespace(time=t, displacement=x, force=F, cycle_start=np.array([0.0, 1.0 / f]), summary=s)
    import tempfile

    with tempfile.TemporaryDirectory() as d:
        fig = plot_loop(r, Path(d) / "loop.png")
    ax = fig.axes[0]
    (thick,) = [ln for ln in ax.lines if "low-pass" in ln.get_label()]
    assert "100 Hz low-pass (CFC 60)" in thick.get_label()
    assert thick.get_linewidth() > max(ln.get_linewidth() for ln in ax.lines if ln is not thick)
    last = t >= 1.0 / f
    left = np.append(thick.get_ydata()[:-1] * 1e3 - (6.4e4 + 3.3e6 * (x[last] - 0.025)), 0.0)
    fd = 100.0 / (np.sqrt(2.0) - 1.0) ** 0.25
    assert np.max(np.abs(left)) == pytest.approx(500.0 / (1.0 + (220.0 / fd) ** 4), rel=0.05)
    assert "unfiltered" in ax.get_title() and "filtered F0" in ax.get_title()


# ------------------------------------------------------------------------------------------
# vehicle
# ------------------------------------------------------------------------------------------

def test_long_series_band_covers_the_whole_record():
    """plot_long's min/max band: no bin lumps the record's tail (10001 samples in 4000 bins used to end in
    a 2001-sample bin, drawn as one wedge), and every sample lies inside the band."""
    import matplotlib.pyplot as plt

    from leafspring.vehicle.plots import plot_long

    x = np.arange(10001) * 0.05
    y = np.sin(x / 7.0) + 0.01 * np.cos(37.0 * x)
    fig, ax = plt.subplots()
    band = plot_long(ax, x, y, lw=1.2, color="C0")
    xy = band.get_paths()[0].vertices
    xs = np.unique(xy[:, 0])
    assert np.max(np.diff(xs)) <= 3 * 0.05 + 1e-9
    assert xs[0] == x[0] and xs[-1] == x[-1]
    assert band.get_linewidth() == pytest.approx(1.2)
    assert np.min(xy[:, 1]) <= y.min() and np.max(xy[:, 1]) >= y.max()
    plt.close(fig)


def test_ride_plots_say_deflection_as_ride_csv_does_and_give_each_axle_a_panel(tmp_path):
    from leafspring.vehicle.outputs import write_ride
    from leafspring.vehicle.plots import ride_bogies_figure, ride_k1c1_figure
    from leafspring.vehicle.ride import RideConfig, simulate
    from leafspring.vehicle.track import BumpTrack

    track = BumpTrack(length=30.0)
    r = simulate(track, RideConfig(speed=10.0))
    write_ride(r, track, tmp_path)
    header = (tmp_path / "ride.csv").read_text().splitlines()[0].split(",")
    assert "deflection_axle1_m" in header
    fig = ride_bogies_figure(r)
    words = " ".join([fig.get_suptitle()] + [a.get_title() for a in fig.axes] + [a.get_ylabel() for a in fig.axes])
    assert "deflection" in words and "extension" not in words
    assert "deflection_axle1_m" in words
    axle_axes = [a for a in fig.axes if a.get_ylabel().startswith("axle ")]
    assert len(axle_axes) == 4 and len({a.get_ylim() for a in axle_axes}) == 1
    k1c1 = ride_k1c1_figure(r)
    assert len(k1c1.axes) == 8
    assert fig.get_layout_engine() is not None and k1c1.get_layout_engine() is not None


# ------------------------------------------------------------------------------------------
# diagnosis heat map
# ------------------------------------------------------------------------------------------

def test_heatmap_not_applicable_cells_look_unlike_z_zero():
    """Render a 1 x 3 map (z = 0, not applicable, z = 0) and compare the pixels at the cell centres."""
    import matplotlib.pyplot as plt

    from leafspring.gap.report import draw_z_map

    fig, ax = plt.subplots(figsize=(3, 1), dpi=100)
    im = draw_z_map(ax, np.array([[0.0, np.nan, 0.0]]))
    ax.set_axis_off()
    fig.subplots_adjust(0, 0, 1, 1)
    fig.canvas.draw()
    rgb = np.asarray(fig.canvas.buffer_rgba())[..., :3].astype(float) / 255
    h, w = rgb.shape[:2]
    zero, na, zero2 = (rgb[h // 2 - 5:h // 2 + 5, int(w * c) - 5:int(w * c) + 5].reshape(-1, 3).mean(axis=0)
                       for c in (1 / 6, 1 / 2, 5 / 6))
    assert np.allclose(zero, zero2, atol=0.02)
    assert np.linalg.norm(zero - na) > 0.25          # grey (hatched) against the map's near-white centre
    assert not np.allclose(im.cmap.get_bad()[:3], im.cmap(im.norm(0.0))[:3], atol=0.1)
    plt.close(fig)
