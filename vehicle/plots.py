"""Figures of the vehicle side (like the paper's Figs. 16-17, 21, 23-25); saved with leafspring.io.save_figure."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from leafspring.io import save_figure

from .model import N_AXLES


def _plt():
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


PLOT_POINTS = 4_000   # a line with more samples is drawn as its min/max envelope over this many bins


def plot_long(ax, x, y, bins: int = PLOT_POINTS, **kw):
    """ax.plot(x, y) for a short series; for a long one its min/max band over at most ``bins`` bins, filled
    and outlined with the line width asked for (what a line through every sample would cover, at a
    fraction of the drawing cost; a band narrower than the line is drawn as wide as the line)."""
    x, y = np.asarray(x), np.asarray(y)
    if y.size <= 2 * bins:
        return ax.plot(x, y, **kw)
    per = -(-y.size // bins)                    # samples per bin, rounded up: every sample in a bin
    starts = np.arange(0, y.size, per)
    xb = np.append(x[starts], x[-1])            # each bin from its first sample; the last to the end
    lo = np.minimum.reduceat(y, starts)
    hi = np.maximum.reduceat(y, starts)
    lo, hi = np.append(lo, lo[-1]), np.append(hi, hi[-1])
    lw = kw.pop("lw", kw.pop("linewidth", 1.0))
    kw.pop("drawstyle", None)
    color = kw.pop("color", None)
    if color is None:                           # the axes' next cycle colour, as ax.plot would take
        (probe,) = ax.plot([], [])
        color = probe.get_color()
        probe.remove()
    return ax.fill_between(xb, lo, hi, lw=lw, facecolor=color, edgecolor=color, **kw)


def envelope(x, y, bins: int = PLOT_POINTS):
    """(x, y) unchanged if short, else the zigzag through each bin's min and max (what a plot of
    every sample would show, at a fraction of the drawing cost)."""
    x, y = np.asarray(x), np.asarray(y)
    if y.size <= 2 * bins:
        return x, y
    per = y.size // bins
    m = per * bins
    yb = y[:m].reshape(bins, per)
    xb = x[:m].reshape(bins, per)[:, [0, -1]]
    ys = np.column_stack([yb.min(axis=1), yb.max(axis=1)])
    return np.concatenate([xb.ravel(), x[m:]]), np.concatenate([ys.ravel(), y[m:]])


def track_figures(tracks: dict, out_dir, highlight=None) -> None:
    """track.png (irregularity vs x per class, Fig. 16) and track_classes.png (amplitudes, Fig. 17).

    ``tracks``: {class: RandomTrack}; ``highlight``: the class written to track.csv.
    """
    track_classes_figure(tracks, out_dir)
    track_profile_figure(tracks, out_dir, highlight)


def track_profile_figure(tracks: dict, out_dir, highlight=None):
    """track.png: irregularity vs x per class (cf. Fig. 16); long rails drawn as min/max envelopes.
    Returns the figure (saved and closed).

    ``tracks``: {class: RandomTrack, or (x [m], r [m]) already sampled (an envelope is fine)}.
    """
    plt = _plt()
    out = Path(out_dir)
    fig, axes = plt.subplots(len(tracks), 1, figsize=(9, 1.6 * len(tracks) + 1), sharex=True, squeeze=False)
    for ax, (c, tr) in zip(axes[:, 0], tracks.items()):
        if isinstance(tr, tuple):
            x, r = tr
        else:
            x = np.arange(0.0, tr.length, 0.05)
            r = tr.profile(x)
        chosen = c == highlight
        plot_long(ax, x, 1e3 * r, lw=1.2, color="C3" if chosen else "C0",
                  label=f"class {c}: the one written to track.csv" if chosen else None)
        ax.set_ylabel(f"class {c}\n[mm]")
        ax.grid(alpha=0.3)
        if chosen:
            ax.legend(fontsize=8, loc="best", framealpha=0.9)
    axes[-1, 0].set_xlabel("x [m]")
    note = f"; red: class {highlight}, written to track.csv" if highlight in tracks else ""
    fig.suptitle(f"Generated rail irregularities (cf. paper Fig. 16){note}")
    fig.subplots_adjust(left=0.1, right=0.97, bottom=0.06, top=0.94, hspace=0.12)
    save_figure(fig, out / "track.png", tight=False)     # laid out above: skips the second layout pass
    return fig


def track_classes_figure(tracks: dict, out_dir) -> None:
    """track_classes.png: the PSD of eq. 4 per class and the line amplitudes a_k (cf. Fig. 17)."""
    from .track import CLASS_AV, psd

    plt = _plt()
    out = Path(out_dir)
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4))
    om = np.geomspace(1 / 304.8, 1 / 1.524, 400)
    consts = next(iter(tracks.values())).constants if tracks else "paper"
    from .track import CLASS_CONSTANTS

    table = CLASS_CONSTANTS.get(consts, CLASS_AV)
    for c in sorted(table):
        a1.loglog(om, psd(om, table[c]), label=f"class {c}")
    a1.set_xlabel("spatial frequency Omega [cycles/m]")
    a1.set_ylabel("G [m$^2$/(cycles/m)]")
    a1.set_title("PSD, eq. 4 (Omega1 = 0.0233, Omega2 = 0.131)")
    a1.legend(fontsize=8)
    a1.grid(alpha=0.3, which="both")
    for c, tr in tracks.items():
        step = max(1, tr.frequencies.size // 4000)      # a smooth curve: every step-th line is enough
        a2.loglog(1 / tr.frequencies[::step], 1e3 * tr.amplitudes[::step], lw=0.8, label=f"class {c}")
    a2.set_xlabel("wavelength [m]")
    a2.set_ylabel("line amplitude a_k [mm]")
    a2.set_title("Amplitudes of the classes (cf. Fig. 17)")
    a2.legend(fontsize=8)
    a2.grid(alpha=0.3, which="both")
    fig.subplots_adjust(left=0.08, right=0.98, bottom=0.13, top=0.92, wspace=0.25)
    save_figure(fig, out / "track_classes.png", tight=False)


def ride_figures(result, track, out_dir, companion=None) -> dict:
    """ride_body.png (Fig. 21/23), ride_bogies.png, ride_input.png (Figs. 24-25), ride_k1c1.png.

    Returns {file name: figure} of ride_bogies.png and ride_k1c1.png (saved and closed; their artists
    can still be inspected).

    The histories are the result's kept samples (its output rate); long ones are drawn as
    min/max bands (:func:`plot_long`).
    """
    plt = _plt()
    out = Path(out_dir)
    r = result
    t = r.t
    fig, ax = plt.subplots(figsize=(9, 3.6))
    if companion is not None:
        plot_long(ax, companion.t, companion.outputs["body_centre"], lw=0.8, label="linear")
        plot_long(ax, t, r.outputs["body_centre"], lw=0.8, label="nonlinear", alpha=0.8)
        ax.legend()
    else:
        plot_long(ax, t, r.outputs["body_centre"], lw=0.8)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("body vertical acceleration [m/s$^2$]")
    ax.set_title(f"Wagon body centre, V = {r.config.speed:g} m/s ({r.config.mode}; cf. Figs. 21, 23)")
    ax.grid(alpha=0.3)
    fig.subplots_adjust(left=0.09, right=0.98, bottom=0.14, top=0.91)
    save_figure(fig, out / "ride_body.png", tight=False)     # laid out by hand: no second layout pass

    figures = {"ride_bogies.png": ride_bogies_figure(r)}
    save_figure(figures["ride_bogies.png"], out / "ride_bogies.png", tight=False)     # constrained layout

    # input acceleration of the leading wheel: V^2 r''(x), by a central difference of the rail
    # velocity over one integration step at each kept sample
    V = r.config.speed
    h = r.config.dt
    x_lead = V * t + r.config.params.axle_delays[0]
    lo = np.maximum(x_lead - V * h, 0.0)
    hi = np.minimum(x_lead + V * h, track.length)
    a_in = V * V * (track.slope(hi) - track.slope(lo)) / np.where(hi > lo, hi - lo, 1.0)
    fig, ax = plt.subplots(figsize=(9, 3.2))
    plot_long(ax, t, a_in, lw=0.7)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("rail acceleration under axle 1 [m/s$^2$]")
    ax.set_title(f"Input acceleration signal, V = {V:g} m/s (cf. Figs. 24-25)")
    ax.grid(alpha=0.3)
    fig.subplots_adjust(left=0.09, right=0.98, bottom=0.15, top=0.9)
    save_figure(fig, out / "ride_input.png", tight=False)

    figures["ride_k1c1.png"] = ride_k1c1_figure(r)
    save_figure(figures["ride_k1c1.png"], out / "ride_k1c1.png", tight=False)
    return figures


#: title of the axle springs' panels: ride.csv's columns and their sign (vehicle.model: bogie point minus rail)
DEFLECTION_TITLE = ("spring deflection per axle [mm] (ride.csv deflection_axle1_m .. deflection_axle4_m: "
                    "bogie point minus rail, < 0 compressed)")


def ride_bogies_figure(r):
    """ride_bogies.png: the body above the pivots, the bogies, and each axle's spring deflection in a panel of
    its own (the ride.csv columns ``deflection_axle1_m`` .. ``deflection_axle4_m``, mm here), on one y scale."""
    plt = _plt()
    t = r.t
    fig, axes = plt.subplots(2 + N_AXLES, 1, figsize=(10, 11), sharex=True, layout="constrained",
                             gridspec_kw={"height_ratios": [1.4, 1.4] + [1.0] * N_AXLES})
    for i, name in enumerate(("body_pivot1", "body_pivot2")):
        plot_long(axes[0], t, r.outputs[name], lw=1.0, color=("C0", "C1")[i], label=name, alpha=0.85)
    axes[0].set_ylabel("body above\npivots [m/s$^2$]")
    for i, name in enumerate(("bogie1", "bogie2")):
        plot_long(axes[1], t, r.outputs[name], lw=1.0, color=("C0", "C1")[i], label=name, alpha=0.85)
    axes[1].set_ylabel("bogies [m/s$^2$]")
    for ax in axes[:2]:
        ax.legend(fontsize=8, loc="upper right", ncol=2)
    lim = max(float(np.max(np.abs(1e3 * r.outputs[f"deflection_axle{a + 1}"]))) for a in range(N_AXLES))
    for a in range(N_AXLES):
        ax = axes[2 + a]
        plot_long(ax, t, 1e3 * r.outputs[f"deflection_axle{a + 1}"], lw=1.0, color=f"C{2 + a}")
        ax.set_ylim(-1.1 * lim if lim > 0 else -1, 1.1 * lim if lim > 0 else 1)
        ax.axhline(0.0, color="0.5", lw=0.6)
        ax.set_ylabel(f"axle {a + 1}\ndeflection [mm]")
    axes[2].set_title(DEFLECTION_TITLE, fontsize=9)
    axes[-1].set_xlabel("t [s]")
    fig.suptitle(f"Body above the pivots, bogies and axle springs, V = {r.config.speed:g} m/s ({r.config.mode})")
    for ax in axes:
        ax.grid(alpha=0.3)
    return fig


def ride_k1c1_figure(r):
    """ride_k1c1.png: k1 and c1 of each axle's springs (k1c1.csv), one row per axle (k1 left, c1 right)."""
    plt = _plt()
    uk = r.update_k1 if r.update_k1 is not None else r.k1
    uc = r.update_c1 if r.update_c1 is not None else r.c1
    ut = r.update_t if r.update_k1 is not None else r.t
    fig, axes = plt.subplots(N_AXLES, 2, figsize=(11, 8), sharex=True, layout="constrained", squeeze=False)
    for col, (vals, scale, label) in enumerate(((uk, 1e-6, "k1 [MN/m]"), (uc, 1e-3, "c1 [kN s/m]"))):
        lo, hi = float(np.min(vals)) * scale, float(np.max(vals)) * scale
        pad = 0.05 * (hi - lo) if hi > lo else 0.02 * max(abs(hi), 1e-12)
        for a in range(N_AXLES):
            ax = axes[a, col]
            plot_long(ax, ut, vals[:, a] * scale, lw=1.2, color=f"C{2 + a}", drawstyle="steps-post")
            ax.set_ylim(lo - pad, hi + pad)     # one scale per column: the axles compare at a glance
            ax.set_ylabel(f"axle {a + 1}\n{label}", fontsize=9)
            ax.grid(alpha=0.3)
        axes[0, col].set_title(label.split(" [")[0] + " per spring", fontsize=10)
    for ax in axes[-1]:
        ax.set_xlabel("t [s]")
    fig.suptitle(f"Per-spring stiffness k1 and damping c1 of each axle, V = {r.config.speed:g} m/s "
                 f"({r.config.mode}{'' if r.config.mode == 'nonlinear' else ': constant'})")
    return fig


