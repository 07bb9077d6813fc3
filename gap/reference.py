"""Rig records from an independent quasi-static reference (a continuum model's load path and loops).

A reference solution that is not leafspring's own FE (for the reference spring: the CalculiX 2-D
plane-stress continuum of ``benchmarks/calculix/``) gives force against displacement along a
quasi-static path, without time. These functions turn it into campaign records:

* :func:`static_record` — the static path (load, unload, reload branches) on a pseudo time uniform in
  path length (0..100 s, as ``FERig`` does for the FE's quasi-static path), resampled ``upsample`` x.
* :func:`loop_record` — the last (steady) cycle of quasi-static loops about the preload, given the
  rig's time base x(t) = x_pre + A sin(2 pi f t): the displacement is that sine exactly, the force the
  reference's force interpolated in phase (linear), ``n_cycles`` steady cycles. The reference samples
  a cycle at the phases 2 pi k / n, k = 1..n (n samples per cycle, the cycle's first sample one
  increment after the preload point). Quasi-static: the FE's inertia effect at 2 Hz is < 0.1 %.

Reading is plain CSV (``displacement_m,force_N[,branch|cycle]``); nothing else is assumed.
"""
from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from .surrogate import Record

__all__ = ["read_static_csv", "read_loop_csv", "static_record", "loop_record"]


def read_static_csv(path):
    """(x, F) of a static path CSV (columns displacement_m, force_N, ...)."""
    with open(path) as fh:
        rows = list(csv.DictReader(fh))
    return (np.array([float(r["displacement_m"]) for r in rows]), np.array([float(r["force_N"]) for r in rows]))


def read_loop_csv(path):
    """(x, F) of the last cycle of a loop CSV (columns displacement_m, force_N, cycle)."""
    with open(path) as fh:
        rows = list(csv.DictReader(fh))
    last = max(int(float(r["cycle"])) for r in rows)
    sel = [r for r in rows if int(float(r["cycle"])) == last]
    return np.array([float(r["displacement_m"]) for r in sel]), np.array([float(r["force_N"]) for r in sel])


def static_record(x, F, upsample: int = 4) -> Record:
    """A static record from a quasi-static path: pseudo time uniform in path length over 0..100 s."""
    x, F = np.asarray(x, float), np.asarray(F, float)
    s = np.concatenate([[0.0], np.cumsum(np.abs(np.diff(x)))])
    keep = np.concatenate([[True], np.diff(s) > 0])
    s, x, F = s[keep], x[keep], F[keep]
    t = s / s[-1] * 100.0
    tt = np.linspace(0.0, 100.0, (t.size - 1) * upsample + 1)
    return Record("static", tt, displacement=np.interp(tt, t, x), force=np.interp(tt, t, F))


def loop_record(x, F, amplitude: float, frequency: float = 2.0, n_cycles: int = 4,
                samples_per_cycle: int = 500) -> Record:
    """A cyclic record from one steady quasi-static cycle (see module docstring)."""
    x, F = np.asarray(x, float), np.asarray(F, float)
    n = x.size
    theta = 2 * np.pi * np.arange(1, n + 1) / n
    x_pre = float(np.mean(x - amplitude * np.sin(theta)))  # the sampled sine's centre
    if np.max(np.abs(x - x_pre - amplitude * np.sin(theta))) > 0.02 * amplitude:
        raise ValueError("loop samples are not x_pre + A sin(2 pi k / n), k = 1..n: unknown phase of the samples")
    th = np.concatenate([[0.0], theta])
    Fp = np.concatenate([[F[-1]], F])  # periodic: the cycle ends where it starts
    m = n_cycles * samples_per_cycle
    t = np.arange(m + 1) / (samples_per_cycle * frequency)
    ph = np.mod(2 * np.pi * frequency * t, 2 * np.pi)
    ph[-1] = 2 * np.pi
    return Record("cyclic", t, displacement=x_pre + amplitude * np.sin(2 * np.pi * frequency * t),
                  force=np.interp(ph, th, Fp))


def reference_loops(folder, mu: float) -> dict:
    """{amplitude [m]: path} of the loop CSVs ``loop_mu{mu}_A{A}mm.csv`` in ``folder``."""
    out = {}
    for p in sorted(Path(folder).glob(f"loop_mu{mu:g}_A*mm.csv")):
        try:
            out[float(p.name.split("_A")[1][:-6]) * 1e-3] = p
        except ValueError:
            continue
    return dict(sorted(out.items()))
