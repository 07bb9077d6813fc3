"""Virtual rigs the gap tools drive: the FE model (cached) or the surrogate alone.

Both expose ``record(conditions, friction=None)`` returning a :class:`~leafspring.gap.surrogate.Record`
for a test's manifest conditions (kind, preload, amplitude, frequency). ``friction`` is either
``None`` (the spring's mu), ``{"mu": m}`` or a Stribeck dict ``{"mu_static", "mu_kinetic", "v_stribeck"}``.

FE results are cached on disk, keyed by the model code (``leafspring.model_code.model_key``), the
spring's content hash, the solver settings (``dataclasses.asdict``), the test conditions and the friction
law, and written atomically (``leafspring.io.atomic_write``), so a later campaign of the same spring reuses
them.
"""
from __future__ import annotations

import hashlib
import io as _io
import json
import logging
import os
from dataclasses import asdict, replace
from pathlib import Path

import numpy as np

from .surrogate import Record, Surrogate

log = logging.getLogger(__name__)

__all__ = ["SurrogateRig", "FERig", "default_cache_dir", "make_rig", "fe_available"]

CACHE_VERSION = 1  # bump when the meaning of cached FE records changes
SURROGATE_VERSION = 3  # bump when the surrogate model, its fit, its starting point or the features it is fitted on
# change (3: a spring meshed whole starts from beam theory over its own halves)


def default_cache_dir() -> Path:
    return Path(os.environ.get("LEAFSPRING_CACHE", Path.home() / ".cache" / "leafspring")) / "gap"


def fe_available() -> bool:
    try:
        import leafspring.fem.rig as rig  # noqa: F401

        return all(hasattr(rig, n) for n in ("static_test", "cyclic_test", "impact_test", "SolverSettings"))
    except ImportError:
        return False


def _cond_key(cond: dict) -> dict:
    return {k: (float(v) if isinstance(v, (int, float)) else v) for k, v in sorted(cond.items())
            if k in ("kind", "preload", "amplitude", "frequency")}


class SurrogateRig:
    """The surrogate as the virtual rig (fast; for tests, development and blind benchmarks)."""

    name = "surrogate"

    def __init__(self, spring, surrogate: Surrogate | None = None):
        self.spring = spring
        self.surrogate = surrogate or Surrogate.from_spring(spring)

    def describe(self) -> dict:
        return {"model": "surrogate", "surrogate": asdict(self.surrogate)}

    def record(self, cond: dict, friction: dict | None = None, fixture_mass: float = 0.0) -> Record:
        s = self.surrogate
        if fixture_mass and cond["kind"] == "impact":
            s = replace(s, mass=s.mass + fixture_mass)
        if friction:
            if "mu" in friction:
                s = s.with_friction(friction["mu"])
            else:
                s = replace(s, mu_static=friction["mu_static"], mu_kinetic=friction["mu_kinetic"],
                            v_stribeck=friction["v_stribeck"])
        c = dict(cond)
        if c["kind"] == "static" and not c.get("preload"):
            c["preload"] = self.spring.preload
        return s.run(c)


