"""leafspring.vehicle.element: the hysteretic spring element of the ride, the one place for it.

The package owns the element (this module: an Iwan (multi-slider, Masing) model of one leaf spring about its
preload, its identification from FE cyclic tests, and its file ``element.toml``), its numba kernels
(:mod:`~leafspring.vehicle.element._kernels`), its ride (:mod:`~leafspring.vehicle.element.ride`), its FMI
co-simulation FMU (:mod:`~leafspring.vehicle.element.fmu`) and ``leafspring element``
(:mod:`~leafspring.vehicle.element.commands`). It may import the FE up to the surfaces (the identification runs
FE cyclic tests through the sweep engine), the wagon side of :mod:`leafspring.vehicle` and leafspring's core;
not the FE coupling of the ride (:mod:`leafspring.vehicle.fe`).

Model (per spring; q the deflection about the preload, F the force about the preload, same sign):

.. code-block:: text

    F(q, q') = k_inf q + sum_j k_j (q - s_j) + c_s q',   |k_j (q - s_j)| <= f_j = k_j d_j,

N Jenkins elements (a spring k_j in series with a Coulomb slider of slip force f_j, slip displacement
d_j = f_j / k_j, slider position s_j) in parallel with the spring k_inf and the damper c_s (the spring's
structural damping). The sliders follow the exact return map (:mod:`leafspring.vehicle.element._kernels`).
Such a model obeys Masing's rules (Iwan, J. Appl. Mech. 33, 1966): from the virgin state the force follows the
backbone ``F_b(q) = k_inf q + sum_j k_j min(|q|, d_j) sgn q``; after a reversal at (q_r, F_r) it follows
F_r + 2 F_b((q - q_r) / 2) until it meets the branch it left, and a minor loop inside a major one closes and
returns to the major loop where it left it. Its stuck stiffness (just after any reversal) is k_inf + sum k_j,
what a friction spring shows for a small reversal inside a larger stroke (issue 21).

A symmetric loop of amplitude A has (c_s at frequency f, omega = 2 pi f)

    F0(A) = F_b(A),   E(A) = sum_{d_j < A} 4 k_j d_j (A - d_j) + pi c_s omega A^2,

both linear in (k_inf, k_j, c_s) for fixed d_j: :func:`fit_element` fits them by non-negative least squares
to the FE cyclic tests' F0 and E (relative residuals, each over its accuracy goal), with the d_j fixed on a
log grid over the amplitudes.

Load-dependent slip limits: the leaves press on each other with forces that grow with the spring's load, so
the slip forces do too. The element scales every slip limit by lambda = max(0, 1 + g k_inf q / P) (P the
preload; k_inf q the load's change, q compression positive; g = 1: friction proportional to the load, as
:mod:`leafspring.gap.surrogate` has it). For a symmetric loop the gain cancels to first order (S and E do not
fix it), so :func:`identify_element` fits g to the shape of the FE's largest loop (:func:`fit_load_gain`; 1.29
for the reference spring, the loop's force then within 0.53 % RMS of its range against 1.5 % with g = 0), and the
NNLS keeps the Masing closed forms with its targets corrected by the ratio of closed form to simulated loop (a
few passes). With g = 0 the FE's S and E over 0.05-20 mm are met as well, and drives the element was not
identified on less well: the FE's minor loops are stiffer at the top of a stroke and softer at its bottom
(``benchmarks/results/element.md``). With g > 0 the model is Masing only approximately; the tests of Masing's
rules use g = 0.

Why the loop family and not a quasi-static backbone: the ride needs F0 and E at every amplitude, and the FE's
cyclic test is the rig measurement S and E are defined on (force low-passed at 100 Hz, 2 Hz, where the
spring's inertia moves S by ~0.3 %); a Masing model fitted to both is checked on both.

File ``element.toml`` (:meth:`SpringElement.write`, :func:`read_element`): ``version = 1``, SI units in the
key names, the spring's content digest (:meth:`leafspring.fem.spring.SpringSpec.content_hash`).
"""
from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

__all__ = ["SpringElement", "ElementFileError", "read_element", "fit_element", "identify_element",
           "fe_loop", "fit_load_gain", "ELEMENT_VERSION", "ID_FREQUENCY", "ID_AMPLITUDES",
           "S_GOAL", "E_GOAL", "LOAD_GAIN"]

