"""
A rig campaign: diagnosis and a calibrated spring
=================================================

A campaign is a folder of rig data: ``campaign.toml`` naming the nominal spring file and one CSV per test
(:doc:`/campaign_format`). ``leafspring diagnose`` compares it with the virtual rig, fits each candidate
unmodelled effect on training folds of the tests, ranks the effects by the gap they leave on the held-out
tests, and writes a report; ``--calibrated-spring`` writes the spring with the fitted spring properties.

Here the campaign is synthetic, so that we know the answer: ``make-campaign`` runs the virtual rig on the
reference spring with the interleaf friction at 0.4 instead of the nominal 0.3, adds sensor noise (0.2 % of
each channel's full scale) and writes the label (the truth) outside the campaign folder. ``--grid small``
(a static test, 4 cyclic points, 2 impacts) and ``--model surrogate`` (the fast 1-D model of the spring
alone, instead of the FE with its cached runs) keep it to seconds; with real data one would use the default
``--model auto``, the FE.
"""

# %%
# The campaign
# ------------
import json

import matplotlib.pyplot as plt
import numpy as np
from _run import WORK, leafspring

from leafspring.fem.spring import load_spring
from leafspring.gap.campaign import read_campaign

work = WORK / "diagnosis"
leafspring("make-campaign", "--effect", "friction_coefficient", "--param", 0.4, "--noise", 0.002, "--grid",
           "small", "--model", "surrogate", "--out", work / "campaign")
campaign = read_campaign(work / "campaign")
for test in campaign.tests:
    print(f"{test.name:16s} {test.kind:7s} {test.time.size:6d} samples, preload {test.preload} N")

# %%
# A cyclic test as the rig records it: force against displacement over its cycles, noise included.
cyc = next(t for t in campaign.tests if t.kind == "cyclic")
fig, ax = plt.subplots(figsize=(6.4, 4.2))
ax.plot(1e3 * cyc.displacement, 1e-3 * cyc.force, lw=0.6)
ax.set_xlabel("displacement [mm]")
ax.set_ylabel("force [kN]")
ax.set_title(f"campaign test {cyc.name}")
fig.tight_layout()

# %%
# The diagnosis
# -------------
leafspring("diagnose", work / "campaign", "--model", "surrogate", "--calibrated-spring",
           work / "calibrated.toml", "--out", work / "report")
report = json.loads((work / "report" / "report.json").read_text())
truth = json.loads((work / "campaign.label.json").read_text())
print("verdict:", report["verdict"], " truth:", truth["effect"], truth["parameters"])

# %%
# The ranking: the gap each candidate effect leaves on the held-out tests (RMS z-score over features and
# tests; 1 = the noise level estimated from the data). The friction coefficient closes it; the Stribeck law,
# which contains it, comes second.
rank = report["ranking"]
fig, ax = plt.subplots(figsize=(7, 3.8))
names = [r["effect"] for r in rank]
ax.barh(names, [r["gap_after_heldout"] for r in rank], color="C0", label="after (held out)")
ax.axvline(report["gap_before"], color="C3", ls="--", label="before")
ax.axvline(1.0, color="0.4", ls=":", label="noise level")
ax.set_xscale("log")
ax.invert_yaxis()
ax.set_xlabel("gap [RMS z]")
ax.legend(loc="lower right", fontsize="small")
fig.tight_layout()

# %%
# The report's own figure of where the gap lies, per test and feature, before and after the winning
# effect (``heatmap.png``; ``report.md`` explains every figure).
fig, ax = plt.subplots(figsize=(9, 4.5))
ax.imshow(plt.imread(work / "report" / "heatmap.png"))
ax.set_axis_off()
fig.tight_layout()

# %%
# The calibrated spring
# ---------------------
# The nominal spring file with the fitted friction coefficient: ready for ``leafspring sweep --spring``.
nominal = load_spring(work / "campaign" / "spring.toml")
calibrated = load_spring(work / "calibrated.toml")
print(f"friction: nominal {nominal.friction:.3f}, calibrated {calibrated.friction:.4f}, "
      f"truth {truth['parameters']['mu']}")

# %%
# Regenerated surfaces
# --------------------
# Two cyclic points (A = 5 and 15 mm at 2 Hz, 40 mm elements) of the nominal and the calibrated spring: the
# higher friction stiffens the spring and widens its loops. A real study would regenerate the full grid
# (``leafspring sweep --spring calibrated.toml --out DIR``).
from leafspring.fem import surfaces  # noqa: E402

rows = {}
for name, spring in (("nominal", work / "campaign" / "spring.toml"), ("calibrated", work / "calibrated.toml")):
    leafspring("sweep", "--spring", spring, "--amplitudes", 0.005, 0.015, "--frequencies", 2,
               "--element-size", 0.04, "--no-plots", "--workers", 2, "--out", work / f"sweep-{name}")
    rows[name] = surfaces.load(work / f"sweep-{name}")
fig, axs = plt.subplots(1, 2, figsize=(9, 3.6))
for name, s in rows.items():
    axs[0].plot(1e3 * s.amplitudes, s.grids["stiffness_N_per_m"][:, 0] / 1e6, "o-", label=name)
    axs[1].plot(1e3 * s.amplitudes, s.grids["damping_D"][:, 0], "o-", label=name)
axs[0].set_ylabel("S [kN/mm]")
axs[1].set_ylabel("D [-]")
for ax in axs:
    ax.set_xlabel("amplitude A [mm] (2 Hz)")
    ax.set_xticks([5, 15])
    ax.legend()
fig.tight_layout()