class FERig:
    """The FE model (``leafspring.fem.rig``) with an on-disk cache of its records."""

    name = "fe"

    def __init__(self, spring, settings=None, cache_dir=None, max_cycles: int = 6):
        from leafspring.fem import rig

        self._rig = rig
        self.spring = spring
        self.settings = settings if settings is not None else rig.SolverSettings()
        self.cache_dir = Path(cache_dir) if cache_dir else default_cache_dir()
        self.max_cycles = max_cycles
        self.hits = 0
        self.misses = 0

    def describe(self) -> dict:
        return {"model": "fe", "settings": self.settings.cache_fields(), "spring_hash": self.spring.content_hash()}

    def _key(self, cond, friction, fixture_mass=0.0):
        from leafspring.model_code import model_key

        payload = {"v": CACHE_VERSION, "model": model_key(), "spring": self.spring.content_hash(),
                   "settings": self.settings.cache_fields(), "test": _cond_key(cond), "friction": friction or None,
                   "max_cycles": self.max_cycles}
        if fixture_mass:
            payload["fixture_mass"] = float(fixture_mass)
        return hashlib.sha256(json.dumps(payload, sort_keys=True, default=str).encode()).hexdigest()[:24]

    def _path(self, cond, friction, fixture_mass=0.0) -> Path:
        return (self.cache_dir / self.spring.content_hash()
                / f"{cond['kind']}-{self._key(cond, friction, fixture_mass)}.npz")

    def missing(self, jobs) -> list:
        """The ``(conditions, friction)`` pairs of ``jobs`` not in the cache yet, without duplicates."""
        todo, seen = [], set()
        for cond, friction in jobs:
            path = self._path(cond, friction)
            if not path.exists() and path not in seen:
                seen.add(path)
                todo.append((cond, friction))
        return todo

    def prefetch(self, jobs, workers: int | None = None, progress=None) -> int:
        """Compute the records of ``jobs`` (``(conditions, friction)`` pairs) that are not cached yet,
        on ``workers`` local processes (default: all cores; :func:`leafspring.executor.run_tasks`, the
        executor of the sweep and the ride study); returns how many were computed. Each record is cached
        atomically as it finishes, so an interrupted prefetch loses none."""
        from leafspring.executor import default_workers, run_tasks

        todo = self.missing(jobs)
        if progress is not None and not progress.total:
            progress.total = len(todo)
        if not todo:
            return 0
        args = (self.spring, self.settings, str(self.cache_dir), self.max_cycles)

        from leafspring.io import note_written

        def finished(job, outcome):
            outcome()
            note_written(self._path(*job))  # written by the worker; named if the command is interrupted
            self.misses += 1
            if progress:
                cond = job[0]
                progress.update(1, f"{cond['kind']} {cond.get('name', '')}")

        run_tasks([(job, _prefetch_one, (*args, *job), None) for job in todo], finished,
                  workers=min(int(workers or default_workers()), len(todo)))
        return len(todo)

    def record(self, cond: dict, friction: dict | None = None, fixture_mass: float = 0.0) -> Record:
        """The FE record of a test (from the cache when there). ``fixture_mass`` [kg]: impact only,
        extra mass on the clamp (``fem.rig.impact_test(fixture_mass=...)``)."""
        from leafspring.io import atomic_write

        fixture_mass = fixture_mass if cond["kind"] == "impact" else 0.0
        path = self._path(cond, friction, fixture_mass)
        if path.exists():
            try:
                with np.load(path, allow_pickle=False) as z:
                    self.hits += 1
                    return Record(str(z["kind"]), z["time"], **{k: z[k] for k in
                                                               ("displacement", "force", "acceleration",
                                                                "hammer_force", "branch") if k in z})
            except (OSError, ValueError, KeyError):
                log.warning("cache file %s unreadable; recomputing", path)
        self.misses += 1
        rec = self._run(cond, friction, fixture_mass)
        buf = _io.BytesIO()
        np.savez(buf, kind=rec.kind, time=rec.time,
                 **{k: getattr(rec, k) for k in ("displacement", "force", "acceleration", "hammer_force", "branch")
                    if getattr(rec, k) is not None})
        with atomic_write(path, "wb") as fh:
            fh.write(buf.getvalue())
        return rec

    def _run(self, cond, friction, fixture_mass=0.0) -> Record:
        rig, spec, settings = self._rig, self.spring, self.settings
        if friction:
            if "mu" in friction:
                spec = spec.with_friction(friction["mu"])
            else:
                settings = replace(settings, mu_static=friction["mu_static"], mu_kinetic=friction["mu_kinetic"],
                                   v_stribeck=friction["v_stribeck"])
        kind = cond["kind"]
        log.info("FE %s %s", kind, _cond_key(cond))
        if kind == "static":
            r = rig.static_test(spec, settings=settings)
            t = getattr(r, "time", None)
            if t is None:  # quasi-static: a pseudo time uniform in path length
                t = np.concatenate([[0.0], np.cumsum(np.abs(np.diff(r.displacement)))])
                t = t / (t[-1] + 1e-300) * 100.0
            t = _strictly_increasing(np.asarray(t, float))
            return Record("static", t, displacement=np.asarray(r.displacement, float),
                          force=np.asarray(r.force, float), branch=np.asarray(r.branch).astype(str))
        if kind == "cyclic":
            r = rig.cyclic_test(spec, cond["amplitude"], cond["frequency"], preload=cond.get("preload"),
                                max_cycles=self.max_cycles, settings=settings)
            return Record("cyclic", _strictly_increasing(np.asarray(r.time, float)),
                          displacement=np.asarray(r.displacement, float), force=np.asarray(r.force, float))
        kw = {"fixture_mass": fixture_mass} if fixture_mass else {}
        r = rig.impact_test(spec, cond["preload"], settings=settings, **kw)
        h = getattr(r, "hammer_force", None)
        return Record("impact", _strictly_increasing(np.asarray(r.time, float)),
                      acceleration=np.asarray(r.acceleration, float),
                      hammer_force=None if h is None else np.asarray(h, float))