ELEMENT_VERSION = 1
ID_FREQUENCY = 2.0                                  # Hz, the identification's cyclic tests
ID_AMPLITUDES = tuple(float(a) for a in np.geomspace(5e-5, 0.02, 12))   # m, 0.05-20 mm log-spaced
S_GOAL = 0.02                                       # relative accuracy goal of S (issue 21)
E_GOAL = 0.10                                       # relative accuracy goal of E
SLIDERS_PER_AMPLITUDE = 2                           # slip displacements per identified amplitude (log grid)
LOOP_SAMPLES = 2000                                 # samples per cycle of the element's own loops
LOAD_GAIN = 1.0         # slip limits proportional to the spring's load (interleaf normal forces ~ spring force):
#                         assumed when no FE loop is at hand to fit it (identify_element)
LOAD_GAIN_PASSES = 3    # NNLS passes correcting the Masing closed forms for the load gain (module docstring)


class ElementFileError(ValueError):
    """An element file is missing, unreadable or invalid; the message names file, key and fix."""


@dataclass(frozen=True, eq=False)
class SpringElement:
    """An Iwan spring element (module docstring), SI units; arrays are read-only.

    elastic_stiffness : k_inf [N/m]; stiffness : k_j (n,) [N/m]; slip : d_j (n,) [m], slip forces k_j d_j at the
    preload; damping : c_s [N s/m]; load_gain : g [-], the slip limits scale with the spring's load,
    lambda = max(0, 1 + g k_inf q / preload) (q compression positive; 0: constant limits, exactly Masing);
    preload [N] (needed when g > 0); info : what it was identified from (spring digest, frequency, errors).
    """

    elastic_stiffness: float
    stiffness: np.ndarray
    slip: np.ndarray
    damping: float = 0.0
    load_gain: float = 0.0
    preload: float = 0.0
    info: dict = field(default_factory=dict)

    def __post_init__(self):
        k = np.array(self.stiffness, dtype=float).ravel()
        d = np.array(self.slip, dtype=float).ravel()
        if k.size != d.size:
            raise ValueError(f"stiffness ({k.size}) and slip ({d.size}) need one value per slider")
        if not (np.all(np.isfinite(k)) and np.all(k >= 0) and np.all(np.isfinite(d)) and np.all(d > 0)):
            raise ValueError("slider stiffnesses must be >= 0 and slip displacements > 0 (finite)")
        if not (math.isfinite(self.elastic_stiffness) and self.elastic_stiffness >= 0):
            raise ValueError(f"elastic stiffness {self.elastic_stiffness!r} N/m must be >= 0")
        if not (math.isfinite(self.damping) and self.damping >= 0):
            raise ValueError(f"damping {self.damping!r} N s/m must be >= 0")
        if not (math.isfinite(self.load_gain) and self.load_gain >= 0):
            raise ValueError(f"load gain {self.load_gain!r} must be >= 0")
        if self.load_gain > 0 and not (math.isfinite(self.preload) and self.preload > 0):
            raise ValueError(f"preload {self.preload!r} N must be > 0 with a load gain")
        for name, a in (("stiffness", k), ("slip", d)):
            a.setflags(write=False)
            object.__setattr__(self, name, a)

    def slip_gain(self, direction: float = 1.0) -> float:
        """gl [1/m] of the kernels: lambda = max(0, 1 + gl q) with q positive in ``direction`` (+1: the rig's
        compression; -1: the ride's extension)."""
        if self.load_gain == 0:
            return 0.0
        return (1.0 if direction >= 0 else -1.0) * self.load_gain * self.elastic_stiffness / self.preload

    # -- closed forms (constant slip limits: load_gain = 0) ------------------------------
    @property
    def stuck_stiffness(self) -> float:
        """k_inf + sum k_j [N/m]: the tangent just after any reversal."""
        return float(self.elastic_stiffness + self.stiffness.sum())

    def backbone(self, q) -> np.ndarray:
        """``F_b(q) = k_inf q + sum_j k_j min(|q|, d_j) sgn q`` [N] (the virgin loading curve), shape of q."""
        q = np.asarray(q, dtype=float)
        a = np.abs(q)[..., None]
        return self.elastic_stiffness * q + np.sign(q) * np.sum(self.stiffness * np.minimum(a, self.slip), axis=-1)

    def loop_energy(self, amplitude, frequency: float = 0.0) -> np.ndarray:
        """E(A) of a symmetric sinusoidal loop [J]: sum 4 k_j d_j (A - d_j)_+ + pi c_s omega A^2."""
        a = np.asarray(amplitude, dtype=float)[..., None]
        e = np.sum(4.0 * self.stiffness * self.slip * np.maximum(a - self.slip, 0.0), axis=-1)
        return e + math.pi * self.damping * 2.0 * math.pi * frequency * np.asarray(amplitude, dtype=float) ** 2

    # -- histories ------------------------------------------------------------------------
    def preloaded(self, direction: float = 1.0):
        """(slider positions, force offset [N]) of the state the preload leaves: reached by loading in the sense
        ``direction`` (+1: q positive, the rig's compression; -1: the ride's extension, compression negative),
        every slider at its slip limit, s_j = -direction d_j, so the sliders carry direction * sum f_j of the
        preload and the force about the preload is F - direction * sum f_j (zero at q = 0). An unloading from
        there is stuck for 2 d_j per slider, a further loading slips at once (Masing: the preload is a point of
        the virgin loading curve)."""
        sgn = 1.0 if direction >= 0 else -1.0
        return -sgn * np.array(self.slip, dtype=float), -sgn * float(np.sum(self.stiffness * self.slip))

    def force_history(self, q, qdot=None, sliders=None, *, preloaded: bool = False, offset: float = 0.0,
                      direction: float = 1.0):
        """Force [N] along a prescribed deflection history q (n,) [m] (qdot [m/s], default 0), the sliders
        committed at every sample from ``sliders`` (default: the virgin state, all zero, or with ``preloaded``
        the rig's preload state of :meth:`preloaded`; updated in place if given), plus ``offset``. Returns
        (force (n,), slider work (n,) [J] dissipated up to each sample). ``direction``: the sense of q in which
        the load grows (+1 compression positive, the rig's)."""
        from ._kernels import element_history

        q = np.ascontiguousarray(q, dtype=float)
        qd = np.zeros_like(q) if qdot is None else np.ascontiguousarray(qdot, dtype=float)
        if preloaded:
            s0, offset = self.preloaded(1.0)
            s = s0 if sliders is None else sliders
            if sliders is not None:
                s[:] = s0
        else:
            s = np.zeros(self.stiffness.size) if sliders is None else sliders
        f, w = np.empty_like(q), np.empty_like(q)
        element_history(q, qd, float(self.elastic_stiffness), np.ascontiguousarray(self.stiffness),
                        np.ascontiguousarray(self.slip), float(self.damping), float(offset),
                        self.slip_gain(direction), s, f, w)
        return f, w

    def cyclic_loop(self, amplitude: float, frequency: float, samples: int = LOOP_SAMPLES):
        """The element's own cyclic test: q = A e(t) sin(2 pi f t) from the preload state, the amplitude rising
        over the first period as in :func:`leafspring.fem.rig.cyclic_test`, then two steady periods.
        Returns (q, F) of the last period (``samples`` points) for :func:`leafspring.fem.metrics.loops.loop_metrics`."""
        w = 2.0 * math.pi * frequency
        t = np.arange(3 * samples) / (samples * frequency)
        T = 1.0 / frequency
        e = np.where(t < T, 0.5 * (1.0 - np.cos(np.pi * t / T)), 1.0)
        de = np.where(t < T, 0.5 * np.pi / T * np.sin(np.pi * t / T), 0.0)
        q = amplitude * e * np.sin(w * t)
        qd = amplitude * (e * w * np.cos(w * t) + de * np.sin(w * t))
        f, _ = self.force_history(q, qd, preloaded=True)
        return q[-samples:], f[-samples:]

    def loop_metrics(self, amplitude: float, frequency: float):
        """:func:`leafspring.fem.metrics.loops.loop_metrics` of :meth:`cyclic_loop`."""
        from leafspring.fem.metrics.loops import loop_metrics

        q, f = self.cyclic_loop(amplitude, frequency)
        return loop_metrics(q, f, frequency)

    # -- file -----------------------------------------------------------------------------
    def to_toml(self) -> str:
        """The ``element.toml`` text (version 1)."""
        def arr(a):
            return "[" + ", ".join(repr(float(v)) for v in a) + "]"

        info = self.info
        lines = [
            "# leafspring hysteretic spring element: an Iwan model of one leaf spring about its preload",
            "# F = k_inf q + sum_j k_j (q - s_j) + c_s q', |k_j (q - s_j)| <= k_j d_j  (leafspring.vehicle.element)",
            "# q: deflection about the preload [m]; F: force of one spring about the preload [N]",
            f"version = {ELEMENT_VERSION}",
            f"elastic_stiffness_N_per_m = {float(self.elastic_stiffness)!r}   # k_inf",
            f"damping_N_s_per_m = {float(self.damping)!r}   # c_s, structural damping",
            f"slip_load_gain = {float(self.load_gain)!r}   # g: slip limits x max(0, 1 + g k_inf q / preload)",
            f"preload_N = {float(self.preload)!r}",
            f"slider_stiffness_N_per_m = {arr(self.stiffness)}   # k_j",
            f"slip_displacement_m = {arr(self.slip)}   # d_j (slip force k_j d_j)",
        ]
        if info:
            lines += ["", "[identification]   # what the element was fitted to (not read by the ride)"]
            for key, v in info.items():
                if isinstance(v, str):
                    lines.append(f"{key} = {_toml_str(v)}")
                elif isinstance(v, (list, tuple, np.ndarray)):
                    lines.append(f"{key} = {arr(v)}")
                else:
                    lines.append(f"{key} = {float(v)!r}")
        return "\n".join(lines) + "\n"

    def write(self, path) -> None:
        """Write :meth:`to_toml` atomically to ``path``."""
        from leafspring.io import atomic_write

        with atomic_write(path) as fh:
            fh.write(self.to_toml())


