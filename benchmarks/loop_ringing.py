"""What makes S erratic above 10 Hz: unfiltered and filtered half peak-to-peak against the first harmonic.

Issue 12. Not a test; run::

    python benchmarks/loop_ringing.py [--amplitude 0.00673] [--frequencies 12 12.25 12.5 13.75 14 14.25]

For each frequency, the steady cycle of ``cyclic_test`` (default spring, default damping): S = F0/x0 (half
peak-to-peak of the force low-passed at ``fem.metrics.loops.FORCE_CUTOFF``, the surfaces' S), S unfiltered (the
former rule), S1 = |F1|/|X1| (first harmonics), and what is left of the force after its first 7 harmonics
(rms and the frequency where its spectrum peaks). A ring of a higher mode excited by the friction force's
harmonics adds to the unfiltered force's extremes, so the unfiltered F0 (and with it S and D) jumps between
neighbouring frequencies while S1 and the filtered S stay smooth.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

#: what this script keeps under benchmarks/results/ (file names, * for a run's tag; the user guide's benchmark
#: list is written from this)
RESULTS = ("loop_ringing*.md", "loop_ringing*.png")

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _table import emit  # noqa: E402
from damping import first_harmonic_stiffness  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
N_HARMONICS = 7  # harmonics removed before looking for the ring


def ring(amplitude, frequency):
    """:func:`ring_of` the cyclic test of the default spring at ``amplitude`` [m], ``frequency`` [Hz]."""
    from leafspring.fem.rig import cyclic_test
    from leafspring.fem.spring import load_spring

    return ring_of(cyclic_test(load_spring(), amplitude, frequency), frequency)


def ring_of(r, frequency):
    """(S, S unfiltered, S1 [N/m], D [-], rms [N] and spectral peak [Hz] of the force beyond N_HARMONICS
    harmonics, steady) of the last cycle of a cyclic test ``r``."""
    last = r.time >= r.cycle_start[-1] - 1e-12
    t, F = r.time[last], r.force[last]
    t = t - t[0]
    w = 2 * np.pi * frequency

    def harmonic(y, k):
        return 2 * np.mean((y - y.mean()) * np.exp(-1j * k * w * t))

    S1 = first_harmonic_stiffness(r, frequency)
    rest = F - F.mean()
    for k in range(1, N_HARMONICS + 1):
        rest = rest - np.real(harmonic(rest, k) * np.exp(1j * k * w * t))
    spec = np.abs(np.fft.rfft(rest * np.hanning(t.size)))
    f_peak = np.fft.rfftfreq(t.size, t[1] - t[0])[int(np.argmax(spec))]
    s = r.summary
    return (s["stiffness_N_per_m"], s["stiffness_unfiltered_N_per_m"], S1, s["damping_D"], float(np.std(rest)),
            float(f_peak), s["steady"])


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--amplitude", type=float, default=0.00673, help="amplitude [m] (default 0.00673)")
    ap.add_argument("--frequencies", type=float, nargs="+", default=[12.0, 12.25, 12.5, 13.75, 14.0, 14.25],
                    help="frequencies [Hz]")
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "loop_ringing.md"))
    ap.add_argument("--shape", type=float, default=None, metavar="F",
                    help="also the operating deflection shape of the ring at drive frequency F [Hz] "
                         "(-> <out>_shape.png)")
    a = ap.parse_args()
    lines = [f"# Filtered and unfiltered half peak-to-peak S against first-harmonic S1 (A = {a.amplitude * 1e3:g} mm)",
             "", "S: force low-passed at 100 Hz (the surfaces' S); S unfiltered: the former rule.", "",
             f"| f [Hz] | S [kN/mm] | S unfiltered [kN/mm] | S1 [kN/mm] | D | force beyond {N_HARMONICS} harmonics, "
             "rms [N] | its spectral peak [Hz] | steady |", "|---|---|---|---|---|---|---|---|"]
    rows = []
    for f in a.frequencies:
        S, S_raw, S1, D, rms, fp, steady = ring(a.amplitude, f)
        rows.append((f, S, S_raw, S1, D))
        lines.append(f"| {f:g} | {S / 1e6:.4f} | {S_raw / 1e6:.4f} | {S1 / 1e6:.4f} | {D:.4f} | {rms:.0f} | "
                     f"{fp:.1f} | {steady} |")
    f, S, S_raw, S1, _ = (np.array(c) for c in zip(*rows))
    if len(f) > 1:
        lines += ["", f"Largest step between neighbouring frequencies: S {np.max(np.abs(np.diff(S) / S[:-1])):.1%}, "
                      f"S unfiltered {np.max(np.abs(np.diff(S_raw) / S_raw[:-1])):.1%}, "
                      f"S1 {np.max(np.abs(np.diff(S1) / S1[:-1])):.1%}."]
    if a.shape is not None:
        fk, k, dist = ring_shape(a.amplitude, a.shape, Path(a.out).with_name(Path(a.out).stem + "_shape.png"))
        lines += ["", f"Operating deflection shape of the ring at f = {a.shape:g} Hz: harmonic {k} ({fk:g} Hz) of the "
                      f"nodes' vertical motion; share of its amplitude by leaf (rms over the leaf's nodes): "
                      + ", ".join(f"leaf {i + 1} {v:.0%}" for i, v in enumerate(dist))
                      + f" (`{Path(a.out).stem}_shape.png`)."]
    emit(lines + [""], a.out)
    plot(rows, a.amplitude, Path(a.out).with_suffix(".png"))


def ring_shape(amplitude, frequency, path):
    """Operating deflection shape of the ring: the nodes' uy at the harmonic of ``frequency`` nearest to the peak
    of the clamp force's residual spectrum (frames ~50 per cycle over the cycles after the run-in)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from leafspring.fem.assembly.assemble import assemble
    from leafspring.fem.rig import cyclic_test
    from leafspring.fem.spring import load_spring

    spec = load_spring()
    frames = []
    r = cyclic_test(spec, amplitude, frequency, frames=lambda t, q: frames.append((t, q[1::3].copy())))
    f_peak = ring_of(r, frequency)[5]
    k = max(2, int(round(f_peak / frequency)))
    t0, t1 = r.cycle_start[1], r.cycle_start[-1]  # whole cycles after the run-in: the harmonic is exact there
    sel = [(t, u) for t, u in frames if t0 - 1e-12 <= t < t1 - 1e-12]
    t = np.array([x[0] for x in sel])
    U = np.array([x[1] for x in sel])
    U = U - U.mean(axis=0)
    shape = 2 * np.mean(U * np.exp(-2j * np.pi * k * frequency * t)[:, None], axis=0)
    ref = shape[np.argmax(np.abs(shape))]
    shape = np.real(shape * np.conj(ref) / abs(ref))  # real, signed, largest = positive
    mesh = assemble(spec).mesh
    fig, ax = plt.subplots(figsize=(7, 3.4))
    dist = []
    for i, nodes in enumerate(mesh.leaf_nodes):
        ax.plot(mesh.X0[nodes, 0], shape[nodes] * 1e6, "o-", ms=2, label=f"leaf {i + 1}")
        dist.append(float(np.sqrt(np.mean(shape[nodes] ** 2))))
    dist = np.array(dist) / np.sum(dist)
    ax.set_xlabel("x from the centre [m] (half spring; clamp edge at the left)")
    ax.set_ylabel("uy amplitude [um]")
    ax.set_title(f"Ring of the clamp force at {k * frequency:g} Hz (harmonic {k} of {frequency:g} Hz, "
                 f"A = {amplitude * 1e3:g} mm): operating deflection shape", fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return k * frequency, k, dist


def plot(rows, amplitude, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    f, S, S_raw, S1, D = (np.array(c) for c in zip(*rows))
    fig, (ax, axd) = plt.subplots(2, 1, figsize=(7, 5.6), sharex=True, gridspec_kw={"height_ratios": [2, 1]})
    ax.plot(f, S_raw / 1e6, "^-", label="S unfiltered (the former rule)")
    ax.plot(f, S / 1e6, "o-", label="S = F0/x0, force low-passed at 100 Hz (the surfaces' S)")
    ax.plot(f, S1 / 1e6, "s-", label="S1 = |F1|/|X1| (first harmonic)")
    axd.plot(f, D, "o-", color="C1", label="D = E/(F0 x0) (filtered force, the surfaces' D)")
    axd.set_xlabel("frequency [Hz]")
    axd.set_ylabel("D [-]")
    axd.grid(alpha=0.3)
    axd.legend(fontsize=8)
    ax.set_ylabel("stiffness [kN/mm]")
    ax.set_title(f"Cyclic test, A = {amplitude * 1e3:g} mm: the unfiltered S jumps between neighbouring frequencies",
                 fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


if __name__ == "__main__":
    main()
