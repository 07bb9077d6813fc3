"""leafspring.fem.rig: the rig protocols on the FE model, and their public face.

The package owns the preload and bolting, the static, cyclic and impact tests, the structural damping as the
runs apply it (:mod:`~leafspring.fem.rig.damping`) and the rig tests' figures (:mod:`~leafspring.fem.rig.plots`).
It may import the assembly, the solver, the spring description, the record metrics, :mod:`leafspring.contact`
and leafspring's core; never the surfaces, the ride or the diagnosis, which all run it. Its modules never
import this face, so any of them can be imported alone.

This module gathers the public entry points (static load/unload, preloaded cyclic, impact) and the sweep's
point function.

Each job has its own module; this one gathers their public names (``leafspring.fem.rig.static_test`` and so
on, as the CLI, the sweep, the gap diagnosis and the benchmarks call them):

* :mod:`leafspring.fem.rig.quasistatic` -- the quasi-static driver (dynamic relaxation along a displacement path),
  the preload step, penetration and assembly view;
* :mod:`leafspring.fem.rig.static` -- the static load/unload/reload test, its summary, the quasi-static loop;
* :mod:`leafspring.fem.rig.dynamic_run` -- the start of a dynamic run and the one frame-collecting run loop;
* :mod:`leafspring.fem.rig.cyclic` -- the preloaded cyclic test;
* :mod:`leafspring.fem.rig.impact` -- the hammer-blow test;
* :mod:`leafspring.fem.metrics.decay` -- first-mode and free-decay identification.

:func:`cyclic_point` lives here: the sweep names its point function ``leafspring.fem.rig:cyclic_point`` (pickled
by reference, part of every sweep point's cache key).
"""
from __future__ import annotations

from leafspring.fem.assembly.assemble import SolverSettings
from leafspring.fem.metrics.decay import first_mode_frequency, identify_decay

from .cyclic import SAMPLES_PER_CYCLE, CyclicResult, CyclicRunError, cyclic_test
from .impact import HAMMER_DURATION, HAMMER_PEAK, IMPACT_RECORD, ImpactResult, impact_test
from .quasistatic import PRELOAD_TOL, QuasiStatic, check_preload, preload_to
from .static import STATIC_PEAK, STATIC_RELOAD, STATIC_STEPS, STATIC_UNLOAD, StaticResult, quasi_static_loop, \
    static_summary, static_test

__all__ = ["SolverSettings", "QuasiStatic", "check_preload", "preload_to", "PRELOAD_TOL",
           "StaticResult", "static_test", "static_summary", "quasi_static_loop",
           "STATIC_PEAK", "STATIC_UNLOAD", "STATIC_RELOAD", "STATIC_STEPS",
           "CyclicResult", "CyclicRunError", "cyclic_test", "cyclic_point", "cyclic_chain", "SAMPLES_PER_CYCLE",
           "ImpactResult", "impact_test", "HAMMER_PEAK", "HAMMER_DURATION", "IMPACT_RECORD",
           "identify_decay", "first_mode_frequency"]


def _sweep_spring(spring_toml_text: str, element_size, settings_kw):
    """(spring, solver settings) of a sweep point from its spring text and keywords."""
    from leafspring.fem.spring import loads_spring

    spec = loads_spring(spring_toml_text, source="<sweep spring>")
    kw = dict(settings_kw)
    if element_size is not None:
        kw["element_size"] = element_size
    return spec, SolverSettings(**kw)


def cyclic_point(spring_toml_text: str, amplitude: float, frequency: float, *, element_size: float | None = None,
                 max_cycles: int | None = None, **kw) -> dict:
    """One grid point of a sweep: the cyclic test's summary as a plain dict (picklable entry point).

    ``max_cycles`` None: the limit of ``fem.rig.damping.cycle_limit`` (enough cycles for the start transient to
    ring down at the spring's structural damping and this frequency); the run stops earlier once steady.
    The keywords of :data:`SWEEP_OPTIONS` (``mass_scaling_frequency``, ``mass_scale_max``,
    ``horizontal_mass_scale``, ``horizontal_scaling_frequency``, ``step_bound``, ``rotary_mass_scale``,
    ``transverse_mass_scale``) go to
    :func:`~leafspring.fem.rig.cyclic.cyclic_test` (their defaults there: off, the default largest scale, the element
    bound); the others are :class:`~leafspring.fem.assembly.assemble.SolverSettings` fields.
    """
    return next(cyclic_chain(spring_toml_text, amplitude, [frequency], element_size=element_size,
                             max_cycles=max_cycles, hand_over=False, **kw))[0]


#: The sweep-point keywords that are options of ``cyclic_test``, not solver settings.
SWEEP_OPTIONS = ("mass_scaling_frequency", "mass_scale_max", "horizontal_mass_scale", "horizontal_scaling_frequency",
                 "step_bound", "rotary_mass_scale", "transverse_mass_scale")


def cyclic_chain(spring_toml_text: str, amplitude: float, frequencies, *, start: dict | None = None,
                 element_size: float | None = None, max_cycles: int | None = None, hand_over: bool = True, **kw):
    """Sweep points of one amplitude, one after another, each started from the top of the stroke of the one
    before (continuation; a generator, picklable entry point).

    The first point starts from the preload (or from ``start``, the JSON form of a
    :class:`~leafspring.fem.rig.cyclic.Continuation`, to resume a chain); every point runs
    :func:`~leafspring.fem.rig.cyclic.cyclic_test` with ``hand_over`` and yields ``(summary, end_state, wall time
    [s])``, ``end_state`` the JSON form of the state it hands on (None without ``hand_over``, which only a chain of
    one point, :func:`cyclic_point`, may leave off). Keywords as :func:`cyclic_point`.
    """
    import time

    from .cyclic import Continuation
    from .damping import cycle_limit

    options = {k: kw.pop(k) for k in SWEEP_OPTIONS if k in kw}
    spec, settings = _sweep_spring(spring_toml_text, element_size, kw)
    state = None if start is None else Continuation.from_json(start)
    for f in frequencies:
        t0 = time.perf_counter()
        r = cyclic_test(spec, amplitude, f, max_cycles=cycle_limit(spec, f) if max_cycles is None else max_cycles,
                        settings=settings, start=state, hand_over=hand_over, **options)
        state = r.continuation
        yield r.summary, None if state is None else state.as_json(), time.perf_counter() - t0
