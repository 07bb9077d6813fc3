"""
The spring element: a ride with the spring's hysteresis, and the FMU for one's own vehicle code
===============================================================================================

``leafspring element`` fits an Iwan model (Jenkins sliders in parallel with a spring and the structural
damping) to FE cyclic tests of a spring file; the reference spring's element is shipped
(``leafspring/data/reference-element.toml``). ``leafspring ride --element FILE`` rides the wagon with that
element as every spring: a small reversal inside a larger stroke meets the stuck stiffness, as the FE
spring does (Masing's rules), which the surfaces' lookup cannot. ``leafspring export-fmu`` writes the same
element as an FMI 2.0 co-simulation FMU.
"""

# %%
# The element file
# ----------------
# Stiffnesses and slip displacements of its sliders, the elastic spring, the damping and the load gain of
# the slip limits, with units in the key names.
import json

import matplotlib.pyplot as plt
import numpy as np
from _run import ROOT, WORK, leafspring

element = ROOT / "leafspring" / "data" / "reference-element.toml"
print("\n".join(line for line in element.read_text().splitlines() if not line.startswith("#"))[:900])

# %%
# A ride with the element
# -----------------------
# Class 4 rail at 20 m/s, 1 km, every step kept (``--full-rate``) to draw the force against the deflection.
work = WORK / "element"
leafspring("ride", "--element", element, "--speed", 20, "--length", 1000, "--full-rate", "--out", work / "ride")
summary = json.loads((work / "ride" / "summary.json").read_text())
print(f"body RMS {summary['body_accel_rms_m_per_s2']:.4f} m/s^2, Wz {summary['sperling_wz']:.3f}, "
      f"spring-force RMS {summary['spring_force_rms_mean_N']:.0f} N")

ride = np.genfromtxt(work / "ride" / "ride.csv", delimiter=",", names=True)
fig, axs = plt.subplots(1, 2, figsize=(10, 3.8))
sl = slice(0, 4000)  # the first 4 s
axs[0].plot(1e3 * ride["deflection_axle1_m"][sl], 1e-3 * ride["spring_force_axle1_N"][sl], lw=0.6)
axs[0].set_xlabel("axle 1 spring deflection about the preload [mm] (< 0 compressed)")
axs[0].set_ylabel("force of one spring about the preload [kN]")
axs[0].set_title("minor loops inside larger strokes (first 4 s)")
axs[1].plot(ride["t_s"], 1e-3 * ride["spring_force_axle1_N"], lw=0.5)
axs[1].set_xlabel("t [s]")
axs[1].set_ylabel("axle 1 spring force [kN]")
axs[1].set_title("the spring force over the ride")
fig.tight_layout()

# %%
# The same element as an FMU
# --------------------------
# Inputs deflection [m] and its rate [m/s], output the force [N]; the parameters are the element file's.
# The README's reference page has a short fmpy script that drives it over a ride's deflection history.
leafspring("export-fmu", "--element", element, "--out", work / "spring.fmu")
from fmpy import read_model_description  # noqa: E402  (reads the XML only; the FMU is not run here)

md = read_model_description(str(work / "spring.fmu"))
for v in md.modelVariables[:8]:
    print(f"{v.name:22s} {v.causality:10s} {v.unit or '':8s} {v.description}")
