"""The sweep engine: one cyclic rig test per point of an amplitude x frequency grid, resumable.

:func:`run_sweep` runs the points (in this process, on local worker processes or on a Dask
cluster, all through :func:`leafspring.executor.run_tasks`), writes each finished point
atomically to ``points/`` keyed by its inputs (:func:`point_key`), resumes a killed sweep without
recomputing finished points and ends with ``surfaces.csv`` and ``surfaces.json`` (the format of
:mod:`leafspring.fem.surfaces`, read back with :func:`leafspring.fem.surfaces.load`) and, if asked,
the plots of :func:`leafspring.fem.surfaces.plots.plot_surfaces`.
"""
from __future__ import annotations

import hashlib
import json
import logging
import math
import os
import time
from pathlib import Path

import numpy as np

from . import COLUMN_DOC, CSV_COLUMNS, POINT_COLUMNS, Surfaces, SweepError, load

log = logging.getLogger(__name__)

__all__ = ["run_sweep", "point_key", "point_filename", "resolve_point_function",
           "DEFAULT_POINT_FUNCTION", "POINT_FUNCTION_NAMES", "SURFACES_FORMAT", "POINT_FORMAT"]

#: The FE cyclic rig test run at each grid point ("module:function", imported lazily).
DEFAULT_POINT_FUNCTION = "leafspring.fem.rig:cyclic_point"
#: The same test continued from point to point along an amplitude's frequencies (``run_sweep(continuation=...)``).
CHAIN_FUNCTION = "leafspring.fem.rig:cyclic_chain"
SURFACES_FORMAT = "leafspring-surfaces/1"  # version tag of surfaces.json and of the point files
POINT_FORMAT = "leafspring-sweep-point/1"
#: Point functions that moved keep the name they were known by: it names them in surfaces.json and is
#: part of every point's cache key, so sweeps made before the move are reused, not recomputed, and the
#: old "module:function" still works. Where the function lives now -> the name it keeps.
POINT_FUNCTION_NAMES = {"leafspring.fem.surfaces.synthetic:synthetic_point": "leafspring.fem.surfaces:synthetic_point"}
OPTIONAL_POINT_COLUMNS = {"cycle_scatter"}  # point functions that do not report it give NaN
DEFAULT_FORCE_CHANNEL = "actuator"  # the surfaces' force channel unless asked (fem.rig.cyclic.FORCE_CHANNELS)
_MOVED_POINT_FUNCTIONS = {old: new for new, old in POINT_FUNCTION_NAMES.items()}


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


def resolve_point_function(point_fn):
    """(callable, stable name) of a point function or a 'module:name' string.

    The name is 'module:qualname', or the name of :data:`POINT_FUNCTION_NAMES` for a function that moved
    (and such an old name, given as a string, imports the function from where it lives now)."""
    import importlib

    if point_fn is None:
        point_fn = DEFAULT_POINT_FUNCTION
    if isinstance(point_fn, str):
        point_fn = _MOVED_POINT_FUNCTIONS.get(point_fn, point_fn)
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
    return point_fn, POINT_FUNCTION_NAMES.get(name, name)


