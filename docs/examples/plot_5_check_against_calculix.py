"""
Checking the model against CalculiX
===================================

leafspring's accuracy is measured against an independent code: a 2-D plane-stress continuum of the same
spring in CalculiX, with its own contact and friction (``benchmarks/calculix/``: a deck writer, a runner, a
parser). Its results are committed as CSV files under ``benchmarks/calculix/results/``, so checking the FE
against them needs no CalculiX on the machine; rerunning CalculiX itself is
``python benchmarks/calculix/run.py`` (see that folder's README).

This example overlays the FE's static test and quasi-static loop of the reference spring on the committed
CalculiX curves and computes the same figures from both with the same functions, as the benchmark scripts
``benchmarks/accuracy_static.py`` and ``benchmarks/accuracy_loops.py`` do on finer meshes (their tables:
:doc:`/generated/results`).
"""

# %%
# The static test against CalculiX
# --------------------------------
import matplotlib.pyplot as plt
import numpy as np
from _run import ROOT

from leafspring.fem.metrics.loops import loop_metrics
from leafspring.fem.rig import SolverSettings, quasi_static_loop, static_summary, static_test
from leafspring.fem.spring import load_spring

CCX = ROOT / "benchmarks" / "calculix" / "results"

spec = load_spring()  # the shipped reference spring, mu = 0.3
settings = SolverSettings(element_size=0.04)
fe = static_test(spec, settings)
ccx = np.genfromtxt(CCX / "static_mu0.3.csv", delimiter=",", names=True, dtype=None, encoding="utf-8")
ccx_summary = static_summary(ccx["displacement_m"], ccx["force_N"], ccx["branch"], spec.preload)

fig, ax = plt.subplots(figsize=(6.4, 4.2))
ax.plot(1e3 * ccx["displacement_m"], 1e-3 * ccx["force_N"], color="k", lw=2.5, alpha=0.35, label="CalculiX")
ax.plot(1e3 * fe.displacement, 1e-3 * fe.force, color="C3", lw=1.0, label="leafspring FE (40 mm elements)")
ax.set_xlabel("clamp displacement [mm]")
ax.set_ylabel("actuator force [kN]")
ax.set_title("static load / unload / reload, reference spring, mu = 0.3")
ax.legend()
fig.tight_layout()

for key, label in (("secant_stiffness_N_per_m", "secant stiffness [N/m]"),
                   ("hysteresis_width_N", "hysteresis width [N]")):
    a, b = fe.summary[key], ccx_summary[key]
    print(f"{label:24s} FE {a:11.4g}   CalculiX {b:11.4g}   {100 * (a / b - 1):+.2f} %")

# %%
# A loop about the preload against CalculiX
# -----------------------------------------
# CalculiX runs the loop quasi-statically, so the FE's counterpart is its quasi-static loop (dynamic
# relaxation at every increment); both loops' S, E and D come from :func:`leafspring.fem.metrics.loops.loop_metrics`.
A = 0.005
x, F, m_fe = quasi_static_loop(spec, A, settings=settings, steps_per_cycle=48)
loop = np.genfromtxt(CCX / "loop_mu0.3_A5mm.csv", delimiter=",", names=True)
last = loop["cycle"] == loop["cycle"].max()
m_ccx = loop_metrics(loop["displacement_m"][last], loop["force_N"][last], 1.0)

fig, ax = plt.subplots(figsize=(6.4, 4.2))
ax.plot(1e3 * loop["displacement_m"][last], 1e-3 * loop["force_N"][last], color="k", lw=2.5, alpha=0.35,
        label="CalculiX")
ax.plot(1e3 * np.append(x, x[0]), 1e-3 * np.append(F, F[0]), color="C3", lw=1.0, marker=".", ms=3,
        label="leafspring FE, quasi-static")
ax.set_xlabel("clamp displacement [mm]")
ax.set_ylabel("actuator force [kN]")
ax.set_title("loop about the preload, A = 5 mm, mu = 0.3")
ax.legend()
fig.tight_layout()
for name in ("stiffness", "loop_energy", "damping"):
    a, b = getattr(m_fe, name), getattr(m_ccx, name)
    print(f"{name:12s} FE {a:11.4g}   CalculiX {b:11.4g}   {100 * (a / b - 1):+.2f} %")

# %%
# The committed CalculiX loops over amplitude and friction (``loops_summary.csv``) are the reference the
# accuracy tables hold the FE to, on the default and a finer mesh.
summ = np.genfromtxt(CCX / "loops_summary.csv", delimiter=",", names=True)
fig, axs = plt.subplots(1, 2, figsize=(9, 3.6))
for mu in np.unique(summ["mu"]):
    r = summ[summ["mu"] == mu]
    axs[0].plot(1e3 * r["amplitude_m"], r["S_N_per_m"] / 1e6, "o-", label=f"mu = {mu:g}")
    axs[1].plot(1e3 * r["amplitude_m"], r["D"], "o-", label=f"mu = {mu:g}")
axs[0].set_ylabel("S [kN/mm]")
axs[1].set_ylabel("D [-]")
amps = 1e3 * np.unique(summ["amplitude_m"])
for ax in axs:
    ax.set_xscale("log")
    ax.set_xticks(amps, labels=[f"{a:g}" for a in amps])
    ax.minorticks_off()
    ax.set_xlabel("amplitude A [mm]")
    ax.legend()
fig.suptitle("CalculiX loops of the reference spring (committed results)")
fig.tight_layout()