def study_figures(rows, out_dir) -> None:
    """study_rms.png, study_max.png, study_wz.png: against speed per class, linear and nonlinear."""
    plt = _plt()
    out = Path(out_dir)
    classes = sorted({r["track_class"] for r in rows})
    modes = sorted({r["mode"] for r in rows})
    for key, fname, label in (("body_accel_rms_m_per_s2", "study_rms.png", "body accel RMS [m/s$^2$]"),
                              ("body_accel_max_m_per_s2", "study_max.png", "body accel max [m/s$^2$]"),
                              ("sperling_wz", "study_wz.png", "Sperling Wz")):
        fig, ax = plt.subplots(figsize=(8, 4.5))
        for i, c in enumerate(classes):
            for mode in modes:
                sel = sorted((r for r in rows if r["track_class"] == c and r["mode"] == mode),
                             key=lambda r: r["speed_m_per_s"])
                if not sel:
                    continue
                ax.plot([r["speed_m_per_s"] for r in sel], [r[key] for r in sel], color=f"C{i}",
                        ls="-" if mode == "linear" else "--", marker="o" if mode == "linear" else "x", ms=4,
                        label=f"class {c} {mode}")
        ax.set_xlabel("speed [m/s]")
        ax.set_ylabel(label)
        ax.set_title(f"Ride study: {label.split(' [')[0]} against speed (solid: linear, dashed: nonlinear)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, ncol=2)
        save_figure(fig, out / fname)
