"""What makes S erratic above 10 Hz (issue 12): half peak-to-peak against first-harmonic stiffness. Not a test; run::

    python benchmarks/loop_ringing.py [--amplitude 0.00673] [--frequencies 12 12.25 12.5 13.75 14 14.25]

For each frequency, the steady cycle of ``cyclic_test`` (default spring, default damping): S = F0/x0 (half
peak-to-peak, the surfaces' S), S1 = |F1|/|X1| (first harmonics), and what is left of the force after its
first 7 harmonics (rms and the frequency where its spectrum peaks). A ring of a higher mode excited by the
friction force's harmonics adds to the force's extremes, so F0 (and with it S and D) jumps between
neighbouring frequencies while S1 stays smooth.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _table import emit  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
N_HARMONICS = 7  # harmonics removed before looking for the ring


def ring(amplitude, frequency):
    from leafspring.fem.rig import cyclic_test
    from leafspring.fem.spring import load_spring

    r = cyclic_test(load_spring(), amplitude, frequency)
    last = r.time >= r.cycle_start[-1] - 1e-12
    t, x, F = r.time[last], r.displacement[last], r.force[last]
    t = t - t[0]
    w = 2 * np.pi * frequency

    def harmonic(y, k):
        return 2 * np.mean((y - y.mean()) * np.exp(-1j * k * w * t))

    S1 = abs(harmonic(F, 1)) / abs(harmonic(x, 1))
    rest = F - F.mean()
    for k in range(1, N_HARMONICS + 1):
        rest = rest - np.real(harmonic(rest, k) * np.exp(1j * k * w * t))
    spec = np.abs(np.fft.rfft(rest * np.hanning(t.size)))
    f_peak = np.fft.rfftfreq(t.size, t[1] - t[0])[int(np.argmax(spec))]
    return r.summary["stiffness_N_per_m"], S1, float(np.std(rest)), float(f_peak), r.summary["steady"]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--amplitude", type=float, default=0.00673, help="amplitude [m] (default 0.00673)")
    ap.add_argument("--frequencies", type=float, nargs="+", default=[12.0, 12.25, 12.5, 13.75, 14.0, 14.25],
                    help="frequencies [Hz]")
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "loop_ringing.md"))
    a = ap.parse_args()
    lines = [f"# Half peak-to-peak S against first-harmonic S1 above 10 Hz (A = {a.amplitude * 1e3:g} mm)", "",
             f"| f [Hz] | S [kN/mm] | S1 [kN/mm] | force beyond {N_HARMONICS} harmonics, rms [N] | its spectral peak [Hz] "
             "| steady |", "|---|---|---|---|---|---|"]
    rows = []
    for f in a.frequencies:
        S, S1, rms, fp, steady = ring(a.amplitude, f)
        rows.append((f, S, S1))
        lines.append(f"| {f:g} | {S / 1e6:.4f} | {S1 / 1e6:.4f} | {rms:.0f} | {fp:.1f} | {steady} |")
    emit(lines + [""], a.out)
    plot(rows, a.amplitude, Path(a.out).with_suffix(".png"))


def plot(rows, amplitude, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    f, S, S1 = (np.array(c) for c in zip(*rows))
    fig, ax = plt.subplots(figsize=(7, 3.8))
    ax.plot(f, S / 1e6, "o-", label="S = F0/x0 (half peak-to-peak, the surfaces' S)")
    ax.plot(f, S1 / 1e6, "s-", label="S1 = |F1|/|X1| (first harmonic)")
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel("stiffness [kN/mm]")
    ax.set_title(f"Cyclic test, A = {amplitude * 1e3:g} mm: S jumps between neighbouring frequencies, S1 does not",
                 fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


if __name__ == "__main__":
    main()
