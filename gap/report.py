"""``report.md`` (for an engineer, with plots) and ``report.json`` of a diagnosis (a
:class:`~leafspring.gap.diagnose.DiagnosisResult`)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .effects import EFFECTS
from .features import FEATURES
from .localize import aligned_loop

__all__ = ["write_report", "draw_z_map", "NA_COLOR", "budget_origin"]

NA_COLOR = "0.72"  # not-applicable cells of the z-score map: grey and hatched, never the colour of z = 0


def _fmt(v, nd=3):
    if v is None:
        return "-"
    if isinstance(v, float):
        if not np.isfinite(v):
            return "-"
        return f"{v:.{nd}g}"
    return str(v)


def budget_origin(mb) -> str:
    """Where a diagnosis' model-form budget came from, in one sentence (report.md and the command's log)."""
    if not mb:
        return ("Model-form budget: none for this spring and solver settings, so the gap is beyond noise only "
                "(measure one: python benchmarks/bench_gap_independent.py --budget).")
    if mb.get("origin") == "shipped":
        return (f"Model-form budget: shipped with leafspring for this spring and solver settings "
                f"(`{mb.get('path')}`, measured by `python benchmarks/bench_gap_independent.py --budget --ship`).")
    if mb.get("origin") == "cache":
        return f"Model-form budget: measured for this spring and solver settings, stored in `{mb.get('path')}`."
    return "Model-form budget: given by the caller."


def _param_text(name, value, unit, interval=None) -> str:
    """``name = value unit (lo..hi unit)``: no unit for a dimensionless one ("-"), the interval only when known."""
    u = f" {unit}" if unit and unit != "-" else ""
    text = f"{name} = {_fmt(value, 4)}{u}"
    if interval is not None and len(interval) == 2 and all(_fmt(x) != "-" for x in interval):
        text += f" ({_fmt(interval[0], 4)}..{_fmt(interval[1], 4)}{u})"
    return text


def _plots(result, out: Path, figures: bool):
    from leafspring.io import save_figure

    if not figures:
        return []
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rep, pb, best = result.report, result.problem, result.best
    made = []
    # heat map of z-scores, tests x features (before / after the best candidate, held out)
    loc = rep["localization"]["per_test"]
    names = list(loc)
    cols = []
    for kind in ("static", "cyclic", "impact"):
        cols += [f"{kind}.{k}" for k in FEATURES[kind]]
    fig, axes = plt.subplots(1, 2, figsize=(14, 0.35 * len(names) + 2.5), sharey=True)
    for ax, key, title in ((axes[0], "z_before", "model"), (axes[1], "z_after", f"with {best.effect} (held out)")):
        M = np.full((len(names), len(cols)), np.nan)
        for i, n in enumerate(names):
            d = loc[n].get(key) or {}
            for k, v in d.items():
                M[i, cols.index(f"{loc[n]['kind']}.{k}")] = v
        im = draw_z_map(ax, M)
        ax.set_xticks(range(len(cols)), [c.split(".", 1)[1] for c in cols], rotation=70, fontsize=7)
        ax.set_yticks(range(len(names)), names, fontsize=7)
        ax.set_title(f"gap (data - {title}) / sigma")
        if key == "z_after" and not np.isfinite(M).any():
            ax.set_title(f"after a candidate: not reported (verdict '{rep['verdict']}')")
            ax.text(0.5, 0.5, f"verdict '{rep['verdict']}': the gap is within the noise,\nso no candidate's "
                              f"held-out z-scores are reported",
                    transform=ax.transAxes, ha="center", va="center", fontsize=10,
                    bbox={"facecolor": "white", "edgecolor": "0.6"})
    fig.suptitle(f"campaign z-scores per test and feature (verdict: {rep['verdict']})")
    fig.colorbar(im, ax=axes, shrink=0.8, label="z (clipped at +-10)")
    from matplotlib.patches import Patch

    fig.legend(handles=[Patch(facecolor=NA_COLOR, edgecolor="0.4", hatch="///",
                              label="not applicable (a feature of another test kind) or not reported")],
               loc="lower right", fontsize=8)
    save_figure(fig, out / "heatmap.png")
    made.append("heatmap.png")
    # loop overlays: data, model, model + best candidate, and the residual data - model under each
    data_style = {"color": "k", "lw": 2.6, "alpha": 0.45, "solid_capstyle": "round"}   # under the model lines
    cyc = [i for i, c in enumerate(pb.cases) if c.test.kind == "cyclic"]
    pick = sorted(cyc, key=lambda i: -loc[pb.cases[i].test.name]["gap_before"])[:4]
    if pick:
        fig, axes = plt.subplots(2, len(pick), figsize=(4.2 * len(pick), 6.2), squeeze=False, layout="constrained",
                                 gridspec_kw={"height_ratios": [3, 1.4]})
        for col, i in enumerate(pick):
            ax, rx = axes[0][col], axes[1][col]
            c = pb.cases[i]
            f = c.cond["frequency"]
            xd, fd = aligned_loop(c.test, f)
            xm, fm = aligned_loop(c.base, f)
            ph = 360.0 * (np.arange(xd.size) + 0.5) / xd.size
            ax.plot(np.append(xd, xd[0]) * 1e3, np.append(fd, fd[0]) / 1e3, label="rig data", **data_style)
            ax.plot(np.append(xm, xm[0]) * 1e3, np.append(fm, fm[0]) / 1e3, "C0-", lw=1.1, label="model")
            rx.plot(ph, (fd - fm) / 1e3, "C0-", lw=1.1, label="data - model")
            cand = _candidate_record(pb, i, best)
            if cand is not None:
                xc, fc = aligned_loop(cand, f)
                ax.plot(np.append(xc, xc[0]) * 1e3, np.append(fc, fc[0]) / 1e3, "C3--", lw=1.1,
                        label=f"model + {best.effect}")
                rx.plot(ph, (fd - fc) / 1e3, "C3--", lw=1.1, label=f"data - (model + {best.effect})")
            rx.axhline(0.0, color="0.5", lw=0.7)
            ax.set_title(c.test.name, fontsize=9)
            ax.set_xlabel("displacement [mm]", fontsize=8)
            rx.set_xlabel("phase of the displacement cycle [deg]", fontsize=8)
            rx.set_xlim(0, 360)
            rx.set_xticks([0, 90, 180, 270, 360])
            for a in (ax, rx):
                a.tick_params(labelsize=7)
                a.grid(alpha=0.3)
        axes[0][0].set_ylabel("force [kN]")
        axes[1][0].set_ylabel("residual [kN]")
        axes[0][0].legend(fontsize=7)
        axes[1][0].legend(fontsize=7)
        fig.suptitle("cyclic loops with the largest gaps: rig data (thick grey), model, model + best candidate; "
                     "below: the residual at the same phase")
        save_figure(fig, out / "loops.png", tight=False)
        made.append("loops.png")
    st = [c for c in pb.cases if c.test.kind == "static"]
    im_ = [c for c in pb.cases if c.test.kind == "impact"]
    if st or im_:
        fig, axes = plt.subplots(2, 2, figsize=(11, 6.2), layout="constrained", squeeze=False,
                                 gridspec_kw={"height_ratios": [3, 1.4]})
        for c in st[:1]:
            ax, rx = axes[0][0], axes[1][0]
            ax.plot(c.test.displacement * 1e3, c.test.force / 1e3, label="rig data", **data_style)
            ax.plot(c.base.displacement * 1e3, c.base.force / 1e3, "C0-", lw=1.0, label="model")
            fm = np.interp(c.test.time, c.base.time, c.base.force)
            rx.plot(c.test.time, (c.test.force - fm) / 1e3, "C0-", lw=0.8, label="data - model")
            ax.set_xlabel("displacement [mm]")
            ax.set_ylabel("force [kN]")
            ax.set_title(c.test.name)
            rx.set_xlabel("time [s]")
            rx.set_ylabel("residual [kN]")
            rx.set_title("data - model at the same time", fontsize=8)
        for c in im_[:1]:
            ax, rx = axes[0][1], axes[1][1]
            ax.plot(c.test.time * 1e3, c.test.acceleration, label="rig data", **data_style)
            ax.plot(c.base.time * 1e3, c.base.acceleration, "C0-", lw=0.8, label="model")
            am = np.interp(c.test.time, c.base.time, c.base.acceleration)
            rx.plot(c.test.time * 1e3, c.test.acceleration - am, "C0-", lw=0.8, label="data - model")
            ax.set_xlabel("time [ms]")
            ax.set_ylabel("clamp acceleration [m/s^2]")
            ax.set_title(c.test.name)
            rx.set_xlabel("time [ms]")
            rx.set_ylabel("residual [m/s^2]")
            rx.set_title("data - model at the same time", fontsize=8)
            for a in (ax, rx):
                a.set_xlim(0, 100)
        for row, axs in enumerate(axes):
            for a in axs:
                if not a.has_data():
                    a.set_axis_off()
                    continue
                if row == 1:
                    a.axhline(0.0, color="0.5", lw=0.6)
                a.grid(alpha=0.3)
                a.legend(fontsize=7)
        save_figure(fig, out / "static_impact.png", tight=False)
        made.append("static_impact.png")
    return made


def draw_z_map(ax, M, zmax: float = 10.0):
    """Draw the z-score matrix ``M`` (NaN: not applicable) on ``ax``: a diverging map centred on z = 0 (white),
    clipped at +-``zmax``; not-applicable cells in :data:`NA_COLOR`, hatched. Returns the image."""
    from matplotlib import colormaps
    from matplotlib.patches import Rectangle

    cmap = colormaps["RdBu_r"].with_extremes(bad=NA_COLOR)
    im = ax.imshow(np.clip(M, -zmax, zmax), cmap=cmap, vmin=-zmax, vmax=zmax, aspect="auto", interpolation="nearest")
    for r, c in zip(*np.nonzero(~np.isfinite(M))):
        ax.add_patch(Rectangle((c - 0.5, r - 0.5), 1, 1, facecolor="none", edgecolor="0.45", hatch="///", lw=0))
    return im


def _candidate_record(pb, i, best):
    from .effects import surrogate_with, transform_record
    from .surrogate import Record

    c = pb.cases[i]
    e, p = best.effect, best.row["parameters"]
    if "+" in e:
        return _combined_record(pb, i, e, p)
    if e in ("friction_coefficient", "stribeck_friction"):
        s0 = pb.surrogate.run(c.cond)
        s1 = surrogate_with(pb.surrogate, e, p).run(c.cond)
        # model + surrogate delta, on the model's time base (same phase origin: both start at the hold)
        df = np.interp(c.base.time - c.base.time[0], s0.time - s0.time[0], s1.force - s0.force)
        return Record("cyclic", c.base.time, displacement=c.base.displacement, force=c.base.force + df)
    return transform_record(c.base, e, p)


def _combined_record(pb, i, effect, params):
    """A cyclic test's record with several effects: the friction law's surrogate delta on the model record (as
    for friction alone), then the rig effects' transforms in the order of the signal chain."""
    from .effects import SPRING_LEVEL, split_params, transform_record
    from .verdict import Candidate

    rec = pb.cases[i].base
    items = split_params(effect, params)
    for e, p in items:
        if e in SPRING_LEVEL:
            rec = _candidate_record(pb, i, Candidate({"effect": e, "parameters": p}, None, None))
    for e, p in items:
        if e not in SPRING_LEVEL:
            rec = transform_record(rec, e, p)
    return rec