def _toml_str(s: str) -> str:
    return '"' + s.replace("\\", "\\\\").replace('"', '\\"') + '"'


def read_element(path) -> SpringElement:
    """Read ``element.toml``; :class:`ElementFileError` (one line naming file and key) if it is not valid."""
    p = Path(path)
    try:
        data = tomllib.loads(p.read_text())
    except FileNotFoundError:
        raise ElementFileError(f"{p}: not found; give the element.toml that `leafspring element --out DIR` "
                               f"writes") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ElementFileError(f"{p}: cannot read ({exc})") from None
    except tomllib.TOMLDecodeError as exc:
        raise ElementFileError(f"{p}: not valid TOML ({exc})") from None
    if data.get("version") != ELEMENT_VERSION:
        raise ElementFileError(f"{p}: version = {data.get('version')!r}; this leafspring reads version "
                               f"{ELEMENT_VERSION} (rewrite it with `leafspring element`)")

    def number(key, *, array=False):
        if key not in data:
            raise ElementFileError(f"{p}: missing key {key!r}")
        v = data[key]
        vals = v if array else [v]
        if (array and not isinstance(v, list)) or not all(isinstance(x, (int, float)) and not isinstance(x, bool)
                                                          and math.isfinite(x) for x in vals):
            raise ElementFileError(f"{p}: {key} = {v!r} must be {'a list of finite numbers' if array else 'a finite number'}")
        return np.array(v, dtype=float) if array else float(v)

    k_inf, c = number("elastic_stiffness_N_per_m"), number("damping_N_s_per_m")
    k, d = number("slider_stiffness_N_per_m", array=True), number("slip_displacement_m", array=True)
    g, P = number("slip_load_gain"), number("preload_N")
    if k.size != d.size:
        raise ElementFileError(f"{p}: slider_stiffness_N_per_m has {k.size} values, slip_displacement_m {d.size}; "
                               f"give one of each per slider")
    try:
        return SpringElement(k_inf, k, d, c, g, P, info=dict(data.get("identification", {})))
    except ValueError as exc:
        raise ElementFileError(f"{p}: {exc}") from None


