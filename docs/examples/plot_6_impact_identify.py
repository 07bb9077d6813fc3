"""
An impact test, and f_n and damping from an impact record
=========================================================

``leafspring impact`` holds the spring at a preload and strikes the clamp with a half-sine hammer blow; the
clamp's acceleration rings down at the spring's first natural frequency f_n, and the decay gives its damping
ratio. ``leafspring impact --identify RECORD.csv`` does the second half alone, on a record from a rig (the
campaign format's impact columns), with no FE run; ``--write-spring`` then writes the spring file with that
damping in its ``[damping]`` table.

The FE runs here use 40 mm elements (the default is 20 mm) to keep these pages quick to build.
"""

# %%
# The FE impact test at two preloads
# ----------------------------------
# The paper's 3 t and 5 t (29420 N and 49033 N). Each preload writes its record ``impact_<P>N.csv``
# (time, clamp acceleration, hammer force); ``summary.json`` holds f_n and the damping ratio of each.
import json

import matplotlib.pyplot as plt
import numpy as np
from _run import WORK, leafspring

work = WORK / "impact"
leafspring("impact", "--preload", 29420, 49033, "--element-size", 0.04, "--out", work / "fe")
tests = json.loads((work / "fe" / "summary.json").read_text())["tests"]
for s in tests:
    print(f"preload {s['preload_N']:.0f} N: f_n {s['natural_frequency_Hz']:.2f} Hz, "
          f"damping ratio {s['damping_ratio']:.5f} (structural damping in the spring file: "
          f"{s['structural_damping_ratio']} from {s['structural_damping_frequency_Hz']:g} Hz)")

fig, axs = plt.subplots(len(tests), 1, figsize=(8, 5.2), sharex=True)
for ax, s in zip(axs, tests):
    rec = np.genfromtxt(work / "fe" / f"impact_{s['preload_N']:.0f}N.csv", delimiter=",", names=True)
    ax.plot(1e3 * rec["time_s"], rec["acceleration_m_per_s2"], lw=0.6)
    ax.set_ylabel("clamp accel. [m/s$^2$]")
    ax.set_title(f"{s['preload_N']:.0f} N: f_n = {s['natural_frequency_Hz']:.1f} Hz, "
                 f"damping ratio {s['damping_ratio']:.4f}", fontsize=10)
axs[-1].set_xlabel("t [ms]")
fig.tight_layout()

# %%
# A record as a rig would give it
# -------------------------------
# A rig's data acquisition samples at its own rate and adds sensor noise. We make such a record from the FE
# one at 29420 N: resampled at 10 kHz, with white noise of 1 % of the peak acceleration, written in the
# campaign format (``time_s, acceleration_m_per_s2, hammer_force_N``).
fe = np.genfromtxt(work / "fe" / "impact_29420N.csv", delimiter=",", names=True)
t = np.arange(0.0, fe["time_s"][-1], 1e-4)
acc = np.interp(t, fe["time_s"], fe["acceleration_m_per_s2"])
acc += 0.01 * np.abs(acc).max() * np.random.default_rng(0).standard_normal(t.size)
hammer = np.interp(t, fe["time_s"], fe["hammer_force_N"])
record = work / "rig_impact_3t.csv"
np.savetxt(record, np.column_stack([t, acc, hammer]), delimiter=",", fmt="%.9g",
           header="time_s,acceleration_m_per_s2,hammer_force_N", comments="")

# %%
# Identify f_n and the damping ratio
# ----------------------------------
# ``identify.json`` holds the two figures and where the decay fitted starts (after the blow);
# ``--write-spring`` writes the spring file (here the shipped reference spring, ``--spring``'s default) with
# ``[damping] ratio`` and ``frequency`` set to what the record shows.
leafspring("impact", "--identify", record, "--write-spring", work / "identified-spring.toml",
           "--out", work / "identify")
ident = json.loads((work / "identify" / "identify.json").read_text())
fn, zeta, t0 = ident["natural_frequency_Hz"], ident["damping_ratio"], ident["decay_start_s"]
print(f"record: f_n {fn:.2f} Hz, damping ratio {zeta:.5f}; "
      f"the FE test it came from: {tests[0]['natural_frequency_Hz']:.2f} Hz, {tests[0]['damping_ratio']:.5f}")
text = (work / "identified-spring.toml").read_text()
print(text[text.index("\n[damping]") + 1:].split("\n\n")[0])

# %%
# What the identification sees
# ----------------------------
# The clamp's acceleration carries the spring-on-clamp mode and, stronger in acceleration (weighted by
# omega^2), the leaves' own bending mode (the acceleration spectrum's second peak). The identification
# therefore finds f_n where the *displacement* spectrum ``|A(f)| / (2 pi f)^2`` peaks, and fits the decay on
# the record low-passed at 2 f_n
# (``leafspring.fem.metrics.decay.identify_decay``). Left: that low-passed record with the envelope
# exp(-zeta 2 pi f_n t) of the identified figures; right: the two spectra.
from scipy.signal import butter, find_peaks, sosfiltfilt  # noqa: E402

low = sosfiltfilt(butter(4, 2 * fn, btype="low", fs=1e4, output="sos"), acc - acc.mean())
after = t >= t0
ta, la = t[after], low[after]
centre = la.mean()
decay = np.exp(-zeta * 2 * np.pi * fn * (ta - ta[0]))
ext = np.concatenate([find_peaks(la - centre)[0], find_peaks(centre - la)[0]])
a0 = np.median(np.abs(la[ext] - centre) / decay[ext])  # the envelope's start that best fits every extremum
fig, axs = plt.subplots(1, 2, figsize=(10, 3.8))
axs[0].plot(1e3 * t, low, lw=0.6, color="0.4", label=f"record low-passed at {2 * fn:.0f} Hz")
axs[0].plot(1e3 * ta, centre + a0 * decay, "C3", label="identified envelope")
axs[0].plot(1e3 * ta, centre - a0 * decay, "C3")
axs[0].set_xlabel("t [ms]")
axs[0].set_ylabel("clamp accel. [m/s$^2$]")
axs[0].legend(loc="upper right", fontsize=8)
spec = np.abs(np.fft.rfft((acc[after] - acc[after].mean()) * np.hanning(after.sum())))
freq = np.fft.rfftfreq(after.sum(), 1e-4)
disp = spec / (2 * np.pi * np.maximum(freq, 1.0)) ** 2
axs[1].semilogy(freq, spec / spec.max(), lw=0.8, label="acceleration")
band = freq > 20  # below, a 0.25 s record's leakage and drift dominate the 1/f^2 weighting
axs[1].semilogy(freq[band], disp[band] / disp[band].max(), lw=0.8, label="displacement")
axs[1].axvline(fn, color="C3", ls="--", label=f"f_n = {fn:.1f} Hz")
axs[1].set_xlim(0, 400)
axs[1].set_ylim(1e-5, 2)
axs[1].set_xlabel("f [Hz]")
axs[1].set_ylabel("spectrum (normalised)")
axs[1].legend(fontsize=8)
fig.tight_layout()

# %%
# The identified ratio is the record's *total* damping: on a rig it holds the inter-leaf friction as well
# as the steel's and the joints' losses. Written into ``[damping]`` it becomes the FE's structural damping,
# and the FE's own friction then adds its share on top; the impact test of the FE without structural
# damping shows how small that share is (:doc:`/generated/results`, ``damping.md``). For a spring whose
# record shows much more damping than the model, the diagnosis of a whole campaign
# (:ref:`sphx_glr_auto_examples_plot_3_campaign_diagnosis.py`) says which effect accounts for it.
