"""Stiffness and damping surfaces over an amplitude x frequency grid.

Two halves:

* :func:`run_sweep` runs one cyclic rig test per grid point (locally on several
  processes or on a Dask distributed cluster), writes each finished point
  atomically, resumes a killed sweep without recomputing finished points and
  ends with ``surfaces.csv``, ``surfaces.json`` and plots like the source
  paper's Figs 10-15.
* :func:`load` reads such a sweep back as a frozen :class:`Surfaces` with
  interpolators ``k1(A, f)`` [N/m] and ``c1(A, f)`` [N s/m], the inputs of the
  vehicle model (paper section "Vehicle model": k_1 and c_1 depend on the
  amplitude and frequency of the spring's displacement, taken from Fig. 15).

``surfaces.csv`` has one row per grid point, amplitude-major (all frequencies of
the first amplitude first), with the columns of :data:`CSV_COLUMNS`;
``amplitude_m`` and ``frequency_Hz`` are the *commanded* grid values,
``measured_amplitude_m`` the x0 measured on the loop.
"""
from __future__ import annotations

import csv
import hashlib
import json
import logging
import math
import os
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

log = logging.getLogger(__name__)

__all__ = ["CSV_COLUMNS", "POINT_COLUMNS", "Surfaces", "load", "run_sweep", "plot_surfaces", "point_key",
           "point_filename", "synthetic_point", "SweepError", "DEFAULT_POINT_FUNCTION"]

#: Columns of ``surfaces.csv``, in order (units in the names; see :mod:`leafspring.fem.loops` for definitions).
CSV_COLUMNS = (
    "amplitude_m", "frequency_Hz", "measured_amplitude_m", "force_amplitude_N", "loop_energy_J",
    "stiffness_N_per_m", "damping_D", "loss_factor", "equivalent_viscous_N_s_per_m", "damping_ratio",
    "energy_balance_error", "cycles", "steady", "cycle_scatter",
)
#: Columns a point function returns (its ``amplitude_m`` is the measured x0 -> ``measured_amplitude_m``).
POINT_COLUMNS = CSV_COLUMNS[3:]
_AXIS_UNITS = {"amplitude": "m", "frequency": "Hz"}


class SweepError(RuntimeError):
    """A sweep output is incomplete or inconsistent; the message says which file and point."""


# --------------------------------------------------------------------------------------------
# Reading surfaces back: Surfaces and load()
# --------------------------------------------------------------------------------------------

