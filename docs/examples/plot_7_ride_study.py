"""
A ride study: speeds x track classes, linear against nonlinear
==============================================================

``leafspring ride-study`` runs the ride of :ref:`the ride example
<sphx_glr_auto_examples_plot_2_surfaces_to_ride.py>` over a grid of speeds and track classes, each ride
twice on the same rail: with k1, c1 following the surfaces (nonlinear) and with the surfaces' means
(linear). One rail is drawn per class, so the speeds of a class cross the same irregularity. The rides run
on the sweep's executor (local worker processes by default, ``--workers 1`` in-process, or a Dask cluster).

The surfaces here are the committed FE sweep of the reference spring that the ride comparison uses
(``benchmarks/results/ride_comparison_surfaces_supports``: 6 amplitudes x 7 frequencies 0.7-14 Hz, 20 mm
elements, the supports channel the wagon's bogie receives), so no FE runs while these pages build; the
rides are 1 km each.
"""

# %%
# The study
# ---------
# Classes 3 and 5 at 10 to 40 m/s. When rides drive the springs outside the sweep's grid for more than 5 %
# of their tracked time, the study says so in one line and names the amplitudes and frequencies to add (here
# the slowest rides come close to the sweep's lowest frequency); surfaces of another force channel than the
# one the bogie receives get a line too.
import csv

import matplotlib.pyplot as plt
from _run import ROOT, WORK, leafspring

surfaces = ROOT / "benchmarks" / "results" / "ride_comparison_surfaces_supports"
work = WORK / "ride_study"
leafspring("ride-study", "--surfaces", surfaces, "--speeds", 10, 20, 30, 40, "--classes", 3, 5,
           "--length", 1000, "--workers", 1, "--out", work / "study")

# %%
# What ``study.csv`` holds
# ------------------------
# One row a ride: class, speed, mode, the body's acceleration RMS and maximum, Sperling's ride index Wz,
# the bogies' maxima, the springs' largest deflection, the mean k1, c1 the ride used and the share of its
# tracked time outside the surfaces' grid.
with open(work / "study" / "study.csv", newline="") as fh:
    rows = list(csv.DictReader(fh))
print(f"{len(rows)} rides; columns: {', '.join(rows[0])}")
print(f"{'class':>5} {'V [m/s]':>7} {'mode':>9} {'RMS [m/s^2]':>11} {'Wz':>6} {'outside grid':>12}")
for r in rows:
    print(f"{r['track_class']:>5} {float(r['speed_m_per_s']):7.0f} {r['mode']:>9} "
          f"{float(r['body_accel_rms_m_per_s2']):11.4f} {float(r['sperling_wz']):6.3f} "
          f"{float(r['tracker_outside_grid_fraction']):12.1%}")

# %%
# Comfort against speed
# ---------------------
# Wz and the body's RMS acceleration per class, nonlinear (solid) and linear (dashed). The command draws
# the same figures (``study_wz.png``, ``study_rms.png``, ``study_max.png``).
fig, axs = plt.subplots(1, 2, figsize=(10, 3.8))
for i, cls in enumerate(sorted({r["track_class"] for r in rows})):
    for mode, ls in (("nonlinear", "-"), ("linear", "--")):
        sel = sorted((float(r["speed_m_per_s"]), r) for r in rows if r["track_class"] == cls and r["mode"] == mode)
        v = [s for s, _ in sel]
        axs[0].plot(v, [float(r["sperling_wz"]) for _, r in sel], ls, marker="o", color=f"C{i}",
                    label=f"class {cls}, {mode}")
        axs[1].plot(v, [float(r["body_accel_rms_m_per_s2"]) for _, r in sel], ls, marker="o", color=f"C{i}")
axs[0].set_ylabel("Sperling Wz")
axs[1].set_ylabel("body accel. RMS [m/s$^2$]")
for ax in axs:
    ax.set_xlabel("speed [m/s]")
axs[0].legend(fontsize=8)
fig.tight_layout()

# %%
# Which mode finds a speed rough
# ------------------------------
# The linear ride's k1, c1 are the surfaces' grid means; the nonlinear ride's k1 follows each axle's
# strokes, and the small strokes of a ride meet the stuck, stiffer spring, so its mean k1 is higher. The two
# springs put the wagon's resonances at different speeds, so neither mode is rougher everywhere:
for cls in sorted({r["track_class"] for r in rows}):
    by = {(float(r["speed_m_per_s"]), r["mode"]): r for r in rows if r["track_class"] == cls}
    k1 = {m: float(next(r for (v, mm), r in by.items() if mm == m)["k1_mean_N_per_m"]) / 1e6
          for m in ("linear", "nonlinear")}
    rougher = [f"{v:g}" for (v, m), r in sorted(by.items()) if m == "nonlinear"
               and float(r["sperling_wz"]) > float(by[(v, "linear")]["sperling_wz"])]
    print(f"class {cls}: mean k1 linear {k1['linear']:.2f} kN/mm, nonlinear {k1['nonlinear']:.2f} kN/mm; "
          f"nonlinear Wz higher at {', '.join(rougher) or 'no'} m/s")

# %%
# Which of the two is nearer the spring is what the ride comparison answers, against the FE spring itself
# in the loop (:doc:`/reference`, "The FE spring in the loop"): the surface lookup overstates the spring's
# effect, and the hysteretic spring element (:ref:`sphx_glr_auto_examples_plot_4_spring_element.py`)
# follows the FE spring closely.
