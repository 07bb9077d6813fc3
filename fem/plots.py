"""Plots of the rig tests (the kinds of figure the source paper shows: Figs 5, 7, 9)."""
from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from leafspring.io import save_figure  # noqa: E402


def plot_static(r, path):
    """Force against displacement, load / unload / reload branches (like the paper's Fig. 5)."""
    fig, ax = plt.subplots(figsize=(7, 5))
    for name, style in (("load", "-o"), ("unload", "-s"), ("reload", "-^")):
        idx = np.flatnonzero(r.branch == name)
        if len(idx) and idx[0] > 0:
            idx = np.concatenate([[idx[0] - 1], idx])  # start each branch at the reversal point
        ax.plot(r.displacement[idx] * 1e3, r.force[idx] / 1e3, style, ms=3, label=name)
    s = r.summary
    ax.axhline(s["preload_N"] / 1e3, color="0.6", lw=0.8, ls="--")
    ax.set_xlabel("clamp displacement [mm]")
    ax.set_ylabel("actuator force [kN]")
    ax.set_title(f"static test: secant {s['secant_stiffness_N_per_m'] / 1e6:.3f} kN/mm at the preload, "
                 f"width {s['hysteresis_width_N'] / 1e3:.2f} kN", fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend()
    save_figure(fig, path)


def plot_loop(r, path):
    """Hysteresis loop of the steady cycle and the force history (like the paper's Fig. 9)."""
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4.5))
    t0 = r.cycle_start[-1]
    last = r.time >= t0
    a1.plot(r.displacement[~last] * 1e3, r.force[~last] / 1e3, color="0.75", lw=0.6, label="earlier cycles")
    # the last cycle closed from its last sample back to its first (as its loop energy is computed)
    xl, Fl = r.displacement[last], r.force[last]
    a1.plot(np.append(xl, xl[:1]) * 1e3, np.append(Fl, Fl[:1]) / 1e3, color="C3", lw=1.2, label="last cycle")
    s = r.summary
    a1.set_xlabel("displacement [mm]")
    a1.set_ylabel("force [kN]")
    a1.set_title(f"A = {s['commanded_amplitude_m'] * 1e3:g} mm, f = {s['frequency_Hz']:g} Hz: "
                 f"S = {s['stiffness_N_per_m'] / 1e6:.3f} kN/mm, D = {s['damping_D']:.3f}", fontsize=9)
    a1.grid(alpha=0.3)
    a1.legend(fontsize=8)
    a2.plot(r.time, r.force / 1e3, lw=0.8)
    a2.set_title("actuator force over the whole run (preload hold, run-in, cycles)", fontsize=9)
    a2.set_xlabel("time [s]")
    a2.set_ylabel("force [kN]")
    a2.grid(alpha=0.3)
    save_figure(fig, path)


def plot_impact(results, path):
    """Clamp acceleration after the hammer blow, one curve per preload (like the paper's Fig. 7): as computed
    over the first milliseconds (the leaves' bending modes dominate in acceleration; over the whole record
    they would draw a solid band) and low-passed at 2 f_n over the whole record (the spring-on-clamp mode
    the identification uses), from two periods after the blow, once the filter has settled."""
    from scipy.signal import butter, sosfiltfilt

    RAW_WINDOW = 0.03  # [s] of the as-computed record shown
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(8, 7))
    for r in results:
        s = r.summary
        label = (f"{s['preload_N'] / 9806.65:.1f} t: f_n {s['natural_frequency_Hz']:.1f} Hz, "
                 f"xi {s['damping_ratio']:.4f}")
        early = r.time <= RAW_WINDOW
        a1.plot(r.time[early] * 1e3, r.acceleration[early], lw=0.6, label=label)
        fn = s["natural_frequency_Hz"]
        dt = float(np.median(np.diff(r.time)))
        if np.isfinite(fn) and 0 < 2 * fn < 0.5 / dt:
            low = sosfiltfilt(butter(4, 2 * fn, fs=1 / dt, output="sos"), r.acceleration, padtype="even")
            settled = ((r.time >= s.get("hammer_duration_s", 0.0) + 2.0 / fn)
                       & (r.time <= r.time[-1] - 1.0 / fn))  # and before the record's end effect
            a2.plot(r.time[settled] * 1e3, low[settled], lw=1.0, label=label)
    a1.set_ylabel("clamp acceleration [m/s²] (down +)")
    a1.set_title(f"as computed, first {RAW_WINDOW * 1e3:.0f} ms after the blow", fontsize=9)
    a1.set_xlabel("time [ms]")
    a2.set_title("low-passed at 2 f_n (4th-order Butterworth, zero phase), from 2 periods after the blow "
                 "to 1 before the record's end",
                 fontsize=9)
    a2.set_xlabel("time [ms]")
    a2.set_ylabel("clamp acceleration [m/s²]")
    for ax in (a1, a2):
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle("impact test: hammer blow on the preloaded clamp")
    fig.tight_layout()
    save_figure(fig, path)


def plot_assembly(view, path):
    """The assembled (bolted) spring and the interleaf contact forces the bolt leaves in it.

    ``view``: ``{"mesh", "q", "interleaf_preload_N"}`` (``fem.rig`` results' ``assembly``). The leaves are
    drawn as their top and bottom faces in the assembled state (half model: mirrored to the whole spring);
    each interface's closed contact points are marked and its summed normal force written beside it.
    """
    from .mesh import full_geometry

    mesh, q, forces = view["mesh"], view["q"], view["interleaf_preload_N"]
    pts, cells, thick, leaf = full_geometry(mesh, q)
    fig, ax = plt.subplots(figsize=(10, 4))
    for (i, j), lid in zip(cells, leaf):
        ax.plot(pts[[i, j], 0] * 1e3, pts[[i, j], 1] * 1e3, color=f"C{max(lid - 1, 0) % 10}" if lid > 0 else "0.4",
                lw=1.5)
    P, Fp = view.get("points"), view.get("point_forces")
    if P is not None and len(P):
        ax.scatter(P[:, 0] * 1e3, P[:, 1] * 1e3, s=10 + 60 * Fp / Fp.max(), color="k", zorder=3,
                   label="closed contact points (size ~ normal force)")
        for i in np.argsort(Fp)[::-1][:4]:  # the largest few, labelled
            ax.annotate(f"{Fp[i]:.0f} N", (P[i, 0] * 1e3, P[i, 1] * 1e3), textcoords="offset points",
                        xytext=(0, -12), ha="center", fontsize=7)
        ax.legend(fontsize=8, loc="lower center")
    text = ", ".join(f"{k + 1}: {f:.0f} N" for k, f in enumerate(forces)) or "single leaf"
    ax.set_title(f"assembled spring (bolted at the centre); interleaf preload, interface {text}", fontsize=9)
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm] (mid-lines)")
    ax.set_aspect("auto")
    ax.grid(alpha=0.3)
    save_figure(fig, path)
