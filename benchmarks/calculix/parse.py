"""Read CalculiX .dat output of the leafspring decks and compute loop figures.

Force: sum of the clamp nodes' reaction forces (``*NODE PRINT, NSET=NCLAMP, TOTALS=ONLY``, y component)
of the half model, scaled from the element thickness to the spring's width and doubled for the full
spring; sign as in the spring file: force positive pushing the clamp down, displacement positive down.
"""

from __future__ import annotations

import re

import numpy as np

from leafspring.fem.loops import stuck_stiffness  # noqa: F401 (run.py and users call parse.stuck_stiffness)

_HEAD = re.compile(r"^\s*(displacements \(vx,vy,vz\)|total force \(fx,fy,fz\)) for set (\S+) and time\s+(\S+)")


def read_dat(path):
    """Per-increment records of a .dat file: dict set name -> (times, values (n, 3)) for U (NREF) and RF totals."""
    out: dict[str, tuple[list, list]] = {}
    lines = open(path).read().splitlines()
    i = 0
    while i < len(lines):
        m = _HEAD.match(lines[i])
        if m:
            kind, name, t = m.group(1), m.group(2), float(m.group(3))
            j = i + 1
            while j < len(lines) and not lines[j].strip():
                j += 1
            vals = [float(v) for v in lines[j].split()]
            vals = vals[-3:]
            key = ("U:" if kind.startswith("disp") else "RF:") + name
            ts, vs = out.setdefault(key, ([], []))
            ts.append(t)
            vs.append(vals)
            i = j + 1
        else:
            i += 1
    return {k: (np.array(t), np.array(v)) for k, (t, v) in out.items()}


def force_displacement(path, width, thickness):
    """(time, x [m, down positive], F [N, full spring, pushing down positive]) per converged increment."""
    rec = read_dat(path)
    tu, u = rec["U:NREF"]
    tf, rf = rec["RF:NCLAMP"]
    if len(tu) != len(tf) or not np.allclose(tu, tf):
        raise ValueError(f"{path}: displacement and force records do not pair up")
    x = -u[:, 1]
    F = -rf[:, 1] * (width / thickness) * 2.0
    return np.concatenate([[0.0], tu]), np.concatenate([[0.0], x]), np.concatenate([[0.0], F])


def roller_force(path, width, thickness):
    """Roller reaction (full spring, upward positive) per increment, a check on the clamp force."""
    tf, rf = read_dat(path)["RF:NROLL"]
    return rf[:, 1] * (width / thickness) * 2.0