def _combined_lines(rep) -> list:
    """The verdict paragraph of several effects: each with its parameters, interval and flag."""
    b = next(r for r in rep["ranking"] if r["effect"] == rep["verdict"])
    lines = [f"**{rep['verdict']}** — {len(rep['effects'])} effects together (fitted jointly). Held-out gap "
             f"{b['gap_before']:.2f} -> {b['gap_after_heldout']:.2f} (90 % CI {_fmt(b['gap_after_ci90'][0])}.."
             f"{_fmt(b['gap_after_ci90'][1])}), shrink of the excess over noise {_fmt(b['shrink'])}.", ""]
    for e in rep["effects"]:
        ps = "; ".join(f"{k} = {_fmt(v, 4)} (interval {_fmt(e['interval'][k][0], 4)}..{_fmt(e['interval'][k][1], 4)}"
                       + (", **weakly identified**" if e["weakly_identified"].get(k) else "") + ")"
                       for k, v in e["parameters"].items() if e["interval"].get(k))
        lines.append(f"- `{e['effect']}` ({EFFECTS[e['effect']].doc}): {ps}")
    return lines


def _steps_lines(rep) -> list:
    """The gap after each added effect, and what stays above the floor."""
    if len(rep.get("steps") or []) < 2 and not rep.get("unexplained"):
        return []
    lines = ["", "Effects added one by one (each set fitted jointly; a richer set is taken only when it beats "
                 "its subsets by more than the tie margin):", ""]
    for st in rep.get("steps") or []:
        lines.append(f"- {' + '.join('`' + e + '`' for e in st['effects'])}: held-out gap "
                     f"{st['gap_after_heldout']:.2f} (largest feature {st['zmax_after']:.1f} sigma)")
    u = rep.get("unexplained")
    if u:
        lines.append(f"- **unexplained**: after `{u['after']}` a held-out gap of {u['gap_after_heldout']:.2f} "
                     f"(largest feature {u['zmax_after']:.1f} sigma) stays above the noise-and-model floor")
    return lines


