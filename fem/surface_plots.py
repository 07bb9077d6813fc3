"""Plots of a sweep's surfaces like the source paper's Figs 10-15 (S and D against f, against A, over (A, f)).

Optional: :func:`leafspring.fem.sweep.run_sweep` calls :func:`plot_surfaces` only when asked
(``plots=True``, what ``leafspring sweep`` does unless ``--no-plots``); any :class:`Surfaces` read back
with :func:`leafspring.fem.surfaces.load` can be plotted later.
"""
from __future__ import annotations

import logging
from pathlib import Path

import numpy as np

from leafspring.fem.surfaces import Surfaces

log = logging.getLogger(__name__)

__all__ = ["plot_surfaces"]


def plot_surfaces(surf: Surfaces, out_dir) -> list[Path]:
    """Plot S and D against f (one curve per A; paper Figs 10-11), against A (one curve per f;
    Figs 13-14) and as 3-D surfaces over (A, f) (Fig. 15). Non-steady points are marked x with their
    ``cycle_scatter`` (last cycle-to-cycle change of S or D).

    Writes ``S_D_vs_frequency.png``, ``S_D_vs_amplitude.png`` and, if both axes have at least
    two values, ``S_D_surfaces_3d.png`` into ``out_dir``; returns their paths.
    """
    from matplotlib import colormaps
    from matplotlib.figure import Figure

    from leafspring.io import save_figure

    out = Path(out_dir)
    A_mm = surf.amplitudes * 1e3
    f = surf.frequencies
    S = surf.grids["stiffness_N_per_m"] * 1e-6  # N/m -> kN/mm
    D = surf.grids["damping_D"]
    unsteady = surf.grids.get("steady", np.ones_like(S)) < 0.5
    labels = {"S": "dynamic stiffness S = F0/x0 [kN/mm]", "D": "damping D = E/(F0 x0) [-]"}
    written = []

    def family(x, curves, curve_values, curve_label, xlabel, name, title):
        fig = Figure(figsize=(11, 4.2))
        axes = fig.subplots(1, 2)
        cmap = colormaps["viridis"]
        n = len(curve_values)
        for ax, (key, Z) in zip(axes, (("S", curves[0]), ("D", curves[1]))):
            for i, v in enumerate(curve_values):
                color = cmap(i / max(n - 1, 1))
                ax.plot(x, Z[i], "o-", ms=3.5, color=color, label=curve_label(v))
                bad = unsteady_of[i]
                if np.any(bad):
                    ax.plot(x[bad], Z[i][bad], "x", color="k", ms=7)
                    for xb, zb, sc in zip(x[bad], Z[i][bad], scatter_of[i][bad]):
                        if np.isfinite(sc):
                            ax.annotate(f"{sc:.0%}", (xb, zb), textcoords="offset points", xytext=(3, 3), fontsize=6)
            ax.set_xlabel(xlabel)
            ax.set_ylabel(labels[key])
            ax.grid(True, alpha=0.3)
        axes[1].legend(fontsize=7, ncol=2 if n > 8 else 1)
        fig.suptitle(title + ("   (x: not steady within the cycle limit, with its last cycle-to-cycle change)"
                              if np.any(unsteady) else ""))
        path = out / name
        save_figure(fig, path)
        written.append(path)

    scatter = surf.grids.get("cycle_scatter", np.full_like(S, np.nan))
    unsteady_of, scatter_of = unsteady, scatter
    family(f, (S, D), A_mm, lambda v: f"A = {v:g} mm", "frequency f [Hz]", "S_D_vs_frequency.png",
           "S and D against frequency, one curve per amplitude (cf. paper Figs 10-11)")
    unsteady_of, scatter_of = unsteady.T, scatter.T
    family(A_mm, (S.T, D.T), f, lambda v: f"f = {v:g} Hz", "amplitude A [mm]", "S_D_vs_amplitude.png",
           "S and D against amplitude, one curve per frequency (cf. paper Figs 13-14)")

    if A_mm.size >= 2 and f.size >= 2:
        import mpl_toolkits.mplot3d  # noqa: F401  (registers the 3d projection)

        fig = Figure(figsize=(12, 5))
        AA, FF = np.meshgrid(A_mm, f, indexing="ij")
        for k, (key, Z, tag) in enumerate((("S", S, "(a)"), ("D", D, "(b)"))):
            ax = fig.add_subplot(1, 2, k + 1, projection="3d")
            ax.plot_surface(AA, FF, Z, cmap="viridis", edgecolor="k", linewidth=0.3, alpha=0.9)
            ax.set_xlabel("A [mm]")
            ax.set_ylabel("f [Hz]")
            ax.set_zlabel(labels[key].split(" = ")[0] + (" [kN/mm]" if key == "S" else " [-]"))
            ax.set_title(f"{tag} {labels[key]}", fontsize=9)
        fig.suptitle("Dynamic stiffness and damping over amplitude and frequency (cf. paper Fig. 15)")
        path = out / "S_D_surfaces_3d.png"
        save_figure(fig, path)
        written.append(path)
    else:
        log.info("3-D surface plot skipped: needs >= 2 amplitudes and >= 2 frequencies")
    return written