def _readonly(a) -> np.ndarray:
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class Surfaces:
    """Spring surfaces on a regular amplitude x frequency grid, with bilinear interpolators.

    Attributes
    ----------
    amplitudes : ndarray, shape (n_A,), [m]
        Commanded amplitudes of the grid, increasing.
    frequencies : ndarray, shape (n_f,), [Hz]
        Commanded frequencies of the grid, increasing.
    grids : dict[str, ndarray of shape (n_A, n_f)]
        Every numeric column of ``surfaces.csv`` on the grid (``steady`` as 0/1).
    extrapolate : bool
        Default for the interpolators: False raises ValueError outside the grid, True
        clamps (A, f) to the grid's edge, i.e. holds the edge value constant. Clamping,
        not linear extrapolation, is the chosen rule: a linearly extrapolated stiffness
        or damping can turn negative, which no spring has.
    metadata : dict
        ``surfaces.json`` of the sweep if it was found next to the CSV, else ``{}``.
    source : str
        The CSV read.

    Notes
    -----
    Interpolation is bilinear (scipy ``RegularGridInterpolator``, method "linear") in
    (A [m], f [Hz]); it reproduces the grid values exactly at the nodes.
    """

    amplitudes: np.ndarray
    frequencies: np.ndarray
    grids: dict = field(repr=False)
    extrapolate: bool = False
    metadata: dict = field(default_factory=dict, repr=False)
    source: str = "<memory>"

    # -- interpolation ----------------------------------------------------------------------
    def interpolate(self, name: str, amplitude, frequency, extrapolate: bool | None = None):
        """Bilinear interpolation of column ``name`` at (amplitude [m], frequency [Hz]).

        ``amplitude`` and ``frequency`` broadcast against each other; the result has the
        broadcast shape (a float for two scalars).

        Raises
        ------
        ValueError
            outside the grid (unless ``extrapolate``), naming the value, the axis and the range.
        KeyError
            for an unknown column name.
        """
        if name not in self.grids:
            raise KeyError(f"{self.source}: no column {name!r}; known: {', '.join(self.grids)}")
        extrapolate = self.extrapolate if extrapolate is None else bool(extrapolate)
        A, f = np.broadcast_arrays(np.asarray(amplitude, dtype=float), np.asarray(frequency, dtype=float))
        scalar = A.ndim == 0
        pts = []
        for axis, values, nodes in (("amplitude", A, self.amplitudes), ("frequency", f, self.frequencies)):
            lo, hi = float(nodes[0]), float(nodes[-1])
            if not np.all(np.isfinite(values)):
                bad = values[~np.isfinite(values)].ravel()[0]
                raise ValueError(f"{axis} {bad!r} {_AXIS_UNITS[axis]} is not finite")
            if extrapolate:
                values = np.clip(values, lo, hi)
            else:
                out = (values < lo) | (values > hi)
                if np.any(out):
                    bad = float(values[out].ravel()[0])
                    n = int(np.count_nonzero(out))
                    raise ValueError(
                        f"{axis} {bad!r} {_AXIS_UNITS[axis]} is outside the grid of {self.source}: "
                        f"{axis} range [{lo!r}, {hi!r}] {_AXIS_UNITS[axis]}"
                        + (f" ({n} values outside)" if n > 1 else "")
                        + "; pass extrapolate=True to hold the edge value")
            pts.append(values)
        interp = self._interpolator(name)
        out = interp(np.stack([p.ravel() for p in pts], axis=-1)).reshape(A.shape)
        return float(out) if scalar else out

    def k1(self, amplitude, frequency, extrapolate: bool | None = None):
        """Dynamic stiffness S = F0/x0 [N/m] (paper eq. 2) at (amplitude [m], frequency [Hz])."""
        return self.interpolate("stiffness_N_per_m", amplitude, frequency, extrapolate)

    def c1(self, amplitude, frequency, extrapolate: bool | None = None):
        """Equivalent viscous damping c_eq = E/(pi*omega*x0^2) [N s/m] at (amplitude [m], frequency [Hz])."""
        return self.interpolate("equivalent_viscous_N_s_per_m", amplitude, frequency, extrapolate)

    @property
    def mean_k1(self) -> float:
        """Grid average of S [N/m]: the constant stiffness of a linear vehicle model (paper: "found from averaging")."""
        return float(np.mean(self.grids["stiffness_N_per_m"]))

    @property
    def mean_c1(self) -> float:
        """Grid average of c_eq [N s/m]: the constant damping of a linear vehicle model."""
        return float(np.mean(self.grids["equivalent_viscous_N_s_per_m"]))

    def _interpolator(self, name):
        cache = self.__dict__.setdefault("_interp_cache", {})
        if name not in cache:
            from scipy.interpolate import RegularGridInterpolator

            axes, values = [], self.grids[name]
            for i, nodes in enumerate((self.amplitudes, self.frequencies)):
                if nodes.size == 1:
                    # RegularGridInterpolator needs 2 nodes per axis; a single-node axis is padded
                    # with a copy (constant along it). Only the node itself is inside the grid.
                    nodes = np.array([nodes[0], nodes[0] + 1.0])
                    values = np.concatenate([values, values], axis=i)
                axes.append(nodes)
            cache[name] = RegularGridInterpolator(tuple(axes), values, method="linear", bounds_error=False,
                                                  fill_value=None)
        return cache[name]