def write_report(result, out, figures: bool = True) -> dict:
    """Write report.json and report.md (and plots) of a :class:`~leafspring.gap.diagnose.DiagnosisResult`
    into ``out``; returns the JSON dict."""
    from leafspring.io import atomic_write, write_json

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    made = _plots(result, out, figures)
    rep = result.report
    js = dict(rep)
    js["figures"] = made
    write_json(out / "report.json", js)

    v = rep["verdict"]
    L = rep["localization"]
    lines = ["# Sim-to-real gap diagnosis", ""]
    if rep.get("campaign"):
        lines += [f"Campaign: `{rep['campaign']}`  ", f"Model: {rep['rig'].get('model')}  "]
    lines += [f"Gap unit: {rep['gap_unit']}.", ""]
    lines += ["## Verdict", ""]
    mb = rep.get("model_budget")
    b0 = rep["ranking"][0] if rep["ranking"] else None
    lines += [f"- gap beyond noise: {rep.get('gap_before_noise_only', rep['gap_before']):.2f} "
              f"(largest feature {rep.get('zmax_before_noise_only', rep['zmax_before']):.1f} sigma)",
              "- gap beyond noise and model accuracy: "
              + (f"{rep['gap_before']:.2f} (largest feature {rep['zmax_before']:.1f} sigma)" if mb else
                 "not measured (no model-form budget stored for this spring and solver settings: noise only)")]
    if b0 is not None:
        lines.append(f"- after `{b0['effect']}` (held out): {b0.get('gap_after_heldout_noise_only', b0['gap_after_heldout']):.2f} "
                     f"beyond noise, {b0['gap_after_heldout']:.2f} beyond noise and model accuracy")
    lines.append("")
    if v == "none":
        lines.append(f"**none** — the rig data agree with the model within the noise (gap {rep['gap_before']:.2f}, "
                     f"largest single feature {rep['zmax_before']:.1f} sigma).")
    elif v == "unexplained":
        b = rep["ranking"][0]
        lines.append(f"**unexplained** — the model misses the data (gap {rep['gap_before']:.2f}) and no candidate "
                     f"explains it on held-out tests: the best, `{b['effect']}`, leaves {b['gap_after_heldout']:.2f} "
                     f"(shrink {_fmt(b['shrink'])}). What is left after it lies mainly in test "
                     f"`{L['summary']['worst_test']}` and feature `{L['summary']['worst_feature']}`"
                     + (f"; against the model as it is, the loop phase furthest off is "
                        f"`{L['summary']['worst_loop_phase']}`." if L['summary']['worst_loop_phase'] else "."))
    elif "+" in v:
        lines += _combined_lines(rep)
    else:
        b = rep["ranking"][0]
        pu = b.get("parameter_uncertainty") or {}
        params = ", ".join(_param_text(k, val, p.unit, (pu.get(k) or {}).get("interval"))
                           for (k, val), p in zip(b["parameters"].items(), EFFECTS[v].params))
        lines.append(f"**{v}** ({EFFECTS[v].doc}): {params}. Held-out gap {b['gap_before']:.2f} -> "
                     f"{b['gap_after_heldout']:.2f} (90 % CI {_fmt(b['gap_after_ci90'][0])}..{_fmt(b['gap_after_ci90'][1])}), "
                     f"shrink of the excess over noise {_fmt(b['shrink'])} (90 % CI {_fmt(b['shrink_ci90'][0])}.."
                     f"{_fmt(b['shrink_ci90'][1])}).")
        pu = b.get("parameter_uncertainty") or {}
        if pu:
            lines += ["", "Parameter uncertainty (linearised at the fit; interval = value +- (2 noise sd + model-form "
                          "bound)): " + "; ".join(
                f"{k} {_fmt(u['interval'][0], 4)}..{_fmt(u['interval'][1], 4)} (noise sd {_fmt(u['noise_sd'], 3)}, "
                f"model-form bound {_fmt(u['model_form_bound'], 3)}"
                + (", **weakly identified**: the interval allows more than 10 %" if u["weakly_identified"] else "") + ")"
                for k, u in pu.items()) + "."]
        for fl in rep.get("plausibility") or []:
            lines += ["", f"**Plausibility:** {fl}."]
        if rep.get("ties"):
            s = rep.get("separating_test") or {}
            lines += ["", f"Tie: {', '.join('`' + t + '`' for t in rep['ties'])} explain(s) the data about as well. "
                          f"The test that would separate `{v}` from `{rep['ties'][0]}`: **{s.get('test', {}).get('name')}** "
                          f"(predicted difference {_fmt(s.get('separation_z'))} sigma)."]
    lines += _steps_lines(rep)
    flagged = [r for r in rep["ranking"] if r.get("plausibility")]
    lines += ["", "## Which effect: ranking by held-out gap", "",
              "| effect | parameters | gap before | gap after (held out) | shrink | 90 % CI shrink |",
              "| --- | --- | --- | --- | --- | --- |"]
    for r in rep["ranking"]:
        ps = ", ".join(f"{k}={_fmt(x, 3)}" for k, x in r["parameters"].items())
        lines.append(f"| {r['effect']} | {ps} | {r['gap_before']:.2f} | {r['gap_after_heldout']:.2f} | "
                     f"{_fmt(r['shrink'])} | {_fmt(r['shrink_ci90'][0])}..{_fmt(r['shrink_ci90'][1])} |")
    if flagged:
        lines += [""] + [f"- `{r['effect']}` flagged: " + "; ".join(r["plausibility"]) for r in flagged]
    lines += ["", "Shrink = 1 - sqrt((after^2 - 1) / (before^2 - 1)): the fraction of the gap *in excess of the "
                  "noise* removed on tests not used for the fit (K-fold over tests, K = "
                  f"{rep['n_folds']}); CI by bootstrap over tests.", ""]
    lines += ["## Where: gap per test", "", "| test | conditions | gap before | gap after (held out) | worst feature |",
              "| --- | --- | --- | --- | --- |"]
    for n, d in L["per_test"].items():
        cond = ", ".join(f"{k}={_fmt(d[k])}" for k in ("preload", "amplitude", "frequency") if k in d)
        lines.append(f"| {n} | {cond} | {d['gap_before']:.2f} | {_fmt(d['gap_after_heldout'])} | {d['worst_feature']} |")
    lines += ["", "Per feature (RMS z over tests, model as it is): " +
              ", ".join(f"{k} {x:.2f}" for k, x in sorted(L["per_feature"].items(), key=lambda kv: -kv[1])), ""]
    if L.get("per_feature_after"):
        lines += [f"Per feature after `{L['residual_of']}` (held out): " +
                  ", ".join(f"{k} {x:.2f}" for k, x in sorted(L["per_feature_after"].items(), key=lambda kv: -kv[1])),
                  ""]
    for k, d in L["regimes"].items():
        if d:
            lines.append(f"- {k.replace('_', ' ')}: " + ", ".join(f"{g}: {x:.2f}" for g, x in d.items()))
    ov = L["loop_phases"]["overall"]
    if ov:
        lines += ["", "Loop phases (RMS force residual / F0, model as it is): " +
                  ", ".join(f"{k} {x:.3g}" for k, x in ov.items())]
    if mb:
        lines += ["", "## Model-form budget", "", budget_origin(mb), "",
                  f"The model's known error per feature ({mb.get('rule')}; "
                  f"source: {mb.get('source') or '-'}), added to the noise in quadrature; kinds not listed carry none:", ""]
        for kind, d in (mb.get("relative") or {}).items():
            lines.append(f"- {kind}: " + ", ".join(f"{k} {v:.2%}" for k, v in d.items()))
        if mb.get("stale"):
            lines += ["", f"**Stale budget:** {mb['stale']}."]
    if rep.get("calibration"):
        cal = rep["calibration"]
        lines += ["", "## Calibration", "", f"Calibrated spring: `{cal.get('spring_file')}` "
                  f"(spring properties: {cal.get('spring_properties') or 'nominal'})."]
        if cal.get("solver_settings"):
            lines.append(f"Friction law for the solver: {cal['solver_settings']}.")
        if cal.get("rig_corrections"):
            lines.append("Rig corrections (not properties of the spring; apply them to the rig data or the rig "
                         "model): " + ", ".join(f"{k} = {_fmt(v, 4)}" for k, v in cal["rig_corrections"].items()))
    if rep.get("surrogate_error"):
        se = rep["surrogate_error"]
        lines += ["", "## Surrogate", "", f"Fits use a 1-D surrogate (Iwan friction + backbone + mass) fitted to the "
                  f"model; its error against the model (relative RMS force / natural frequency): max "
                  f"{max(se.values()):.3g}, median {np.median(list(se.values())):.3g}. Only surrogate *differences* "
                  f"enter the predictions, so this error cancels to first order."]
    lines += ["", "## Noise (estimated from the data)", ""]
    for n, d in rep["noise"].items():
        lines.append(f"- {n}: " + ", ".join(f"{k} {x:.3g}" for k, x in d.items()))
    for f in made:
        lines += ["", f"![{f}]({f})"]
    with atomic_write(out / "report.md") as fh:
        fh.write("\n".join(lines) + "\n")
    return js
