"""Plots of the rig tests (the kinds of figure the source paper shows: Figs 5, 7, 9)."""
from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from leafspring.io import save_figure


def _subplots(*grid, figsize, layout=None):
    """A figure and its axes without pyplot (whose import is about 0.2 s of a rig command's start); saved by
    ``leafspring.io.save_figure`` through matplotlib's Agg canvas like a pyplot figure, to the same PNG."""
    fig = Figure(figsize=figsize, layout=layout)
    return fig, fig.subplots(*grid)


def plot_static(r, path):
    """Force against displacement, load / unload / reload branches (like the paper's Fig. 5)."""
    fig, ax = _subplots(figsize=(7, 5))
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
    """Hysteresis loop of the steady cycle and the force history (like the paper's Fig. 9).

    The records hold the clamp force as computed; S and F0 are taken on it low-passed at the summary's
    ``force_cutoff_Hz`` (the rig's force channel filter, ``fem.metrics.loops``): the last cycle is drawn both
    ways, as computed (thin) and low-passed (thick). Returns the figure (saved and closed).
    """
    from leafspring.fem.metrics.loops import low_pass_periodic

    fig, (a1, a2) = _subplots(1, 2, figsize=(12, 4.8), layout="constrained")
    t0 = r.cycle_start[-1]
    last = r.time >= t0
    s = r.summary
    f = s["frequency_Hz"]
    cut = s.get("force_cutoff_Hz")
    filtered = cut is not None and np.isfinite(cut) and cut > 0
    a1.plot(r.displacement[~last] * 1e3, r.force[~last] / 1e3, color="0.7", lw=0.6,
            label="earlier cycles (as computed)")
    # the last cycle closed from its last sample back to its first (as its loop energy is computed)
    xl, Fl = r.displacement[last], r.force[last]
    tl = r.time[last]
    a1.plot(np.append(xl, xl[:1]) * 1e3, np.append(Fl, Fl[:1]) / 1e3, color="C3", lw=0.8, alpha=0.8,
            label="last cycle, as computed (unfiltered)")
    if filtered:
        Ff = low_pass_periodic(Fl, f, cut)
        lab = f"last cycle, {cut:g} Hz low-pass" + (" (CFC 60)" if cut == 100.0 else "") + ": S, F0 taken on it"
        a1.plot(np.append(xl, xl[:1]) * 1e3, np.append(Ff, Ff[:1]) / 1e3, color="k", lw=2.0, label=lab)
        a2.plot(tl, Ff / 1e3, color="k", lw=2.0, label=f"last cycle, {cut:g} Hz low-pass")
    raw = s.get("stiffness_unfiltered_N_per_m")
    a1.set_xlabel("displacement [mm]")
    a1.set_ylabel("clamp force [kN]")
    a1.set_title(f"A = {s['commanded_amplitude_m'] * 1e3:g} mm, f = {f:g} Hz: "
                 f"S = {s['stiffness_N_per_m'] / 1e6:.3f} kN/mm"
                 + (f" (filtered F0; unfiltered {raw / 1e6:.3f})" if filtered and raw is not None else "")
                 + f", D = {s['damping_D']:.3f}", fontsize=9)
    a1.grid(alpha=0.3)
    a1.legend(fontsize=8)
    a2.plot(r.time, r.force / 1e3, lw=0.8, color="C0", label="as computed (unfiltered)")
    a2.set_title("clamp force over the whole run (preload hold, run-in, cycles)", fontsize=9)
    a2.set_xlabel("time [s]")
    a2.set_ylabel("clamp force [kN]")
    a2.grid(alpha=0.3)
    a2.legend(fontsize=8)
    save_figure(fig, path, tight=False)
    return fig


def plot_impact(results, path):
    """Clamp acceleration after the hammer blow, one curve per preload (like the paper's Fig. 7): as computed
    over the first milliseconds (the leaves' bending modes dominate in acceleration; over the whole record
    they would draw a solid band) and low-passed at 2 f_n over the whole record (the spring-on-clamp mode
    the identification uses), from two periods after the blow, once the filter has settled."""
    from scipy.signal import butter, sosfiltfilt

    RAW_WINDOW = 0.03  # [s] of the as-computed record shown
    fig, (a1, a2) = _subplots(2, 1, figsize=(8, 7))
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


