"""The dynamic part of a rig test: from the relaxed preload state to a time record, in pieces.

Every dynamic test (cyclic, impact) starts from the quasi-static preload state (:func:`preloaded_start`,
:func:`dynamic_start`) and runs the explicit solver in fixed pieces, handing the state to an optional frame
writer between them (:func:`run_in_pieces`, the one frame-collecting loop).
"""
from __future__ import annotations

import os

import numpy as np

from leafspring.fem.solver.explicit import ExplicitSolver, Record, State


#: Preloaded starts made in this process, by (spring content, preload, settings): a sweep or a campaign runs
#: many points of one spring from the same preload, whose dynamic relaxation is a large share of a short point.
#: Each hit hands out a deep copy of the stored (assembly, quasi-static driver) pair, so a run never sees
#: another run's state and its result is bit for bit the result from a fresh preload (tests/test_fem_speed.py).
#: ``LEAFSPRING_PRELOAD_CACHE`` (environment, inherited by sweep workers) sets the entries kept per process, the
#: oldest going first; 0 turns the reuse off (the benchmarks time both ways side by side).
_PRELOADS: dict = {}


def _cache_size(text: str) -> int:
    try:
        return int(text)
    except ValueError:
        raise ValueError(f"environment variable LEAFSPRING_PRELOAD_CACHE={text!r}: give a whole number of preloads "
                         f"to keep per process (e.g. 4; 0 turns the reuse off)") from None


PRELOAD_CACHE_SIZE = _cache_size(os.environ.get("LEAFSPRING_PRELOAD_CACHE", "4"))


def _preload_key(spec, P, settings):
    import json

    return (spec.content_hash(), repr(float(P)), json.dumps(settings.cache_fields(), sort_keys=True, default=repr))


def preloaded_start(spec, preload, settings):
    """Assemble ``spec`` (with ``settings``; None: the defaults), bring it quasi-statically to the preload
    (``preload`` [N]; None: the spring's) and turn that state into the start of a dynamic run.

    Returns (settings, P, asm, qs, d_pre, F_pre, st): the settings used, the preload, the assembly, its
    :class:`~leafspring.fem.rig.quasistatic.QuasiStatic` driver, the preload displacement and force, and the
    dynamic start state (:func:`dynamic_start`). The preload of a (spring, preload, settings) done before in this
    process is reused (:data:`_PRELOADS`): the returned objects are always a deep copy of the stored ones, the
    first caller's too, so that every run in every process starts from arrays of the same layout (a kernel
    compiled for another layout may round differently in the last bits)."""
    import copy

    from leafspring.fem.assembly.assemble import SolverSettings, assemble
    from .quasistatic import QuasiStatic, check_preload, preload_to

    settings = settings or SolverSettings()
    P = spec.preload if preload is None else float(preload)
    check_preload(P)
    key = _preload_key(spec, P, settings) if PRELOAD_CACHE_SIZE > 0 else None
    hit = _PRELOADS.get(key)
    if hit is not None:
        asm, qs, d_pre, F_pre = copy.deepcopy(hit)
    else:
        asm = assemble(spec, settings)
        qs = QuasiStatic(asm)
        d_pre, F_pre, _ = preload_to(qs, P)
        if key is not None:  # the cache keeps the objects just made; the caller gets a copy, as later callers do
            while len(_PRELOADS) >= PRELOAD_CACHE_SIZE:
                _PRELOADS.pop(next(iter(_PRELOADS)))
            _PRELOADS[key] = (asm, qs, d_pre, F_pre)
            asm, qs, d_pre, F_pre = copy.deepcopy(_PRELOADS[key])
    return settings, P, asm, qs, d_pre, F_pre, dynamic_start(qs)


def dynamic_start(qs) -> State:
    """Turn the relaxed preload state of ``qs`` (a :class:`~leafspring.fem.rig.quasistatic.QuasiStatic`) into the
    initial state of a dynamic run (real masses): at rest, at t = 0."""
    st = qs.state
    st.v[:] = 0.0
    # relax() credited the quasi-static path's work (stored + dissipated) to the external work, so the
    # energy balance carries over into the dynamic run
    st.t = 0.0
    return st


def run_in_pieces(solver: ExplicitSolver, st: State, n_steps: int, *, pieces: int, mode: int, drive,
                  sample_every: int, dt: float, frames=None) -> Record:
    """Run ``n_steps`` steps in about ``pieces`` pieces (whole samples each), handing the state to ``frames``
    (callable(t, q), if given) after each; returns one merged :class:`~leafspring.fem.solver.explicit.Record`.

    The pieces do not depend on ``frames``, so a run with a VTK export is bit for bit the run without."""
    piece = max(sample_every, n_steps // pieces // sample_every * sample_every)
    recs = []
    done = 0
    while done < n_steps:
        k = min(piece, n_steps - done)
        rec, _ = solver.run(st, k, mode=mode, drive=drive, sample_every=sample_every, dt=dt)
        recs.append(rec)
        done += k
        if frames is not None:
            frames(st.t, st.q)
    return Record(*(np.concatenate([getattr(r, f) for r in recs])
                    for f in ("time", "group_u", "group_force", "group_acc")),
                  dt=dt, n_steps=done, energy_balance_error=recs[-1].energy_balance_error,
                  support_force=np.concatenate([r.support_force for r in recs]))