# -------------------------------------------------------------------------------------------------------------
# identification
# -------------------------------------------------------------------------------------------------------------
def fit_element(amplitude, force_amplitude, loop_energy, frequency: float = ID_FREQUENCY, *,
                slip=None, s_goal: float = S_GOAL, e_goal: float = E_GOAL) -> SpringElement:
    """Fit k_inf, k_j, c_s >= 0 to measured loops by NNLS (module docstring).

    amplitude x0, force_amplitude F0, loop_energy E : (m,) of symmetric loops at ``frequency`` [Hz].
    slip : the fixed slip displacements d_j (default: SLIDERS_PER_AMPLITUDE x m log-spaced from x0_min / 3 to
    x0_max). Rows: (F0_model / F0 - 1) / s_goal and (E_model / E - 1) / e_goal (loops with E <= 0 give F0 rows
    only). Sliders with k_j below 1e-6 of the stuck stiffness are dropped.
    """
    from scipy.optimize import nnls

    A = np.asarray(amplitude, dtype=float)
    F0 = np.asarray(force_amplitude, dtype=float)
    E = np.asarray(loop_energy, dtype=float)
    if slip is None:
        slip = np.geomspace(A.min() / 3.0, A.max(), SLIDERS_PER_AMPLITUDE * A.size)
    d = np.asarray(slip, dtype=float)
    w = 2.0 * math.pi * frequency
    rows, rhs = [], []
    for a, f0, e in zip(A, F0, E):
        rows.append(np.concatenate([[a], np.minimum(a, d), [0.0]]) / (f0 * s_goal))
        rhs.append(1.0 / s_goal)
        if e > 0:
            rows.append(np.concatenate([[0.0], 4.0 * d * np.maximum(a - d, 0.0), [math.pi * w * a * a]]) / (e * e_goal))
            rhs.append(1.0 / e_goal)
    M = np.array(rows)
    scale = np.abs(M).max(axis=0)
    scale[scale == 0] = 1.0
    sol, _ = nnls(M / scale, np.array(rhs), maxiter=50 * M.shape[1])
    sol = sol / scale
    keep = sol[1:-1] > 1e-6 * (sol[0] + sol[1:-1].sum())   # sliders below 1e-6 of the stuck stiffness act on nothing
    return SpringElement(float(sol[0]), sol[1:-1][keep], d[keep], float(sol[-1]))


