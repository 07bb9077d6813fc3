"""Read CalculiX .dat output of the leafspring decks and compute loop figures.

Force: sum of the clamp nodes' reaction forces (``*NODE PRINT, NSET=NCLAMP, TOTALS=ONLY``, y component)
of the half model, scaled from the element thickness to the spring's width and doubled for the full
spring; sign as in the spring file: force positive pushing the clamp down, displacement positive down.
"""

from __future__ import annotations

import math
import re

import numpy as np

from leafspring.fem.metrics.loops import stuck_stiffness  # noqa: F401 (run.py and users call parse.stuck_stiffness)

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


# ----------------------------------------------------------------------------- full-spring deck
def full_force_displacement(path, width, thickness, t_test0=1.0):
    """Rig test (step 2) of the full-spring deck: (x [m, down positive], F [N, pushing down positive]).

    The .dat times are total times; step 2 starts at ``t_test0`` (the assembly step's period). The first
    point is the assembled free state (x = 0, F = the clamp force left by the assembly, about 0).
    """
    rec = read_dat(path)
    tu, u = rec["U:NREF"]
    tf, rf = rec["RF:NCLAMP"]
    keep = tf > t_test0 + 1e-9
    tf, rf = tf[keep], rf[keep]
    if len(tu) != len(tf) or not np.allclose(tu, tf):
        raise ValueError(f"{path}: displacement and force records do not pair up")
    F0 = -rec["RF:NCLAMPA"][1][-1, 1] * (width / thickness) if "RF:NCLAMPA" in rec else 0.0
    x = -u[:, 1]
    F = -rf[:, 1] * (width / thickness)
    return (np.concatenate([[0.0], tu - t_test0]), np.concatenate([[0.0], x]), np.concatenate([[F0], F]))


def interleaf_forces(path, width, thickness, n_leaves, at_time=None, assembled=True):
    """Total contact force on each interface and side from the clamp reactions of the leaf arms above it.

    The arms of leaves k+1..n on one side form a body loaded only by their clamp-edge reactions and by
    the contacts of interface k (leaf k / leaf k+1) on that side, so the contact force leaf k exerts on
    that body is minus the sum of those reactions. Returns rows (k, side, |F| [N], Fx, Fy [N]) at the end
    of the assembly step (``at_time`` None) or at that total time; side -1 front, +1 rear. The assembly is
    frictionless, so there |F| is the normal force (summed over the contact points of that side).
    """
    rec = read_dat(path)
    rows = []
    for k in range(1, n_leaves):
        for side, nm in ((-1, "F"), (1, "R")):
            Fx = Fy = 0.0
            if at_time is None and not assembled:
                rows.append((k, side, 0.0, 0.0, 0.0))  # no assembly step (concentric leaves): no preload
                continue
            for j in range(k + 1, n_leaves + 1):
                t, v = rec[f"RF:NCL{j}{nm}"]
                i = int(np.argmin(np.abs(t - (1.0 if at_time is None else at_time))))
                Fx -= v[i, 0] * width / thickness
                Fy -= v[i, 1] * width / thickness
            rows.append((k, side, math.hypot(Fx, Fy), Fx, Fy))
    return rows


def support_force(path, width, thickness, t_test0=1.0):
    """Total vertical reaction of the supports (upward positive) per test increment, a check on the clamp force."""
    t, rf = read_dat(path)["RF:NSUP"]
    return rf[t > t_test0 + 1e-9, 1] * (width / thickness)
