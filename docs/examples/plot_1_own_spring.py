"""
A spring file of one's own: static and cyclic rig tests
=======================================================

A spring as a drawing gives it: three parabolic leaves with their own free cambers (bolting them together at
the centre leaves an assembly preload, the *nip*, at the liners), eyes on the main leaf, a fixed pin at the
front eye and a shackle at the rear one. The shipped file
``leafspring/data/wagon-spring-nip-shackle.toml`` describes it; we copy it as "our" spring file, run the
static load/unload/reload test and one point of the preloaded cyclic test on it, and read the results the
commands write.

The element size is 40 mm (the default is 20 mm) to keep these pages quick to build; the secant stiffness
moves by well under 1 % between the two (:doc:`/generated/results`, ``accuracy_static.md``).
"""

# %%
# The spring file
# ---------------
# Every key is described in :doc:`/spring_files`. ``free_camber`` gives each leaf its own free arc,
# ``eye_diameter`` the eyes, ``[supports]`` the pin, the shackle and the clamp free in x.
import json
import shutil

import matplotlib.pyplot as plt
import numpy as np
from _run import WORK, leafspring

from leafspring.fem.spring import default_spring_path, load_spring

work = WORK / "own_spring"
work.mkdir(parents=True, exist_ok=True)
spring_file = work / "my-spring.toml"
shutil.copy(default_spring_path().with_name("wagon-spring-nip-shackle.toml"), spring_file)
print(spring_file.read_text())
spec = load_spring(spring_file)
print(f"{spec.n_leaves} leaves, supports {spec.support_front} / {spec.support_rear}, "
      f"whole-spring model: {spec.needs_full_model}")
for k, lf in enumerate(spec.leaves, 1):
    camber = f"{lf.free_camber} m" if lf.free_camber is not None else f"{spec.camber} m ([geometry] camber)"
    print(f"leaf {k}: {lf.kind:9s} length {lf.length:.3f} m, free camber {camber}")

# %%
# Static test
# -----------
# Load to 1.5 x the preload, unload to 0.3 x, reload to 1.0 x (quasi-static: dynamic relaxation at every
# increment). ``summary.json`` holds the figures; ``interleaf_preload_N`` is the nip each interface carries
# after the assembly step.
leafspring("static", "--spring", spring_file, "--element-size", 0.04, "--out", work / "static")
summary = json.loads((work / "static" / "summary.json").read_text())
print("interleaf preload [N]:", [round(v) for v in summary["interleaf_preload_N"]])

data = np.genfromtxt(work / "static" / "static.csv", delimiter=",", names=True, dtype=None, encoding="utf-8")
fig, ax = plt.subplots(figsize=(6.4, 4.2))
for branch in ("load", "unload", "reload"):
    m = data["branch"] == branch
    ax.plot(1e3 * data["displacement_m"][m], 1e-3 * data["force_N"][m], label=branch)
ax.axhline(1e-3 * spec.preload, color="0.6", lw=0.8, ls="--", label="preload")
ax.set_xlabel("clamp displacement [mm]")
ax.set_ylabel("actuator force [kN]")
ax.set_title(f"static test: secant {summary['secant_stiffness_N_per_m'] / 1e6:.2f} kN/mm, "
             f"hysteresis width {summary['hysteresis_width_N'] / 1e3:.1f} kN")
ax.legend()
fig.tight_layout()

# %%
# The assembled spring as the command draws it (``assembly.png``): the leaves after bolting, with the
# interleaf contact forces of the nip.
fig, ax = plt.subplots(figsize=(8, 3.2))
ax.imshow(plt.imread(work / "static" / "assembly.png"))
ax.set_axis_off()
fig.tight_layout()

# %%
# One cyclic point
# ----------------
# Preload, then x = x_pre + A sin(2 pi f t) until the loop is steady: A = 5 mm, f = 3 Hz, at most 3 cycles.
# S = F0 / x0 and D = E / (F0 x0) are the loop metrics of the paper's eqs. 2 and 3 (:doc:`/physics`).
leafspring("cyclic", "--spring", spring_file, "--element-size", 0.04, "--amplitude", 0.005,
           "--frequency", 3, "--cycles", 3, "--out", work / "cyclic")
cyc = json.loads((work / "cyclic" / "summary.json").read_text())
loop = np.genfromtxt(work / "cyclic" / "cyclic.csv", delimiter=",", names=True)
period = 1 / cyc["frequency_Hz"]
last = loop["time_s"] >= loop["time_s"][-1] - period
fig, ax = plt.subplots(figsize=(6.4, 4.2))
ax.plot(1e3 * loop["displacement_m"], 1e-3 * loop["force_N"], color="0.75", lw=0.8, label="all cycles")
ax.plot(1e3 * loop["displacement_m"][last], 1e-3 * loop["force_N"][last], color="C3", label="last cycle")
ax.set_xlabel("clamp displacement [mm]")
ax.set_ylabel("actuator force [kN]")
ax.set_title(f"A = 5 mm, f = 3 Hz: S = {cyc['stiffness_N_per_m'] / 1e6:.2f} kN/mm, D = {cyc['damping_D']:.2f}")
ax.legend()
fig.tight_layout()

# %%
# The cyclic stiffness at 5 mm is higher than the static secant: at small amplitudes the leaves stick
# over part of the stroke (friction lock). A sweep over amplitude and frequency (next example) turns such
# points into the spring's stiffness and damping surfaces.