def identify_element(spec, out_dir, *, amplitudes=ID_AMPLITUDES, frequency: float = ID_FREQUENCY, surfaces=None,
                     workers=None, progress=None, spring_source: str = "", load_gain: float | None = None):
    """Identify the element of ``spec`` from FE cyclic tests and return (element, table rows).

    The tests run through :func:`leafspring.fem.surfaces.sweep.run_sweep` at ``frequency`` and ``amplitudes`` into
    ``out_dir/fe`` (resumable: a rerun reuses every finished point), unless ``surfaces`` (a loaded
    :class:`leafspring.fem.surfaces.Surfaces`) is given: then its lowest frequency's row of loops is used. The
    load gain (``load_gain`` None): fitted to the shape of the FE's loop at the largest amplitude (one more
    cyclic test, its last cycle kept in ``out_dir/fe``; :func:`fit_load_gain`), or :data:`LOAD_GAIN` with
    ``surfaces`` (a sweep keeps no loops). The rows compare the FE's S and E with the element's own loops
    (:meth:`SpringElement.loop_metrics`).
    """
    loop = None
    source = "given" if load_gain is not None else "assumed (no FE loop)"
    if surfaces is None:
        from leafspring.fem.surfaces.sweep import run_sweep

        surfaces = run_sweep(spec, amplitudes, [frequency], Path(out_dir) / "fe", workers=workers, progress=progress,
                             plots=False)
        if load_gain is None:
            loop = fe_loop(spec, float(np.max(amplitudes)), frequency, Path(out_dir) / "fe")
    j = int(np.argmin(surfaces.frequencies))
    f_id = float(surfaces.frequencies[j])
    x0, F0, E = (np.asarray(surfaces.grids[c])[:, j] for c in ("measured_amplitude_m", "force_amplitude_N",
                                                                "loop_energy_J"))
    if load_gain is None:
        load_gain = LOAD_GAIN if loop is None else fit_load_gain(x0, F0, E, f_id, float(spec.preload), *loop)
    el = _fit_with_load_gain(x0, F0, E, f_id, float(load_gain), float(spec.preload))
    table = []
    for a, f0, e in zip(x0, F0, E):
        m = el.loop_metrics(a, f_id)
        table.append({"amplitude_m": float(a), "S_fe_N_per_m": float(f0 / a), "S_element_N_per_m": m.stiffness,
                      "S_error": m.stiffness / (f0 / a) - 1, "E_fe_J": float(e), "E_element_J": m.loop_energy,
                      "E_error": m.loop_energy / e - 1 if e > 0 else math.nan})
    info = {"spring_digest": spec.content_hash(), "spring_source": spring_source, "frequency_Hz": f_id,
            "amplitudes_m": x0, "S_error": [r["S_error"] for r in table],
            "E_error": [r["E_error"] for r in table], "preload_N": float(spec.preload),
            "load_gain_from": source if loop is None else f"the FE loop at {1e3 * float(np.max(amplitudes)):g} mm"}
    if loop is not None:
        info["load_gain_loop_rms_error"] = _loop_error(el, *loop)
    el = SpringElement(el.elastic_stiffness, el.stiffness, el.slip, el.damping, el.load_gain, el.preload, info=info)
    return el, table


