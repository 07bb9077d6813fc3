"""Which force the surfaces hold: S, E, D of the actuator, supports and compensated channels over frequency.

Not a test; run::

    python benchmarks/force_channels.py [--workers 2] [--work DIR] [--out benchmarks/results/force_channels.md]

It runs ``leafspring sweep --amplitudes 0.0075 0.010 --frequencies 2 5 8 11 12 13 14 15`` once per force channel
into one folder (``--work``; the FE points are computed by the first and reused by the others, as every point
file records all three channels) and tabulates S, E and D per channel and frequency, then S(15 Hz)/S(2 Hz) - 1
per channel and amplitude. If inertia is the whole cause of the actuator's stiffness loss, the compensated
channel is flat: its mass is the clamp-side (kinetic-energy) mass of ``fem.rig.cyclic.clamp_side_mass``, which the
table sets beside the mass a least-squares fit S_act(f) = S_0 - m (2 pi f)^2 finds in the actuator channel. The
supports channel differs from the actuator by the spring's momentum, whose mass (m_clamp + sum m phi_y) exceeds
the clamp-side mass; the difference predicts the supports' rise, (m_P - m_c) (2 pi f)^2 / S.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

#: what this script keeps under benchmarks/results/ (file names, * for a run's tag; the user guide's benchmark
#: list is written from this)
RESULTS = ("force_channels.md",)

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _table import emit  # noqa: E402

from leafspring.cli import main  # noqa: E402
from leafspring.fem.surfaces import load  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
AMPLITUDES = ["0.0075", "0.010"]  # [m] as the command gives them
FREQUENCIES = ["2", "5", "8", "11", "12", "13", "14", "15"]  # [Hz]
CHANNELS = ("actuator", "supports", "compensated")
FLAT = 0.02  # |S(15 Hz) / S(2 Hz) - 1| below 2 %: flat (the goal)


def _masses():
    """(clamp-side mass m_c, momentum mass m_P, whole vertical mass) of the default spring [kg] (full spring)."""
    from leafspring.fem.rig.cyclic import clamp_side_mass
    from leafspring.fem.rig.damping import rig_reference
    from leafspring.fem.rig.dynamic_run import preloaded_start
    from leafspring.fem.spring import load_spring

    _, _, asm, qs, _, _, st = preloaded_start(load_spring(), None, None)
    m = asm.model
    q_rig = st.q if qs.bolted is None else st.q - qs.q_assembled
    phi = rig_reference(q_rig, m.group, driven=True)
    m_c = qs.factor * clamp_side_mass(m, phi)
    m_p = qs.factor * (m.group_mass + float(np.sum(m.mass[1::3] * phi[1::3])))
    total = qs.factor * (m.group_mass + float(np.sum(m.mass[1::3])))
    return m_c, m_p, total, qs.factor * m.group_mass


def main_(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", type=int, default=None, help="local worker processes (default: all cores)")
    ap.add_argument("--work", default=str(ROOT / "results" / "force_channels_sweep"),
                    help="the sweep folder (reused to resume; not committed)")
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "force_channels.md"))
    a = ap.parse_args(argv)
    tables = {}
    for ch in CHANNELS:
        args = ["sweep", "--amplitudes", *AMPLITUDES, "--frequencies", *FREQUENCIES, "--no-plots",
                "--force-channel", ch, "--out", a.work]
        if a.workers is not None:
            args += ["--workers", str(a.workers)]
        if main(args) != 0:
            print(f"force_channels: leafspring {' '.join(args)} failed", file=sys.stderr)
            return 1
        meta = json.loads((Path(a.work) / "surfaces.json").read_text())
        assert meta["force_channel"] == ch, meta.get("force_channel")
        tables[ch] = load(a.work)
    s = tables["actuator"]
    amps, freqs = s.amplitudes, s.frequencies
    m_c, m_p, m_tot, m_clamp = _masses()
    w2 = (2 * math.pi * np.asarray(freqs)) ** 2

    def grid(ch, col):
        return np.asarray(tables[ch].grids[col])

    lines = ["# Force channels: S, E, D of the actuator, supports and compensated force over frequency", "",
             f"Reference spring, default mesh and settings; `leafspring sweep --amplitudes {' '.join(AMPLITUDES)} "
             f"--frequencies {' '.join(FREQUENCIES)} --force-channel CHANNEL` for each channel into one folder (the "
             f"FE points are computed once; every point file records all three channels). S in kN/mm, E in J.", "",
             f"Masses (full spring, from the model's lumped masses and the preload deflection shape phi): clamp "
             f"{m_clamp:.2f} kg; clamp-side (kinetic-energy) mass m_c = m_clamp + sum m phi^2 = {m_c:.2f} kg (the "
             f"compensated channel's); momentum mass m_P = m_clamp + sum m phi_y = {m_p:.2f} kg; whole spring "
             f"{m_tot:.2f} kg.", ""]
    for i, A in enumerate(amps):
        lines += [f"## A = {A * 1e3:g} mm", "",
                  "| f [Hz] | " + " | ".join(f"S {c}" for c in CHANNELS) + " | "
                  + " | ".join(f"E {c}" for c in CHANNELS) + " | " + " | ".join(f"D {c}" for c in CHANNELS)
                  + " | steady |",
                  "|" + "---|" * (1 + 3 * len(CHANNELS) + 1)]
        for j, f in enumerate(freqs):
            S = [grid(c, "stiffness_N_per_m")[i, j] / 1e6 for c in CHANNELS]
            E = [grid(c, "loop_energy_J")[i, j] for c in CHANNELS]
            D = [grid(c, "damping_D")[i, j] for c in CHANNELS]
            st = bool(grid("actuator", "steady")[i, j])
            lines.append(f"| {f:g} | " + " | ".join(f"{v:.4f}" for v in S) + " | "
                         + " | ".join(f"{v:.2f}" for v in E) + " | " + " | ".join(f"{v:.4f}" for v in D)
                         + f" | {'yes' if st else 'no'} |")
        lines.append("")
    lines += ["## S(15 Hz) / S(2 Hz) - 1, E(15 Hz) / E(2 Hz) - 1", "",
              "| A [mm] | channel | S change | flat (< 2 %) | E change | D change |", "|---|---|---|---|---|---|"]
    j2, j15 = list(freqs).index(2.0), list(freqs).index(15.0)
    for i, A in enumerate(amps):
        for c in CHANNELS:
            S, E, D = (grid(c, k)[i] for k in ("stiffness_N_per_m", "loop_energy_J", "damping_D"))
            dS = S[j15] / S[j2] - 1
            lines.append(f"| {A * 1e3:g} | {c} | {dS:+.2%} | {'yes' if abs(dS) < FLAT else 'no'} | "
                         f"{E[j15] / E[j2] - 1:+.2%} | {D[j15] / D[j2] - 1:+.2%} |")
    lines += ["", "## The inertia the channels carry", "",
              "Least-squares fit S(f) = S_0 - m (2 pi f)^2 over the frequencies of each row (m > 0: the force loses "
              "stiffness with frequency as an inertia does; m < 0: it gains):", "",
              "| A [mm] | m fit actuator [kg] | m fit supports [kg] | m fit compensated [kg] | m_c [kg] | "
              "m_c - m_P [kg] |", "|---|---|---|---|---|---|"]
    for i, A in enumerate(amps):
        fits = []
        for c in CHANNELS:
            S = grid(c, "stiffness_N_per_m")[i]
            slope, _ = np.polyfit(w2, S, 1)
            fits.append(-slope)
        lines.append(f"| {A * 1e3:g} | {fits[0]:.2f} | {fits[1]:.2f} | {fits[2]:.2f} | {m_c:.2f} | "
                     f"{m_c - m_p:.2f} |")
    lines += ["", "Reading: the actuator's fitted mass is the clamp-side mass m_c if inertia is the whole cause of "
              "its stiffness loss; the compensated channel (actuator - m_c a) then keeps a fitted mass near 0, and "
              "the supports channel (actuator - dP/dt) one near m_c - m_P < 0 (it gains stiffness: the leaves' "
              "momentum is drawn through the tips). What the compensated channel still varies is what is not the "
              "spring's inertia in its preload shape (friction rate effects, the structural damping's share of "
              "E, the ring of the modes near 220 Hz).", ""]
    emit(lines, a.out)
    return 0


if __name__ == "__main__":
    sys.exit(main_())