def assembly_parts(mesh, q=None) -> dict:
    """The drawable parts of a mesh (assembled by ``q``, (3n,), optional), points in [m]:

    ``"leaves"``: {leaf id (1 = leaf 1): list of (outline polygon (k, 2), mid-line (m, 2), liner pad
    polygons)}, each leaf's elements walked into chains (a leaf is one chain: front half, clamp, rear half)
    and drawn with the leaf's own thickness, its liner pads (a whole-spring mesh's ``pad``) on the face
    towards its interface; ``"eyes"``: [(tip, eye centre)]; ``"links"``: [(support node, frame pin)]
    (shackle links); ``"frame"``: [(a, b)] (the frame's tie between two frame points: part of the model,
    not of the spring, so not drawn); ``"held"``: (k, 2) the nodes whose vertical motion is held (pins,
    shackle frame pins, rollers of a whole-spring mesh).

    Each element is classified on its own (leaf, eye offset, shackle link, frame tie), and a leaf's outline
    follows its own chain of elements only: no line joins nodes that no element joins."""
    from leafspring.fem.assembly.mesh import full_geometry

    pts, cells, thick, leaf = full_geometry(mesh, q)
    parts = {"leaves": {}, "eyes": [], "links": [], "frame": [], "held": np.zeros((0, 2))}
    info = mesh.full
    n = len(mesh.X0)
    held = np.zeros(len(pts), dtype=bool)
    pad = np.zeros(len(pts))
    pad_down = {}
    if info is not None:
        fixed = np.asarray(info.support_fixed)
        held[fixed[fixed % 3 == 1] // 3] = True
        parts["held"] = pts[held]
        pad = np.where(info.on_liner, info.pad, 0.0)
        # interface k - 1 is leaf k's (0-based) on the leaf it rests on: pad below it, or above a rebound leaf
        pad_down = {k + 1: pair[1] == k for k, pair in enumerate(info.interfaces, start=1)}
    node_h = mesh.node_thickness[np.arange(len(pts)) % n]
    by_leaf = {}
    for e, ((i, j), lid) in enumerate(zip(cells, leaf)):
        if lid <= 0:            # an element of no leaf: a shackle link or the frame's tie
            parts["frame" if held[i] and held[j] else "links"].append(pts[[i, j]])
        elif info is not None and e < len(mesh.conn) and not (np.isfinite(info.s_node[i])
                                                              and np.isfinite(info.s_node[j])):
            eye = i if not np.isfinite(info.s_node[i]) else j   # the offset from leaf 1's tip to its eye centre
            parts["eyes"].append(pts[[j if eye == i else i, eye]])
        else:
            by_leaf.setdefault(int(lid), []).append((int(i), int(j)))
    for lid, elems in sorted(by_leaf.items()):
        parts["leaves"][lid] = [_band(pts, ids, node_h, pad, pad_down.get(lid, True)) for ids in _chains(elems)]
    return parts


def _chains(elems):
    """Split elements [(i, j)] into node chains (lists of node ids, each chain walked end to end)."""
    nbr = {}
    for i, j in elems:
        nbr.setdefault(i, []).append(j)
        nbr.setdefault(j, []).append(i)
    seen, chains = set(), []
    for s0 in [v for v, w in nbr.items() if len(w) == 1] + list(nbr):     # chain ends first, then loops
        if s0 in seen:
            continue
        chain, v, prev = [], s0, None
        while v is not None and v not in seen:
            seen.add(v)
            chain.append(v)
            nxt = next((m for m in nbr[v] if m != prev and m not in seen), None)
            prev, v = v, nxt
        if len(chain) > 1:
            chains.append(chain)
    return chains


def _band(pts, ids, node_h, pad, pad_down):
    """(outline polygon, mid-line, pad polygons) of one chain of nodes: the mid-line offset by half the
    node thickness along each node's normal (the mean of its elements' directions), top face out and
    bottom face back; each run of nodes with a pad gets a band of that thickness below the bottom face
    (``pad_down``) or above the top face."""
    P = pts[ids]
    d = np.diff(P, axis=0)
    d /= np.maximum(np.hypot(d[:, 0], d[:, 1]), 1e-15)[:, None]
    t = np.vstack([d[:1], 0.5 * (d[:-1] + d[1:]), d[-1:]])
    nrm = np.column_stack([-t[:, 1], t[:, 0]])
    nrm /= np.maximum(np.hypot(nrm[:, 0], nrm[:, 1]), 1e-15)[:, None]
    nrm *= np.sign(nrm[:, 1:2] + 1e-300)           # upward
    h = node_h[ids][:, None]
    top, bot = P + 0.5 * h * nrm, P - 0.5 * h * nrm
    face, sgn = (bot, -1.0) if pad_down else (top, 1.0)
    pads = []
    on = pad[ids] > 0
    edges = np.flatnonzero(np.diff(np.concatenate([[0], on.astype(int), [0]])))
    for a, b in zip(edges[::2], edges[1::2]):
        f = face[a:b]
        pads.append(np.vstack([f, (f + sgn * pad[ids][a:b, None] * nrm[a:b])[::-1]]))
    return np.vstack([top, bot[::-1]]), P, pads


def plot_assembly(view, path):
    """The assembled (bolted) spring and the interleaf contact forces the bolt leaves in it.

    ``view``: ``{"mesh", "q", "interleaf_preload_N"}`` (``fem.rig`` results' ``assembly``), optionally
    ``"points"``, ``"point_forces"``, ``"point_interfaces"`` (the closed contact points). The leaves are drawn
    as bands between their top and bottom faces in the assembled state (half model: mirrored to the whole
    spring), eyes, shackle links and held frame points as symbols; the closed contact points are marked
    (size ~ normal force) and each interface's force at each end labelled with its leaves ("leaf 1/2").
    Returns the figure (saved and closed).
    """
    from matplotlib.patches import Polygon

    mesh, q, forces = view["mesh"], view["q"], view["interleaf_preload_N"]
    parts = assembly_parts(mesh, q)
    pairs = (mesh.full.interfaces if mesh.full is not None
             else tuple((k - 1, k) for k in range(1, len(forces) + 1)))
    names = [f"leaf {min(a, b) + 1}/{max(a, b) + 1}" for a, b in pairs]
    fig, ax = _subplots(figsize=(12, 5.2), layout="constrained")
    has_pad = False
    for lid, bands in sorted(parts["leaves"].items()):
        col = f"C{(lid - 1) % 10}"
        for k, (outline, _, pads) in enumerate(bands):
            ax.add_patch(Polygon(outline * 1e3, closed=True, facecolor=col, edgecolor=col, lw=0.8, alpha=0.6,
                                 label=f"leaf {lid}" if k == 0 else None))
            for pp in pads:
                ax.add_patch(Polygon(pp * 1e3, closed=True, facecolor="0.55", edgecolor="0.3", lw=0.6,
                                     label=None if has_pad else "liner pad"))
                has_pad = True
    for k, (tip, eye) in enumerate(parts["eyes"]):
        ax.plot(*(np.array([tip, eye]).T * 1e3), color="0.25", lw=1.5)
        ax.plot(*(eye * 1e3), "o", ms=9, mfc="none", mec="0.25", mew=1.8, label="eye" if k == 0 else None)
    for k, seg in enumerate(parts["links"]):
        ax.plot(*(seg.T * 1e3), color="k", lw=2.5, solid_capstyle="round",
                label="shackle link" if k == 0 else None)
    if len(parts["held"]):
        ax.plot(*(parts["held"].T * 1e3), "^", color="k", ms=8, ls="none",
                label="frame pin / support (vertical motion held)")
    P, Fp = view.get("points"), view.get("point_forces")
    Ip = view.get("point_interfaces")
    if P is not None and len(P):
        ax.scatter(P[:, 0] * 1e3, P[:, 1] * 1e3, s=8 + 50 * Fp / Fp.max(), color="k", zorder=4,
                   label="closed contact points (size ~ normal force)")
        top = max(float(np.max(o[:, 1])) for bands in parts["leaves"].values() for o, _, _ in bands)
        groups = {}
        for p, fp, i in zip(P, Fp, Ip if Ip is not None else np.full(len(P), -1)):
            groups.setdefault((int(i), bool(p[0] >= 0.0)), []).append((p, fp))
        for (i, rear), g in sorted(groups.items()):
            xy = np.array([p for p, _ in g])
            ftot = sum(fp for _, fp in g)
            name = names[i] if 0 <= i < len(names) else "contact"
            anchor = xy[np.argmax([fp for _, fp in g])] * 1e3
            # labels stacked above the spring, one row per interface, leader line down to the largest dot
            ty = top * 1e3 + 14.0 + 16.0 * max(i, 0)
            tx = anchor[0] + (-60.0 if not rear else 60.0)
            ax.annotate(f"{name}: {ftot / 1e3:.2f} kN", anchor, xytext=(tx, ty), textcoords="data",
                        ha="right" if not rear else "left", va="center", fontsize=8,
                        bbox={"boxstyle": "round,pad=0.2", "facecolor": "white", "edgecolor": "0.6"},
                        arrowprops={"arrowstyle": "-", "color": "0.4", "lw": 0.7, "shrinkB": 4})
    text = ", ".join(f"{n}: {f / 1e3:.2f} kN" for n, f in zip(names, forces)) or "single leaf"
    ax.set_title(f"assembled spring (bolted at the centre); interleaf preload (both ends together): {text}",
                 fontsize=9)
    ax.autoscale_view()
    y0, y1 = ax.get_ylim()
    ax.set_ylim(y0, y1 + 0.18 * (y1 - y0) + 16.0 * len(names))   # room for the labels above the spring
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")
    ax.set_aspect("auto")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="upper center", ncol=3)
    save_figure(fig, path, tight=False)
    return fig