def point_key(spring_text: str, point_function: str, point_kwargs: dict, amplitude: float, frequency: float,
              continued_from=None) -> str:
    """Cache key of one grid point: SHA-256 of the model code (:func:`leafspring.model_code.model_key`), the
    spring text, the point function's name, its keyword arguments and the point (JSON, sorted keys). A point
    file is reused only if its key matches. ``continued_from`` (continuation): the frequencies of the points
    of its amplitude run before it, in order (``[]`` for the first), which its start state depends on; None
    (each point from the preload) leaves it out of the key."""
    from leafspring.model_code import model_key

    content = {"model": model_key(), "spring": spring_text, "point_function": point_function,
               "point_kwargs": point_kwargs, "amplitude_m": float(amplitude), "frequency_Hz": float(frequency)}
    if continued_from is not None:
        content["continued_from"] = [float(f) for f in continued_from]
    payload = json.dumps(content, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(payload.encode()).hexdigest()


def point_filename(amplitude: float, frequency: float) -> str:
    """File name of a grid point under ``points/``: the exact (repr) values, e.g. ``A0.0025m_f2.0Hz.json``."""
    return f"A{float(amplitude)!r}m_f{float(frequency)!r}Hz.json"


def _call_point(point_fn, spring_text, amplitude, frequency, point_kwargs):
    """Run one point in a worker: (result dict, wall time [s])."""
    t0 = time.perf_counter()
    result = point_fn(spring_text, amplitude, frequency, **point_kwargs)
    return result, time.perf_counter() - t0


def _call_chain(chain_fn, spring_text, amplitude, frequencies, point_kwargs, start):
    """Run the points of one amplitude in a worker, one after another: yields (index, result dict, end state,
    wall time [s]) per point as it finishes (a generator task: the parent writes each point file at once)."""
    for k, (result, end_state, elapsed) in enumerate(chain_fn(spring_text, amplitude, frequencies, start=start,
                                                              **point_kwargs)):
        yield k, result, end_state, elapsed


def _normalise_row(result, fn_name, amplitude, frequency) -> dict:
    """The point function's summary dict -> a surfaces.csv row (point columns), plain JSON types."""
    if not isinstance(result, dict):
        raise SweepError(f"{fn_name} returned {type(result).__name__} at A={amplitude!r} m, f={frequency!r} Hz; "
                         f"a summary dict is required")
    need = ["amplitude_m", *[c for c in POINT_COLUMNS if c not in OPTIONAL_POINT_COLUMNS]]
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


def _channel_row(data: dict, channel: str):
    """The surfaces.csv row of a point file's data for force ``channel``; None if the file lacks that channel.

    The default channel's row is the file's ``row`` as written; another channel's is that row with the loop
    metrics (x0, F0, E, S, D, ...) and cycle scatter of ``data["channels"][channel]``, the FE run's record of
    every channel (``fem.rig.cyclic``), so one FE run serves every channel."""
    row = data["row"]
    if channel == DEFAULT_FORCE_CHANNEL:
        return row
    ch = (data.get("channels") or {}).get(channel)
    if not isinstance(ch, dict) or any(c not in ch for c in ("amplitude_m", "stiffness_N_per_m", "damping_D")):
        return None
    out = dict(row)
    out["measured_amplitude_m"] = float(ch["amplitude_m"])
    for c in POINT_COLUMNS:
        if c in ch:
            out[c] = float(ch[c]) if ch[c] is not None else math.nan
    return out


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

def run_sweep(spec, amplitudes, frequencies, out_dir, *, point_fn=None, point_kwargs=None, workers=None,
              scheduler=None, progress=None, plots: bool = True,
              force_channel: str = DEFAULT_FORCE_CHANNEL, continuation: bool | None = None) -> Surfaces:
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
        ``surfaces.json`` and, with ``plots``, the plots of
        :func:`leafspring.fem.surfaces.plots.plot_surfaces`.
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
    plots : bool
        Also write the S/D plots (paper Figs 10-15) into ``out_dir`` (default True, as
        ``leafspring sweep`` does unless ``--no-plots``); False writes only the data files.
    force_channel : str
        The force the surfaces hold (``leafspring.fem.rig.cyclic.FORCE_CHANNELS``: ``actuator``, the default,
        ``supports`` or ``compensated``); recorded in ``surfaces.json``. The FE rig records every channel
        in each point file, so the channel is not part of the cache key: one sweep's points serve every
        channel (a point file without the channel asked for, e.g. from an older sweep, is recomputed).
    continuation : bool, optional
        Run the points of each amplitude one after another, in falling frequency, each started from the top
        of the stroke of the one before (:func:`leafspring.fem.rig.cyclic_chain`): the friction state is
        already that of the loop, so a point needs no run-in and about half the cycles. One task per
        amplitude; each point file holds the state it hands on, so a resumed sweep continues where it
        stopped, bit for bit. Default (None): on for the FE rig's point function, off otherwise (only it can).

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
    rest (missing, or made with another model version, spring, point function, point kwargs or point), so a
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
    fn, fn_name = resolve_point_function(point_fn)
    from leafspring.fem.rig.cyclic import check_force_channel

    check_force_channel(force_channel)
    if continuation is None:
        continuation = fn_name == DEFAULT_POINT_FUNCTION
    if continuation and fn_name != DEFAULT_POINT_FUNCTION:
        raise ValueError(f"continuation: only the FE rig's point function {DEFAULT_POINT_FUNCTION} can continue "
                         f"from point to point, not {fn_name}; pass continuation=False")
    text = spring.to_toml()
    out = Path(out_dir)
    points_dir = out / "points"
    points_dir.mkdir(parents=True, exist_ok=True)

    # continuation runs an amplitude's points from the highest frequency down: the first, from the preload, is
    # the cheapest to run in full (a few short periods) and the slow points are all continued (half the cycles)
    grid = [(a, f, point_key(text, fn_name, kwargs, a, f, list(freqs[:i:-1]) if continuation else None),
             points_dir / point_filename(a, f)) for a in amps for i, f in enumerate(freqs)]
    total = len(grid)
    def usable(data):
        return (data is not None and _channel_row(data, force_channel) is not None
                and (not continuation or isinstance(data.get("end_state"), dict)))

    done_data = {g[2]: d for g in grid if usable(d := _read_point(g[3], g[2]))}
    if continuation:
        # per amplitude: the points from the first one missing on (the ones before it hand on their state)
        chains, todo = [], []
        for ia in range(len(amps)):
            row = grid[ia * len(freqs):(ia + 1) * len(freqs)][::-1]  # falling frequency
            first = next((k for k, g in enumerate(row) if g[2] not in done_data), None)
            if first is None:
                continue
            start = done_data[row[first - 1][2]]["end_state"] if first > 0 else None
            chains.append((row[first:], start))
            todo += row[first:]
    else:
        todo = [g for g in grid if g[2] not in done_data]
    reused = total - len(todo)
    log.info("sweep %s: %d points, %d reused from %s, %d to compute", fn_name, total, reused, points_dir, len(todo))
    done = reused
    if progress is not None:
        progress(done, total)

    failures = []

    def finished(gp, outcome, end_state=None):
        nonlocal done
        a, f, key, path = gp
        try:
            result, elapsed = outcome()
            row = _normalise_row(result, fn_name, a, f)
            channels = result.get("channels")
            if force_channel != DEFAULT_FORCE_CHANNEL and not isinstance(channels, dict):
                raise SweepError(f"{fn_name} reports no force channels (summary key 'channels'); force channel "
                                 f"{force_channel!r} needs the FE rig's point function {DEFAULT_POINT_FUNCTION}")
        except Exception as exc:  # one failed point must not lose the others
            log.error("point A=%r m, f=%r Hz failed: %s: %s", a, f, type(exc).__name__, exc)
            failures.append((a, f, exc))
            return
        extra = {k: v for k, v in result.items() if k not in row and k != "amplitude_m"
                 and isinstance(v, (int, float, str, bool))}
        from leafspring.io import write_json

        record = {"format": POINT_FORMAT, "key": key, "point_function": fn_name, "amplitude_m": a,
                  "frequency_Hz": f, "row": row, "extra": extra, "elapsed_s": elapsed}
        if isinstance(channels, dict):  # every force channel's loop metrics (fem.rig.cyclic)
            record["channels"] = channels
        if end_state is not None:  # the state it hands on (continuation): a resumed sweep starts from it
            record["end_state"] = end_state
        write_json(path, record)
        done += 1
        log.debug("point A=%r m, f=%r Hz done in %.2f s", a, f, elapsed)
        if progress is not None:
            progress(done, total)

    if todo:
        from leafspring.executor import ClusterUnavailable, raising, run_tasks

        if continuation:
            chain_fn, _ = resolve_point_function(CHAIN_FUNCTION)
            progress_in = {}

            def chain_finished(row, outcome):
                k = progress_in.get(id(row), 0)
                try:
                    i, result, end_state, elapsed = outcome()
                except Exception as exc:  # the chain stopped: its point k and the ones after it are not done
                    for gp in row[k:]:
                        finished(gp, raising(exc))
                    progress_in[id(row)] = len(row)
                    return
                progress_in[id(row)] = i + 1
                finished(row[i], lambda: (result, elapsed), end_state)

            tasks = [(row, _call_chain, (chain_fn, text, row[0][0], [g[1] for g in row], kwargs, start),
                      f"leafspring-chain-{row[0][2]}") for row, start in chains]
            callback = chain_finished
        else:
            # the content key makes the Dask task key: identical points are computed once on a shared cluster
            tasks = [(gp, _call_point, (fn, text, gp[0], gp[1], kwargs), f"leafspring-point-{gp[2]}")
                     for gp in todo]
            callback = finished
        try:
            executor = run_tasks(tasks, callback, workers=workers, scheduler=scheduler)
        except ClusterUnavailable as exc:
            raise SweepError(str(exc)) from exc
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
        row = None if data is None else _channel_row(data, force_channel)
        if row is None:  # only if someone removed or rewrote a point file meanwhile
            raise SweepError(f"{path}: point file vanished or changed during the sweep; rerun it")
        rows.append({"amplitude_m": a, "frequency_Hz": f, **row})
        elapsed.append(float(data.get("elapsed_s", math.nan)))
    from leafspring.io import write_json

    _write_csv(out / "surfaces.csv", rows)
    meta = {
        "format": SURFACES_FORMAT,
        "spring": {"source": spring.source, "content_hash": spring.content_hash(), "toml": text},
        "grid": {"amplitudes_m": list(amps), "frequencies_Hz": list(freqs),
                 "order": "amplitude-major: all frequencies of the first amplitude first"},
        "point_function": fn_name,
        "point_kwargs": kwargs,
        "continuation": bool(continuation),
        "force_channel": force_channel,
        "versions": _versions(),
        "columns": COLUMN_DOC,
        "summary": _summary(rows),
        # Everything under "run" describes this invocation, not the results: it differs between
        # an interrupted-and-resumed and an uninterrupted sweep, and between executors.
        "run": {"finished_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
                "wall_time_s": time.perf_counter() - t_start, "computed": len(todo), "reused": reused,
                "executor": executor, "median_point_wall_time_s": float(np.nanmedian(elapsed))
                if np.any(np.isfinite(elapsed)) else None},
    }
    write_json(out / "surfaces.json", meta)
    surf = load(out)
    if plots:
        from .plots import plot_surfaces

        plot_surfaces(surf, out)
    return surf


def _write_csv(path: Path, rows) -> None:
    """``surfaces.csv``: the columns of :data:`CSV_COLUMNS`, one row per point in grid order, exact floats."""
    from leafspring.io import atomic_write

    with atomic_write(path) as fh:
        fh.write(",".join(CSV_COLUMNS) + "\n")
        for r in rows:
            fh.write(",".join(_fmt(r[c]) for c in CSV_COLUMNS) + "\n")


def _summary(rows) -> dict:
    """``surfaces.json``'s summary of the rows: grid means of k1, c1 and the points not steady (logged)."""
    S = np.array([r["stiffness_N_per_m"] for r in rows])
    C = np.array([r["equivalent_viscous_N_s_per_m"] for r in rows])
    unsteady = [{"amplitude_m": r["amplitude_m"], "frequency_Hz": r["frequency_Hz"], "cycles": r["cycles"],
                 "cycle_scatter": r["cycle_scatter"]} for r in rows if not r["steady"]]
    if unsteady:
        log.warning("%d of %d points not steady within their cycle limit (A [mm], f [Hz]: last cycle-to-cycle "
                    "change of S or D): %s", len(unsteady), len(rows),
                    "; ".join(f"{u['amplitude_m'] * 1e3:g}, {u['frequency_Hz']:g}: {u['cycle_scatter']:.1%}"
                              for u in unsteady))
    return {"mean_k1_N_per_m": float(np.mean(S)), "mean_c1_N_s_per_m": float(np.mean(C)),
            "steady_points": int(sum(r["steady"] for r in rows)), "points": len(rows),
            "unsteady_points": unsteady}