def load(path, *, extrapolate: bool = False) -> Surfaces:
    """Read a sweep's surfaces.

    Parameters
    ----------
    path : str or Path
        A sweep output folder (holding ``surfaces.csv``) or the ``surfaces.csv`` itself.
    extrapolate : bool
        Default of the interpolators outside the grid: False raises ValueError, True clamps to
        the grid's edge (see :class:`Surfaces`).

    Returns
    -------
    Surfaces

    Raises
    ------
    FileNotFoundError
        if there is no ``surfaces.csv`` at ``path``.
    ValueError
        if the CSV lacks columns or is not a complete regular grid (names the missing point).
    """
    p = Path(path)
    csv_path = p / "surfaces.csv" if p.is_dir() else p
    if not csv_path.is_file():
        raise FileNotFoundError(f"{csv_path}: no surfaces.csv here (give a sweep output folder or its surfaces.csv)")
    with open(csv_path, newline="") as fh:
        reader = csv.DictReader(fh)
        header = reader.fieldnames or []
        missing = [c for c in ("amplitude_m", "frequency_Hz", "stiffness_N_per_m", "equivalent_viscous_N_s_per_m")
                   if c not in header]
        if missing:
            raise ValueError(f"{csv_path}: columns {missing} missing (found {header}); expected {list(CSV_COLUMNS)}")
        rows = list(reader)
    if not rows:
        raise ValueError(f"{csv_path}: no data rows")

    def num(v):
        s = v.strip().lower()
        if s in ("true", "false"):
            return 1.0 if s == "true" else 0.0
        return float(s) if s not in ("", "none", "null") else math.nan

    cols = {c: np.array([num(r[c]) for r in rows]) for c in header}
    amps = np.unique(cols["amplitude_m"])
    freqs = np.unique(cols["frequency_Hz"])
    ia = np.searchsorted(amps, cols["amplitude_m"])
    jf = np.searchsorted(freqs, cols["frequency_Hz"])
    seen = np.zeros((amps.size, freqs.size), dtype=int)
    np.add.at(seen, (ia, jf), 1)
    if np.any(seen != 1):
        i, j = np.argwhere(seen != 1)[0]
        what = "missing" if seen[i, j] == 0 else f"present {seen[i, j]} times"
        raise ValueError(f"{csv_path}: not a complete regular grid: point amplitude_m={amps[i]!r}, "
                         f"frequency_Hz={freqs[j]!r} is {what}")
    grids = {}
    for c in header:
        g = np.empty((amps.size, freqs.size))
        g[ia, jf] = cols[c]
        grids[c] = _readonly(g)
    meta_path = csv_path.with_name("surfaces.json")
    metadata = {}
    if meta_path.is_file():
        try:
            metadata = json.loads(meta_path.read_text())
        except json.JSONDecodeError as exc:
            log.warning("%s: unreadable (%s); metadata left empty", meta_path, exc)
    return Surfaces(_readonly(amps), _readonly(freqs), grids, bool(extrapolate), metadata, str(csv_path))




# --------------------------------------------------------------------------------------------
# The sweep engine
# --------------------------------------------------------------------------------------------

#: The FE cyclic rig test run at each grid point ("module:function", imported lazily).
DEFAULT_POINT_FUNCTION = "leafspring.fem.rig:cyclic_point"
G = 9.80665  # [m/s^2] standard gravity: m = preload / g in the damping ratio of paper eq. 9
_FORMAT = "leafspring-surfaces/1"  # version tag of surfaces.json and of the point files
_POINT_FORMAT = "leafspring-sweep-point/1"

#: Meaning and source of every surfaces.csv column (copied into surfaces.json).
COLUMN_DOC = {
    "amplitude_m": "commanded displacement amplitude A of x = x_pre + A sin(2 pi f t) [m] (paper eq. 1)",
    "frequency_Hz": "commanded frequency f [Hz] (paper eq. 1)",
    "measured_amplitude_m": "x0 = half peak-to-peak displacement of the steady loop [m]",
    "force_amplitude_N": "F0 = half peak-to-peak force of the steady loop [N]",
    "loop_energy_J": "E = closed-loop integral of F dx, energy dissipated per cycle [J] (Berg 1998)",
    "stiffness_N_per_m": "S = F0/x0 [N/m] (paper eq. 2); k1 of the vehicle model",
    "damping_D": "D = E/(F0 x0) [-] (paper eq. 3, Berg 1998)",
    "loss_factor": "D/pi [-]",
    "equivalent_viscous_N_s_per_m": "c_eq = E/(pi omega x0^2) [N s/m]; c1 of the vehicle model",
    "damping_ratio": "xi = c_eq/(2 sqrt(S m)), m = preload/g [-] (paper eq. 9)",
    "energy_balance_error": "relative energy-balance error of the explicit run [-]",
    "cycles": "cycles run [-]",
    "steady": "cycle-to-cycle change of S and D below 1 % (true) or cycle limit reached (false)",
    "cycle_scatter": "larger relative change of S and D between the last two cycles [-] (fem.loops.cycle_scatter); "
                     "steady when below 0.01",
}
_OPTIONAL_POINT_COLUMNS = {"cycle_scatter"}  # point functions that do not report it give NaN


def _as_spring(spec):
    from leafspring.fem.spring import SpringSpec, load_spring

    if isinstance(spec, SpringSpec):
        return spec
    if spec is None or isinstance(spec, (str, os.PathLike)):
        return load_spring(spec)
    raise TypeError(f"spec must be a SpringSpec, a spring-file path or None (default spring), got {type(spec).__name__}")


