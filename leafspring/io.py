"""Atomic result writing: a result file either exists complete or not at all.

Every writer goes through :func:`atomic_write`: write to a temporary file in the
same folder, flush and fsync, then ``os.replace`` (atomic on POSIX), so a run
killed at any instant leaves no half-written result behind.
"""
from __future__ import annotations

import contextlib
import json
import os
import sys
import tempfile
from pathlib import Path

import numpy as np


_WRITTEN: list | None = None  # paths completed by atomic_write inside record_writes(), else None


@contextlib.contextmanager
def record_writes():
    """Collect in a list the paths :func:`atomic_write` completes inside the block (in this process), so
    that a run stopped part-way can say what it kept."""
    global _WRITTEN
    outer, _WRITTEN = _WRITTEN, []
    try:
        yield _WRITTEN
    finally:
        if outer is not None:
            outer.extend(_WRITTEN)
        _WRITTEN = outer


def note_written(path) -> None:
    """Count a file another process wrote atomically for this one (e.g. a worker's cache record) as written
    inside :func:`record_writes`."""
    if _WRITTEN is not None:
        _WRITTEN.append(Path(path))


@contextlib.contextmanager
def atomic_write(path, mode="w"):
    """Context manager yielding a file object; the file appears at ``path`` only on success."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, mode) as fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp creates 0600; results are ordinary files
        os.replace(tmp, path)
        if _WRITTEN is not None:
            _WRITTEN.append(path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def _jsonable(obj):
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _jsonable(obj.tolist())
    if isinstance(obj, (np.floating,)):
        return float(obj)
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, (np.bool_,)):
        return bool(obj)
    if isinstance(obj, float) and not np.isfinite(obj):
        return None
    return obj


def write_json(path, data) -> None:
    """Write ``data`` as indented JSON, atomically (NaN/inf become null)."""
    with atomic_write(path) as fh:
        json.dump(_jsonable(data), fh, indent=2, sort_keys=False)
        fh.write("\n")


FAST_CSV_ROWS = 2_000     # from this many rows, all-numeric "%.<d>e" tables go through the numba formatter
_FAST_BLOCK = 65_536       # rows formatted per block of the fast path


def write_csv(path, header: list[str], columns, fmt="%.9e") -> None:
    """Write equal-length columns as CSV with one header row, atomically.

    ``columns`` is a list of 1-D arrays; non-numeric (string) columns are written as-is.
    Long all-numeric tables in a ``"%.<d>e"`` format are formatted by a numba kernel
    (:mod:`leafspring._csvfast`, ~20x faster than Python's % operator; the same text but for a
    last digit in rare half-way cases).
    """
    cols = [np.asarray(c) for c in columns]
    n = len(cols[0])
    if any(len(c) != n for c in cols):
        raise ValueError(f"{path}: columns of unequal length {[len(c) for c in cols]}")
    digits = _e_digits(fmt)
    if n >= FAST_CSV_ROWS and digits is not None and all(c.dtype.kind in "fiub" for c in cols):
        _write_csv_fast(path, header, cols, digits)
        return
    with atomic_write(path) as fh:
        fh.write(",".join(header) + "\n")
        for i in range(n):
            fh.write(",".join(str(c[i]) if c.dtype.kind in "OUS" else (fmt % c[i]) for c in cols) + "\n")


def _e_digits(fmt):
    """d of a "%.<d>e" format (0 <= d <= 15), else None."""
    if fmt.startswith("%.") and fmt.endswith("e") and fmt[2:-1].isdigit() and int(fmt[2:-1]) <= 15:
        return int(fmt[2:-1])
    return None


def _write_csv_fast(path, header, cols, digits) -> None:
    from leafspring._csvfast import format_rows

    data = np.ascontiguousarray(np.vstack([np.asarray(c, dtype=float) for c in cols]))
    n = data.shape[1]
    buf = np.empty(min(n, _FAST_BLOCK) * data.shape[0] * (digits + 10), dtype=np.uint8)
    with atomic_write(path, "wb") as fh:
        fh.write((",".join(header) + "\n").encode())
        for r0 in range(0, n, _FAST_BLOCK):
            nb = format_rows(data, r0, min(n, r0 + _FAST_BLOCK), digits, buf)
            fh.write(buf[:nb].tobytes())


def save_figure(fig, path, tight: bool = True, dpi: int = 120) -> None:
    """Save a matplotlib figure atomically (PNG, 120 dpi unless ``dpi`` says otherwise) and close it.

    ``tight``: crop to the drawn area (costs a second layout pass); figures laid out by
    ``fig.subplots_adjust`` can skip it.
    """
    path = Path(path)
    with atomic_write(path, "wb") as fh:
        fig.savefig(fh, format=path.suffix.lstrip(".") or "png", dpi=dpi, bbox_inches="tight" if tight else None)
    plt = sys.modules.get("matplotlib.pyplot")
    if plt is not None:  # a pyplot figure is released; one made without pyplot has nothing to release
        plt.close(fig)