def _prefetch_one(spring, settings, cache_dir, max_cycles, cond, friction) -> None:
    """One FE record into the cache (a worker process of :meth:`FERig.prefetch`)."""
    FERig(spring, settings=settings, cache_dir=cache_dir, max_cycles=max_cycles).record(cond, friction)


def _strictly_increasing(t):
    t = np.array(t, float)
    for i in range(1, t.size):
        if t[i] <= t[i - 1]:
            t[i] = np.nextafter(t[i - 1], np.inf)
    return t


def make_rig(spring, model: str = "auto", element_size: float | None = None, cache_dir=None):
    """``model``: 'fe', 'surrogate' or 'auto' (the FE when ``leafspring.fem.rig`` is installed)."""
    if model == "auto":
        model = "fe" if fe_available() else "surrogate"
    if model == "surrogate":
        if spring.needs_full_model and fe_available():
            return SurrogateRig(spring, fe_prior(spring, element_size, cache_dir))
        return SurrogateRig(spring)
    if model != "fe":
        raise ValueError(f"model {model!r}: expected fe, surrogate or auto")
    if not fe_available():
        raise ValueError("model 'fe': leafspring.fem.rig is not available yet; use --model surrogate")
    from leafspring.fem.rig import SolverSettings

    settings = SolverSettings() if element_size is None else SolverSettings(element_size=element_size)
    return FERig(spring, settings=settings, cache_dir=cache_dir)


PRIOR_AMPLITUDES = (0.001, 0.005, 0.010)  # [m] cyclic tests at 2 Hz the FE prior of a whole spring is fitted on


def prior_conditions(spring) -> list[dict]:
    """The tests a whole spring's surrogate is fitted on (:func:`fe_prior`): the static test, loops about the
    preload at :data:`PRIOR_AMPLITUDES` (stick, micro-slip, gross slip) and an impact at the preload."""
    P = spring.preload
    return ([{"name": "static", "kind": "static", "preload": P}]
            + [{"name": f"cyclic_A{a * 1e3:g}_f2", "kind": "cyclic", "preload": P, "amplitude": a, "frequency": 2.0}
               for a in PRIOR_AMPLITUDES]
            + [{"name": "impact", "kind": "impact", "preload": P}])


def fe_prior(spring, element_size: float | None = None, cache_dir=None) -> Surrogate:
    """The surrogate of a spring meshed whole, fitted to that spring's own FE records (:func:`prior_conditions`,
    computed on all cores once and cached like every FE record). The geometric prior of
    :meth:`Surrogate.from_spring` knows the leaves' bending only, not a nip, eyes, shackles or pins (the
    nip-and-shackle spring's secant at the preload is about 1.3 x the reference's on the same leaves)."""
    fe = make_rig(spring, "fe", element_size, cache_dir)
    conds = prior_conditions(spring)
    fe.prefetch([(c, None) for c in conds])
    s, err = fitted_surrogate(fe, conds)
    log.info("surrogate prior of %s from its FE: largest error %.3g", spring.source, max(err.values()))
    return s


def fitted_surrogate(rig, conds: list[dict]):
    """The surrogate for a rig and its error against the rig's records of ``conds``.

    For the surrogate rig it is the rig itself (error 0). For the FE the surrogate is fitted to
    the FE records of ``conds`` (cached next to the FE records, keyed by spring, settings and
    the conditions) and its per-test error is returned: relative RMS force error (static,
    cyclic) and relative natural-frequency error (impact).
    """
    from leafspring.io import write_json

    from .surrogate import fit_surrogate, from_dict, surrogate_error

    from leafspring.model_code import model_key

    if isinstance(rig, SurrogateRig):
        return rig.surrogate, {c["name"]: 0.0 for c in conds}
    key = hashlib.sha256(json.dumps({"v": CACHE_VERSION, "s": SURROGATE_VERSION, "model": model_key(),
                                     "rig": rig.describe(),
                                     "conds": [_cond_key(c) for c in conds]}, sort_keys=True,
                                    default=str).encode()).hexdigest()[:24]
    path = rig.cache_dir / rig.spring.content_hash() / f"surrogate-{key}.json"
    if path.exists():
        try:
            d = json.loads(path.read_text())
            return from_dict(d["surrogate"]), d["error"]
        except (OSError, ValueError, KeyError):
            log.warning("surrogate cache %s unreadable; refitting", path)
    records = [(c, rig.record(c)) for c in conds]
    s = fit_surrogate(Surrogate.from_spring(rig.spring), records)
    err = surrogate_error(s, records)
    write_json(path, {"surrogate": asdict(s), "error": err})
    return s, err
