"""Plots of a sweep's surfaces like the source paper's Figs 10-15 (S and D against f, against A, over (A, f)).

Optional: :func:`leafspring.fem.surfaces.sweep.run_sweep` calls :func:`plot_surfaces` only when asked
(``plots=True``, what ``leafspring sweep`` does unless ``--no-plots``); any :class:`Surfaces` read back
with :func:`leafspring.fem.surfaces.load` can be plotted later.
"""
from __future__ import annotations

import logging
from pathlib import Path

import numpy as np

from . import Surfaces

log = logging.getLogger(__name__)

__all__ = ["plot_surfaces", "surface_figures", "log_spaced"]


def log_spaced(values) -> bool:
    """True if ``values`` are all positive and span more than one decade: drawn on a log axis, so that the
    small amplitudes of a log-spaced grid (stick, micro-slip) do not sit on top of each other."""
    v = np.asarray(values, dtype=float)
    return bool(v.size >= 2 and np.all(np.isfinite(v)) and np.all(v > 0) and v.max() > 10.0 * v.min())


def plot_surfaces(surf: Surfaces, out_dir) -> list[Path]:
    """Plot S and D against f (one curve per A; paper Figs 10-11), against A (one curve per f;
    Figs 13-14), as filled contour maps over (A, f) and as 3-D surfaces over (A, f) (Fig. 15).
    Non-steady points are marked x with their ``cycle_scatter`` (last cycle-to-cycle change of S or D).

    Writes ``S_D_vs_frequency.png``, ``S_D_vs_amplitude.png`` and, if both axes have at least
    two values, ``S_D_maps.png`` and ``S_D_surfaces_3d.png`` into ``out_dir``; returns their paths.
    """
    from leafspring.io import save_figure

    out = Path(out_dir)
    written = []
    for name, fig in surface_figures(surf).items():
        path = out / name
        save_figure(fig, path)
        written.append(path)
    return written


def surface_figures(surf: Surfaces) -> dict:
    """The figures of :func:`plot_surfaces`, unsaved: {file name: matplotlib Figure}.

    The amplitude axis is logarithmic when the amplitudes are log-spaced (:func:`log_spaced`).
    """
    from matplotlib import colormaps
    from matplotlib.figure import Figure

    A_mm = surf.amplitudes * 1e3
    f = surf.frequencies
    S = surf.grids["stiffness_N_per_m"] * 1e-6  # N/m -> kN/mm
    D = surf.grids["damping_D"]
    unsteady = surf.grids.get("steady", np.ones_like(S)) < 0.5
    labels = {"S": "dynamic stiffness S = F0/x0 [kN/mm]", "D": "damping D = E/(F0 x0) [-]"}
    log_A = log_spaced(A_mm)
    figures = {}

    def family(x, curves, curve_values, curve_label, xlabel, name, title, log_x):
        fig = Figure(figsize=(12, 4.6), layout="constrained")
        axes = fig.subplots(1, 2)
        cmap = colormaps["viridis"]
        n = len(curve_values)
        for ax, (key, Z) in zip(axes, (("S", curves[0]), ("D", curves[1]))):
            for i, v in enumerate(curve_values):
                color = cmap(i / max(n - 1, 1))
                ax.plot(x, Z[i], "o-", ms=4, lw=1.5, color=color, label=curve_label(v))
                bad = unsteady_of[i]
                if np.any(bad):
                    ax.plot(x[bad], Z[i][bad], "x", color="k", ms=7)
                    for xb, zb, sc in zip(x[bad], Z[i][bad], scatter_of[i][bad]):
                        if np.isfinite(sc):
                            ax.annotate(f"{sc:.0%}", (xb, zb), textcoords="offset points", xytext=(3, 3), fontsize=6)
            if log_x:
                _log_amplitude_axis(ax, x)
            ax.set_xlabel(xlabel)
            ax.set_ylabel(labels[key])
            ax.grid(True, alpha=0.3)
        # one legend for both panels, outside them: it hides no curve of either
        fig.legend(*axes[0].get_legend_handles_labels(), loc="outside right upper", fontsize=8,
                   ncol=2 if n > 12 else 1, title="both panels", title_fontsize=8)
        fig.suptitle(title + ("\n(x: not steady within the cycle limit, with its last cycle-to-cycle change)"
                              if np.any(unsteady) else ""), fontsize=11)
        figures[name] = fig

    scatter = surf.grids.get("cycle_scatter", np.full_like(S, np.nan))
    unsteady_of, scatter_of = unsteady, scatter
    family(f, (S, D), A_mm, lambda v: f"A = {v:.3g} mm", "frequency f [Hz]", "S_D_vs_frequency.png",
           "S and D against frequency, one curve per amplitude (cf. paper Figs 10-11)", False)
    unsteady_of, scatter_of = unsteady.T, scatter.T
    family(A_mm, (S.T, D.T), f, lambda v: f"f = {v:g} Hz",
           "amplitude A [mm]" + (" (log scale)" if log_A else ""), "S_D_vs_amplitude.png",
           "S and D against amplitude, one curve per frequency (cf. paper Figs 13-14)", log_A)

    if A_mm.size >= 2 and f.size >= 2:
        figures["S_D_maps.png"] = _maps(A_mm, f, S, D, unsteady, labels, log_A)
        figures["S_D_surfaces_3d.png"] = _surfaces_3d(A_mm, f, S, D, labels, log_A)
    else:
        log.info("contour and 3-D surface plots skipped: need >= 2 amplitudes and >= 2 frequencies")
    return figures