def fe_loop(spec, amplitude: float, frequency: float, cache_dir):
    """(x, F): the last cycle of the FE cyclic test at ``amplitude`` [m], ``frequency`` [Hz] about the preload
    (x deflection [m], F the force on the rig's 100 Hz channel [N]), cached in ``cache_dir`` by spring digest."""
    from leafspring.fem.metrics.loops import FORCE_CUTOFF, low_pass_periodic
    from leafspring.fem.rig import cyclic_test

    cache = Path(cache_dir) / f"loop_{spec.content_hash()}_A{amplitude:g}m_f{frequency:g}Hz.npz"
    if cache.exists():
        d = np.load(cache)
        return d["x"], d["F"]
    r = cyclic_test(spec, amplitude, frequency, max_cycles=3)
    last = r.time >= r.cycle_start[-1] - 1e-12
    x = r.displacement[last] - r.summary["preload_displacement_m"]
    F = low_pass_periodic(r.force[last], frequency, FORCE_CUTOFF) - r.summary["preload_N"]
    cache.parent.mkdir(parents=True, exist_ok=True)
    tmp = cache.with_name(cache.stem + ".tmp.npz")
    np.savez(tmp, x=x, F=F)
    tmp.replace(cache)
    return x, F


def _loop_error(el, x, F) -> float:
    """RMS of element minus FE force over a steady FE loop (x, F about the preload), / the FE force range: the
    element driven from the preload state by a rise to x[0] and then the loop three times, its last pass."""
    rise = np.linspace(0.0, x[0], 200)
    f, _ = el.force_history(np.concatenate([rise, x, x, x]), preloaded=True)
    return float(np.sqrt(np.mean((f[-x.size:] - F) ** 2)) / np.ptp(F))


def fit_load_gain(x0, F0, E, frequency, preload, x, F, gains=np.linspace(0.0, 3.0, 13)) -> float:
    """The load gain g in [0, 3] whose element (fitted to x0, F0, E with it) follows the FE loop (x, F) best:
    the least :func:`_loop_error` on a grid, refined by a parabola through the best three."""
    errs = np.array([_loop_error(_fit_with_load_gain(x0, F0, E, frequency, float(g), preload), x, F) for g in gains])
    i = int(np.clip(np.argmin(errs), 1, gains.size - 2))
    a, b, c = errs[i - 1:i + 2]
    h = gains[1] - gains[0]
    den = a - 2 * b + c
    g = gains[i] + (0.5 * h * (a - c) / den if den > 0 else 0.0)
    return float(np.clip(g, gains[0], gains[-1]))


def _fit_with_load_gain(x0, F0, E, frequency, load_gain, preload):
    """fit_element, then with the load gain: the NNLS targets corrected by the ratio of the Masing closed forms
    to the element's simulated loops (LOAD_GAIN_PASSES passes; the gain changes S and E only at second order,
    its effect on a symmetric loop cancels to first order)."""
    el = fit_element(x0, F0, E, frequency)
    if load_gain <= 0:
        return el
    F0, E = np.asarray(F0, dtype=float), np.asarray(E, dtype=float)
    for _ in range(LOAD_GAIN_PASSES):
        el = SpringElement(el.elastic_stiffness, el.stiffness, el.slip, el.damping, load_gain, preload)
        sim = [el.loop_metrics(a, frequency) for a in x0]
        fs = np.array([m.force_amplitude for m in sim])
        es = np.array([m.loop_energy for m in sim])
        tF = F0 * el.backbone(x0) / fs
        tE = np.where(es > 0, E * el.loop_energy(x0, frequency) / np.where(es > 0, es, 1.0), E)
        slip = np.geomspace(np.min(x0) / 3.0, np.max(x0), SLIDERS_PER_AMPLITUDE * len(x0))
        el = fit_element(x0, tF, tE, frequency, slip=slip)
    return SpringElement(el.elastic_stiffness, el.stiffness, el.slip, el.damping, load_gain, preload)


_MOVED = {"fe_history": "leafspring.vehicle.fe.history", "low_pass": "leafspring.vehicle.fe.history"}


def __getattr__(name):
    """``fe_history`` and ``low_pass`` moved to :mod:`leafspring.vehicle.fe.history` (the FE coupling); the old
    names work for one release, with a DeprecationWarning."""
    if name in _MOVED:
        import importlib
        import warnings

        warnings.warn(f"leafspring.vehicle.element.{name} moved to {_MOVED[name]}.{name}; the old name goes in the "
                      f"next release", DeprecationWarning, stacklevel=2)
        return getattr(importlib.import_module(_MOVED[name]), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