def _grid_axis(name, values, unit) -> tuple[float, ...]:
    v = np.atleast_1d(np.asarray(values, dtype=float))
    if v.ndim != 1 or v.size == 0:
        raise ValueError(f"{name}: give at least one value, got shape {v.shape}")
    bad = v[~(np.isfinite(v) & (v > 0))]
    if bad.size:
        raise ValueError(f"{name}: value {float(bad[0])!r} {unit} is not a positive finite number")
    s = np.sort(v)
    dup = s[1:][np.diff(s) == 0]
    if dup.size:
        raise ValueError(f"{name}: value {float(dup[0])!r} {unit} is given twice; grid values must be distinct")
    return tuple(float(x) for x in s)


def _resolve_point_fn(point_fn):
    """(callable, stable 'module:qualname') of a point function or a 'module:name' string."""
    import importlib

    if point_fn is None:
        point_fn = DEFAULT_POINT_FUNCTION
    if isinstance(point_fn, str):
        mod_name, _, attr = point_fn.partition(":")
        if not attr:
            raise ValueError(f"point function {point_fn!r}: give it as 'module:function'")
        try:
            mod = importlib.import_module(mod_name)
        except ImportError as exc:
            raise SweepError(f"point function {point_fn!r} cannot be imported ({exc})") from exc
        try:
            point_fn = getattr(mod, attr)
        except AttributeError:
            raise SweepError(f"point function {point_fn!r}: module {mod_name} has no {attr!r}") from None
    name = f"{getattr(point_fn, '__module__', '?')}:{getattr(point_fn, '__qualname__', '?')}"
    if not callable(point_fn) or "?" in name or "<" in name or name.startswith("__main__:"):
        raise TypeError(f"point function {point_fn!r} must be a function defined at module level of an importable "
                        f"module (it is pickled by reference to worker processes and names the cache key)")
    return point_fn, name