def _log_amplitude_axis(ax, A_mm):
    """Log x axis; ticks at the grid's amplitudes if they are few enough to be read, else at decades."""
    from matplotlib.ticker import FuncFormatter

    ax.set_xscale("log")
    if len(A_mm) <= 7:
        ax.set_xticks(A_mm, [f"{v:.3g}" for v in A_mm], fontsize=8)
        ax.minorticks_off()
    else:
        ax.xaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))


def _maps(A_mm, f, S, D, unsteady, labels, log_A):
    """S and D as filled contours over amplitude (log if log-spaced) x frequency, grid points marked."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(12, 4.8), layout="constrained")
    axes = fig.subplots(1, 2)
    AA, FF = np.meshgrid(A_mm, f, indexing="ij")
    for ax, (key, Z, cmap, tag) in zip(axes, (("S", S, "viridis", "(a)"), ("D", D, "plasma", "(b)"))):
        cs = ax.contourf(AA, FF, Z, levels=14, cmap=cmap)
        ax.contour(AA, FF, Z, levels=cs.levels, colors="k", linewidths=0.3, alpha=0.5)
        ax.plot(AA.ravel(), FF.ravel(), ".", color="w", ms=4, mec="k", mew=0.4, label="grid points")
        if np.any(unsteady):
            ax.plot(AA[unsteady], FF[unsteady], "x", color="r", ms=7, label="not steady")
        if log_A:
            _log_amplitude_axis(ax, A_mm)
        ax.set_xlabel("amplitude A [mm]" + (" (log scale)" if log_A else ""))
        ax.set_ylabel("frequency f [Hz]")
        ax.set_title(f"{tag} {labels[key]}", fontsize=10)
        fig.colorbar(cs, ax=ax, label=labels[key])
        ax.legend(fontsize=7, loc="upper right", framealpha=0.8)
    fig.suptitle("Dynamic stiffness and damping over amplitude and frequency (maps of paper Fig. 15)")
    return fig


def _surfaces_3d(A_mm, f, S, D, labels, log_A):
    """S and D as 3-D surfaces over (A, f) (paper Fig. 15); A on a log10 axis if log-spaced."""
    import mpl_toolkits.mplot3d  # noqa: F401  (registers the 3d projection)
    from matplotlib.figure import Figure
    from matplotlib.ticker import MaxNLocator

    fig = Figure(figsize=(12, 5.2))
    x = np.log10(A_mm) if log_A else A_mm
    AA, FF = np.meshgrid(x, f, indexing="ij")
    for k, (key, Z, tag) in enumerate((("S", S, "(a)"), ("D", D, "(b)"))):
        ax = fig.add_subplot(1, 2, k + 1, projection="3d")
        ax.plot_surface(AA, FF, Z, cmap="viridis", edgecolor="k", linewidth=0.3, alpha=0.9)
        if log_A:   # decade ticks only: the grid's own amplitudes would crowd the foreshortened axis
            dec = np.arange(np.ceil(x.min() - 1e-9), np.floor(x.max() + 1e-9) + 1)
            ax.set_xticks(dec, [f"{10.0 ** d:g}" for d in dec], fontsize=8)
            ax.set_xlabel("A [mm] (log scale)")
        else:
            ax.xaxis.set_major_locator(MaxNLocator(4))
            ax.set_xlabel("A [mm]")
        ax.set_ylabel("f [Hz]")
        ax.set_zlabel(labels[key].split(" = ")[0] + (" [kN/mm]" if key == "S" else " [-]"))
        ax.set_title(f"{tag} {labels[key]}", fontsize=9)
    fig.suptitle("Dynamic stiffness and damping over amplitude and frequency (cf. paper Fig. 15)")
    return fig
