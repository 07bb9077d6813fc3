"""
Surfaces to a ride: linear against nonlinear, and the coverage warning
======================================================================

A sweep of cyclic rig tests over amplitude x frequency gives the spring's dynamic stiffness k1(A, f) and
damping c1(A, f) surfaces; ``leafspring ride`` then runs the 6-DOF wagon over a random rail with each
axle's k1, c1 following those surfaces at the amplitude and frequency its spring deflection shows, and, on
the same rail, the linear companion with the surfaces' grid means.

The grid here is deliberately coarse (3 amplitudes x 2 frequencies, 40 mm elements) so that these pages
build in minutes. That makes it the right place to see the warning a ride gives when it drives the springs
outside the grid the sweep covered.
"""

# %%
# A coarse sweep
# --------------
# ``--force-channel supports``: the surfaces hold the force the spring passes into the frame through its
# tips, which is what the wagon's bogie receives. Finished points are kept under ``points/``: rerunning the
# same command, or one with more grid values, recomputes only what is new.
import json

import matplotlib.pyplot as plt
import numpy as np
from _run import WORK, leafspring

from leafspring.fem import surfaces

work = WORK / "ride"
leafspring("sweep", "--amplitudes", 0.002, 0.006, 0.015, "--frequencies", 2, 6, "--element-size", 0.04,
           "--force-channel", "supports", "--no-plots", "--workers", 2, "--out", work / "sweep")
surf = surfaces.load(work / "sweep")
print("amplitudes [m]:", surf.amplitudes, " frequencies [Hz]:", surf.frequencies)

fig, axs = plt.subplots(1, 2, figsize=(9, 3.6))
for f_i, f in enumerate(surf.frequencies):
    axs[0].plot(1e3 * surf.amplitudes, surf.grids["stiffness_N_per_m"][:, f_i] / 1e6, "o-", label=f"{f:g} Hz")
    axs[1].plot(1e3 * surf.amplitudes, surf.grids["equivalent_viscous_N_s_per_m"][:, f_i] / 1e3, "o-", label=f"{f:g} Hz")
axs[0].set_ylabel("k1 [kN/mm]")
axs[1].set_ylabel("c1 [kN s/m]")
for ax in axs:
    ax.set_xlabel("amplitude A [mm]")
    ax.set_xticks(1e3 * surf.amplitudes)
    ax.legend()
fig.suptitle("the sweep's surfaces (one spring)")
fig.tight_layout()

# %%
# A ride on those surfaces
# ------------------------
# Class 4 rail, 20 m/s, 2 km. The command prints a warning when more than 5 % of the tracked time lies
# outside the grid, and says which amplitudes and frequencies to add.
leafspring("ride", "--surfaces", work / "sweep", "--speed", 20, "--length", 2000, "--out", work / "ride")
summary = json.loads((work / "ride" / "summary.json").read_text())
lin = summary["linear_companion"]
print(f"nonlinear: body RMS {summary['body_accel_rms_m_per_s2']:.4f} m/s^2, Wz {summary['sperling_wz']:.3f}")
print(f"linear:    body RMS {lin['body_accel_rms_m_per_s2']:.4f} m/s^2, Wz {lin['sperling_wz']:.3f}")

# %%
# Linear against nonlinear
# ------------------------
# ``--linear`` rides the same rail (same class, length and seed) with constant k1, c1: the surfaces' grid
# means, as the companion does. ``ride.csv`` of each holds the body-centre acceleration.
leafspring("ride", "--surfaces", work / "sweep", "--linear", "--speed", 20, "--length", 2000,
           "--out", work / "ride-linear")
fig, ax = plt.subplots(figsize=(9, 3.6))
for name, label in (("ride-linear", "linear"), ("ride", "nonlinear")):
    ride = np.genfromtxt(work / name / "ride.csv", delimiter=",", names=True)
    ax.plot(ride["t_s"], ride["body_centre_accel_m_per_s2"], lw=0.7, label=label)
ax.set_xlim(20, 40)
ax.set_xlabel("time [s]")
ax.set_ylabel("body-centre acceleration [m/s$^2$]")
ax.legend(loc="upper right")
ax.set_title("20 s of the ride, class 4 at 20 m/s")
fig.tight_layout()

# %%
# k1 and c1 as the ride drives them
# ---------------------------------
# ``k1c1.csv`` holds each axle's k1 and c1, updated five times a second from the tracked amplitude and
# frequency of its spring deflection.
k1c1 = np.genfromtxt(work / "ride" / "k1c1.csv", delimiter=",", names=True)
fig, axs = plt.subplots(2, 1, figsize=(9, 4.6), sharex=True)
for n in k1c1.dtype.names[1:]:
    ax = axs[0] if n.startswith("k1") else axs[1]
    ax.plot(k1c1["t_s"], k1c1[n] / (1e6 if n.startswith("k1") else 1e3), lw=0.8, label=n.split("_")[1])
axs[0].axhline(summary["k1_linear_N_per_m"] / 1e6, color="k", ls="--", lw=0.8, label="linear (grid mean)")
axs[1].axhline(summary["c1_linear_N_s_per_m"] / 1e3, color="k", ls="--", lw=0.8, label="linear (grid mean)")
axs[0].set_ylabel("k1 [kN/mm]")
axs[1].set_ylabel("c1 [kN s/m]")
axs[1].set_xlabel("time [s]")
for ax in axs:
    ax.legend(loc="upper right", fontsize="small")
fig.tight_layout()

# %%
# The coverage warning
# --------------------
# The tracker found the springs working at amplitudes of a fraction of a millimetre, well below the
# smallest amplitude of this grid, and at frequencies partly below its lowest. There the look-up holds the
# edge values, so k1 and c1 stay pinned to the 2 mm column of the surfaces: the nonlinear ride is then only
# as good as that extrapolation. The summary records the share of time outside the grid and the tracked
# ranges; the fix is the one the warning names: rerun the sweep with those values added (its finished
# points are reused). The default grid (``leafspring sweep --out DIR``: 12 amplitudes from 0.05 mm, 17
# frequencies from 0.5 Hz) leaves a class-4 ride at 10-40 m/s 0 % of its time outside
# (``ride_coverage.md`` in :doc:`/generated/results`).
print(f"outside the grid: {100 * summary['tracker_outside_grid_fraction']:.0f} % of the tracked time")
print(summary["tracker_grid_advice"])
A0, A1 = summary["tracker_amplitude_range_m"]
f0, f1 = summary["tracker_frequency_range_Hz"]
fig, ax = plt.subplots(figsize=(6.4, 4.2))
AA, FF = np.meshgrid(surf.amplitudes, surf.frequencies)
ax.plot(1e3 * AA.ravel(), FF.ravel(), "ks", label="sweep grid")
ax.add_patch(plt.Rectangle((1e3 * A0, f0), 1e3 * (A1 - A0), f1 - f0, color="C1", alpha=0.35,
                           label="tracked (1st-99th percentile)"))
ax.set_xscale("log")
ax.set_xticks([0.1, 0.2, 0.5, 1, 2, 5, 10, 20], labels=["0.1", "0.2", "0.5", "1", "2", "5", "10", "20"])
ax.minorticks_off()
ax.set_xlim(0.1, 30)
ax.set_ylim(0, 8)
ax.set_xlabel("amplitude A [mm]")
ax.set_ylabel("frequency f [Hz]")
ax.legend(loc="upper left")
ax.set_title("where the ride drives the springs")
fig.tight_layout()