def point_key(spring_text: str, point_function: str, point_kwargs: dict, amplitude: float, frequency: float) -> str:
    """Cache key of one grid point: SHA-256 of the spring text, the point function's name, its keyword
    arguments and the point (JSON, sorted keys). A point file is reused only if its key matches."""
    payload = json.dumps({"spring": spring_text, "point_function": point_function, "point_kwargs": point_kwargs,
                          "amplitude_m": float(amplitude), "frequency_Hz": float(frequency)},
                         sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(payload.encode()).hexdigest()


def point_filename(amplitude: float, frequency: float) -> str:
    """File name of a grid point under ``points/``: the exact (repr) values, e.g. ``A0.0025m_f2.0Hz.json``."""
    return f"A{float(amplitude)!r}m_f{float(frequency)!r}Hz.json"


def _call_point(point_fn, spring_text, amplitude, frequency, point_kwargs):
    """Run one point in a worker: (result dict, wall time [s])."""
    t0 = time.perf_counter()
    result = point_fn(spring_text, amplitude, frequency, **point_kwargs)
    return result, time.perf_counter() - t0


def _normalise_row(result, fn_name, amplitude, frequency) -> dict:
    """The point function's summary dict -> a surfaces.csv row (point columns), plain JSON types."""
    if not isinstance(result, dict):
        raise SweepError(f"{fn_name} returned {type(result).__name__} at A={amplitude!r} m, f={frequency!r} Hz; "
                         f"a summary dict is required")
    need = ["amplitude_m", *[c for c in POINT_COLUMNS if c not in _OPTIONAL_POINT_COLUMNS]]
    missing = [k for k in need if k not in result]
    if missing:
        raise SweepError(f"{fn_name} result at A={amplitude!r} m, f={frequency!r} Hz lacks {missing} "
                         f"(required: {need})")
    row = {"measured_amplitude_m": float(result["amplitude_m"])}
    for c in POINT_COLUMNS:
        v = result.get(c)
        if c == "cycles":
            row[c] = int(v)
        elif c == "steady":
            row[c] = bool(v)
        else:
            row[c] = float(v) if v is not None else math.nan
    return row


def _read_point(path: Path, key: str):
    """The row of a finished point file whose key matches, else None (missing, other key, unreadable)."""
    try:
        data = json.loads(path.read_text())
    except FileNotFoundError:
        return None
    except (OSError, json.JSONDecodeError) as exc:
        log.warning("%s: unreadable point file (%s); recomputing", path, exc)
        return None
    if not isinstance(data, dict) or data.get("key") != key:
        log.info("%s: made with other inputs (key differs); recomputing", path)
        return None
    row = data.get("row")
    if not isinstance(row, dict) or any(c not in row for c in CSV_COLUMNS[2:]):
        log.warning("%s: incomplete point file; recomputing", path)
        return None
    return data


def _fmt(v) -> str:
    """Exact, deterministic CSV text of a value: shortest round-trip repr for floats."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if v is None:
        return "nan"
    return repr(float(v))


def _versions() -> dict:
    import platform
    from importlib.metadata import PackageNotFoundError, version

    out = {"python": platform.python_version()}
    for pkg in ("leafspring", "numpy", "numba", "scipy"):
        try:
            out[pkg] = version(pkg)
        except PackageNotFoundError:
            out[pkg] = None
    return out


def _default_workers() -> int:
    from leafspring.executor import default_workers

    return default_workers()


def run_sweep(spec, amplitudes, frequencies, out_dir, *, point_fn=None, point_kwargs=None, workers=None,
              scheduler=None, progress=None) -> Surfaces:
    """Run the amplitude x frequency grid of cyclic rig tests; resumable; write the surfaces.

    Parameters
    ----------
    spec : SpringSpec, path or None
        The spring (None: the shipped default spring). Its spring-file text
        (:meth:`SpringSpec.to_toml`) is what the point function receives and what is hashed.
    amplitudes : array_like, shape (n_A,), [m]
        Commanded amplitudes A (positive, distinct; sorted here).
    frequencies : array_like, shape (n_f,), [Hz]
        Commanded frequencies f (positive, distinct; sorted here).
    out_dir : path
        Output folder: ``points/`` (one JSON per finished point), ``surfaces.csv``,
        ``surfaces.json`` and the plots of :func:`plot_surfaces`.
    point_fn : callable or "module:function", optional
        ``point_fn(spring_toml_text, amplitude, frequency, **point_kwargs) -> dict`` holding
        :data:`POINT_COLUMNS` and ``amplitude_m`` (the measured x0). Default
        :data:`DEFAULT_POINT_FUNCTION` (the FE rig), imported lazily. It must be a module-level
        function of an importable module (worker processes import it by name).
    point_kwargs : dict, optional
        Keyword arguments of every point (solver settings, e.g. ``element_size``,
        ``max_cycles``); JSON-serialisable, part of the cache key.
    workers : int, optional
        Local worker processes (default: all cores available to this process); 1 runs the points
        in this process. Local workers are fresh processes that die with this one
        (:mod:`leafspring.parallel`; numba and fork do not mix).
    scheduler : str or distributed.Client, optional
        Address of a Dask distributed scheduler (or a connected Client) to run the points on
        instead; exclusive with ``workers``. The point files are written by this process, so the
        workers need not share its file system.
    progress : callable(done, total), optional
        Called once at the start (``done`` = points reused) and after every finished point.

    Returns
    -------
    Surfaces
        :func:`load` of the written ``surfaces.csv``; ``metadata["run"]`` counts the points
        computed and reused and holds the wall time.

    Raises
    ------
    SweepError
        if points failed (the others are kept; a rerun computes only the failed ones), or the
        point function is unavailable or returns an incomplete summary.
    ValueError, TypeError
        for bad grids, arguments or point functions.

    Notes
    -----
    Resuming: each finished point is written atomically to ``points/<point_filename>`` holding
    its :func:`point_key`. A rerun reuses every point file whose key matches and recomputes the
    rest (missing, or made with another spring, point function, point kwargs or point), so a
    killed sweep rerun with the same arguments ends with the same ``surfaces.csv`` byte for byte,
    and results of different inputs are never mixed. ``surfaces.csv`` is always built from the
    point files read back, whichever executor computed them; floats are written as their
    shortest round-trip repr, so local and Dask runs give identical files.
    """
    t_start = time.perf_counter()
    spring = _as_spring(spec)
    amps = _grid_axis("amplitudes", amplitudes, "m")
    freqs = _grid_axis("frequencies", frequencies, "Hz")
    if workers is not None and scheduler is not None:
        raise ValueError("give either workers (local processes) or scheduler (Dask cluster), not both")
    if workers is not None and (int(workers) != workers or workers < 1):
        raise ValueError(f"workers {workers!r} must be a positive integer")
    kwargs = dict(point_kwargs or {})
    try:
        json.dumps(kwargs, sort_keys=True, allow_nan=False)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"point_kwargs must be JSON-serialisable with finite numbers (they key the cache): {exc}") \
            from None
    fn, fn_name = _resolve_point_fn(point_fn)
    text = spring.to_toml()
    out = Path(out_dir)
    points_dir = out / "points"
    points_dir.mkdir(parents=True, exist_ok=True)

    grid = [(a, f, point_key(text, fn_name, kwargs, a, f), points_dir / point_filename(a, f))
            for a in amps for f in freqs]
    total = len(grid)
    todo = [g for g in grid if _read_point(g[3], g[2]) is None]
    reused = total - len(todo)
    log.info("sweep %s: %d points, %d reused from %s, %d to compute", fn_name, total, reused, points_dir, len(todo))
    done = reused
    if progress is not None:
        progress(done, total)

    failures = []

    def finished(gp, outcome):
        nonlocal done
        a, f, key, path = gp
        try:
            result, elapsed = outcome()
            row = _normalise_row(result, fn_name, a, f)
        except Exception as exc:  # one failed point must not lose the others
            log.error("point A=%r m, f=%r Hz failed: %s: %s", a, f, type(exc).__name__, exc)
            failures.append((a, f, exc))
            return
        extra = {k: v for k, v in result.items() if k not in row and k != "amplitude_m"
                 and isinstance(v, (int, float, str, bool))}
        from leafspring.io import write_json

        write_json(path, {"format": _POINT_FORMAT, "key": key, "point_function": fn_name, "amplitude_m": a,
                          "frequency_Hz": f, "row": row, "extra": extra, "elapsed_s": elapsed})
        done += 1
        log.debug("point A=%r m, f=%r Hz done in %.2f s", a, f, elapsed)
        if progress is not None:
            progress(done, total)

    if todo:
        if scheduler is not None:
            executor = _run_dask(todo, fn, text, kwargs, scheduler, finished)
        else:
            executor = _run_local(todo, fn, text, kwargs, workers or _default_workers(), finished)
    else:
        executor = "nothing computed (all points reused)"
    if failures:
        a, f, exc = failures[0]
        raise SweepError(f"{len(failures)} of {total} points failed (first: A={a!r} m, f={f!r} Hz: "
                         f"{type(exc).__name__}: {exc}); the {done} finished points are kept in {points_dir}, "
                         f"a rerun computes only the missing ones") from exc

    rows, elapsed = [], []
    for a, f, key, path in grid:
        data = _read_point(path, key)
        if data is None:  # only if someone removed or rewrote a point file meanwhile
            raise SweepError(f"{path}: point file vanished or changed during the sweep; rerun it")
        rows.append({"amplitude_m": a, "frequency_Hz": f, **data["row"]})
        elapsed.append(float(data.get("elapsed_s", math.nan)))
    from leafspring.io import atomic_write, write_json

    with atomic_write(out / "surfaces.csv") as fh:
        fh.write(",".join(CSV_COLUMNS) + "\n")
        for r in rows:
            fh.write(",".join(_fmt(r[c]) for c in CSV_COLUMNS) + "\n")
    S = np.array([r["stiffness_N_per_m"] for r in rows])
    C = np.array([r["equivalent_viscous_N_s_per_m"] for r in rows])
    unsteady = [{"amplitude_m": r["amplitude_m"], "frequency_Hz": r["frequency_Hz"], "cycles": r["cycles"],
                 "cycle_scatter": r["cycle_scatter"]} for r in rows if not r["steady"]]
    if unsteady:
        log.warning("%d of %d points not steady within their cycle limit (A [mm], f [Hz]: last cycle-to-cycle "
                    "change of S or D): %s", len(unsteady), total,
                    "; ".join(f"{u['amplitude_m'] * 1e3:g}, {u['frequency_Hz']:g}: {u['cycle_scatter']:.1%}"
                              for u in unsteady))
    meta = {
        "format": _FORMAT,
        "spring": {"source": spring.source, "content_hash": spring.content_hash(), "toml": text},
        "grid": {"amplitudes_m": list(amps), "frequencies_Hz": list(freqs),
                 "order": "amplitude-major: all frequencies of the first amplitude first"},
        "point_function": fn_name,
        "point_kwargs": kwargs,
        "versions": _versions(),
        "columns": COLUMN_DOC,
        "summary": {"mean_k1_N_per_m": float(np.mean(S)), "mean_c1_N_s_per_m": float(np.mean(C)),
                    "steady_points": int(sum(r["steady"] for r in rows)), "points": total,
                    "unsteady_points": unsteady},
        # Everything under "run" describes this invocation, not the results: it differs between
        # an interrupted-and-resumed and an uninterrupted sweep, and between executors.
        "run": {"finished_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
                "wall_time_s": time.perf_counter() - t_start, "computed": len(todo), "reused": reused,
                "executor": executor, "median_point_wall_time_s": float(np.nanmedian(elapsed))
                if np.any(np.isfinite(elapsed)) else None},
    }
    write_json(out / "surfaces.json", meta)
    surf = load(out)
    plot_surfaces(surf, out)
    return surf


def _point_tasks(todo, fn, text, kwargs):
    # the content key makes the Dask task key: identical points are computed once on a shared cluster
    return [(gp, _call_point, (fn, text, gp[0], gp[1], kwargs), f"leafspring-point-{gp[2]}") for gp in todo]


def _run_local(todo, fn, text, kwargs, workers, finished) -> str:
    """Run ``todo`` on ``workers`` local processes (in this process for 1); ``finished`` per point."""
    from leafspring.executor import run_tasks

    return run_tasks(_point_tasks(todo, fn, text, kwargs), finished, workers=workers)


def _run_dask(todo, fn, text, kwargs, scheduler, finished) -> str:
    """Run ``todo`` on a Dask distributed cluster; ``finished`` per point as results arrive."""
    from leafspring.executor import ClusterUnavailable, run_tasks

    try:
        return run_tasks(_point_tasks(todo, fn, text, kwargs), finished, scheduler=scheduler)
    except ClusterUnavailable as exc:
        raise SweepError(str(exc)) from exc


# --------------------------------------------------------------------------------------------
# Plots like the source paper's Figs 10-15
# --------------------------------------------------------------------------------------------

def plot_surfaces(surf: Surfaces, out_dir) -> list[Path]:
    """Plot S and D against f (one curve per A; paper Figs 10-11), against A (one curve per f;
    Figs 13-14) and as 3-D surfaces over (A, f) (Fig. 15). Non-steady points are marked x with their
    ``cycle_scatter`` (last cycle-to-cycle change of S or D).

    Writes ``S_D_vs_frequency.png``, ``S_D_vs_amplitude.png`` and, if both axes have at least
    two values, ``S_D_surfaces_3d.png`` into ``out_dir``; returns their paths.
    """
    from matplotlib import colormaps
    from matplotlib.figure import Figure

    from leafspring.io import save_figure

    out = Path(out_dir)
    A_mm = surf.amplitudes * 1e3
    f = surf.frequencies
    S = surf.grids["stiffness_N_per_m"] * 1e-6  # N/m -> kN/mm
    D = surf.grids["damping_D"]
    unsteady = surf.grids.get("steady", np.ones_like(S)) < 0.5
    labels = {"S": "dynamic stiffness S = F0/x0 [kN/mm]", "D": "damping D = E/(F0 x0) [-]"}
    written = []

    def family(x, curves, curve_values, curve_label, xlabel, name, title):
        fig = Figure(figsize=(11, 4.2))
        axes = fig.subplots(1, 2)
        cmap = colormaps["viridis"]
        n = len(curve_values)
        for ax, (key, Z) in zip(axes, (("S", curves[0]), ("D", curves[1]))):
            for i, v in enumerate(curve_values):
                color = cmap(i / max(n - 1, 1))
                ax.plot(x, Z[i], "o-", ms=3.5, color=color, label=curve_label(v))
                bad = unsteady_of[i]
                if np.any(bad):
                    ax.plot(x[bad], Z[i][bad], "x", color="k", ms=7)
                    for xb, zb, sc in zip(x[bad], Z[i][bad], scatter_of[i][bad]):
                        if np.isfinite(sc):
                            ax.annotate(f"{sc:.0%}", (xb, zb), textcoords="offset points", xytext=(3, 3), fontsize=6)
            ax.set_xlabel(xlabel)
            ax.set_ylabel(labels[key])
            ax.grid(True, alpha=0.3)
        axes[1].legend(fontsize=7, ncol=2 if n > 8 else 1)
        fig.suptitle(title + ("   (x: not steady within the cycle limit, with its last cycle-to-cycle change)"
                              if np.any(unsteady) else ""))
        path = out / name
        save_figure(fig, path)
        written.append(path)

    scatter = surf.grids.get("cycle_scatter", np.full_like(S, np.nan))
    unsteady_of, scatter_of = unsteady, scatter
    family(f, (S, D), A_mm, lambda v: f"A = {v:g} mm", "frequency f [Hz]", "S_D_vs_frequency.png",
           "S and D against frequency, one curve per amplitude (cf. paper Figs 10-11)")
    unsteady_of, scatter_of = unsteady.T, scatter.T
    family(A_mm, (S.T, D.T), f, lambda v: f"f = {v:g} Hz", "amplitude A [mm]", "S_D_vs_amplitude.png",
           "S and D against amplitude, one curve per frequency (cf. paper Figs 13-14)")

    if A_mm.size >= 2 and f.size >= 2:
        import mpl_toolkits.mplot3d  # noqa: F401  (registers the 3d projection)

        fig = Figure(figsize=(12, 5))
        AA, FF = np.meshgrid(A_mm, f, indexing="ij")
        for k, (key, Z, tag) in enumerate((("S", S, "(a)"), ("D", D, "(b)"))):
            ax = fig.add_subplot(1, 2, k + 1, projection="3d")
            ax.plot_surface(AA, FF, Z, cmap="viridis", edgecolor="k", linewidth=0.3, alpha=0.9)
            ax.set_xlabel("A [mm]")
            ax.set_ylabel("f [Hz]")
            ax.set_zlabel(labels[key].split(" = ")[0] + (" [kN/mm]" if key == "S" else " [-]"))
            ax.set_title(f"{tag} {labels[key]}", fontsize=9)
        fig.suptitle("Dynamic stiffness and damping over amplitude and frequency (cf. paper Fig. 15)")
        path = out / "S_D_surfaces_3d.png"
        save_figure(fig, path)
        written.append(path)
    else:
        log.info("3-D surface plot skipped: needs >= 2 amplitudes and >= 2 frequencies")
    return written


# --------------------------------------------------------------------------------------------
# A synthetic point function: tests, dry runs of the machinery, a stand-in until the FE rig runs
# --------------------------------------------------------------------------------------------

SYNTHETIC_STIFFNESS = 2.5e6  # [N/m] about the reference spring's stiffness (its file: ~2.5 kN/mm)
SYNTHETIC_HARDENING = 8.0  # [1/m] relative stiffness rise per metre of amplitude: S grows with A, as leaves close
SYNTHETIC_FRICTION_ARM = 0.05  # [-] slip force = friction * preload * this: interleaf friction as a Coulomb element
SYNTHETIC_VISCOUS = 1.5e3  # [N s/m] a small dashpot, so D rises with f
SYNTHETIC_SAMPLES = 800  # samples per cycle of the synthetic loop (divisible by 4: reversals are sampled)


def synthetic_point(spring_toml_text: str, amplitude: float, frequency: float, *, delay_s: float = 0.0,
                    stiffness: float = SYNTHETIC_STIFFNESS, viscous: float = SYNTHETIC_VISCOUS,
                    element_size=None, max_cycles=None) -> dict:
    """A cheap analytic stand-in for the FE cyclic point, same signature and summary keys.

    The loop of a spring k (1 + SYNTHETIC_HARDENING A) in parallel with a rigid-plastic Coulomb
    element of slip force F_f = friction * preload * SYNTHETIC_FRICTION_ARM (friction and preload
    read from the spring text) and a dashpot ``viscous``, driven by x = A sin(2 pi f t), measured
    with :func:`leafspring.fem.loops.loop_metrics` (m = preload/g). Deterministic; not physics of
    a leaf spring, only of the shape of its loop. ``delay_s`` sleeps (to test killed sweeps);
    ``element_size`` and ``max_cycles`` are accepted and ignored.
    """
    from leafspring.fem.loops import loop_metrics
    from leafspring.fem.spring import loads_spring

    spring = loads_spring(spring_toml_text, source="<sweep spring>")
    if delay_s:
        time.sleep(float(delay_s))
    n = SYNTHETIC_SAMPLES
    w = 2.0 * math.pi * frequency
    phase = 2.0 * math.pi * (np.arange(n) / n)
    x = amplitude * np.sin(phase)
    v = amplitude * w * np.cos(phase)
    k = stiffness * (1.0 + SYNTHETIC_HARDENING * amplitude)
    slip = spring.friction * spring.preload * SYNTHETIC_FRICTION_ARM
    # steady rigid-plastic friction force opposes the velocity; at the reversals (v = 0) it takes
    # the value just after the reversal, so the samples trace the parallelogram's vertical edges
    direction = np.sign(np.round(v / (amplitude * w), 12))
    direction[direction == 0] = -np.sign(x[direction == 0])
    F = k * x + slip * direction + viscous * v
    m = loop_metrics(x, F, frequency, mass=spring.preload / G)
    return {**m.as_dict(), "energy_balance_error": 0.0, "cycles": 2, "steady": True, "cycle_scatter": 0.0}
