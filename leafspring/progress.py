"""A dependency-free progress bar with ETA for long CLI commands (writes to stderr)."""
from __future__ import annotations

import sys
import time


class Progress:
    """``Progress(total, label)``; call ``update(n)`` as work finishes, ``close()`` at the end."""

    def __init__(self, total: int, label: str = "", stream=None, min_interval: float = 0.5):
        self.total = max(int(total), 0)
        self.label = label
        self.done = 0
        self.stream = stream or sys.stderr
        self.t0 = time.monotonic()
        self._last = 0.0
        self.min_interval = min_interval
        self._draw(force=True)

    def update(self, n: int = 1, note: str = "") -> None:
        self.done += n
        self._draw(note=note)

    def _draw(self, force=False, note=""):
        now = time.monotonic()
        if not force and now - self._last < self.min_interval and self.done < self.total:
            return
        self._last = now
        el = now - self.t0
        frac = self.done / self.total if self.total else 1.0
        eta = el / frac - el if frac > 0 else float("nan")
        bar = "#" * int(30 * frac) + "-" * (30 - int(30 * frac))
        eta_s = f"{eta:6.0f}s" if eta == eta else "     ?s"
        self.stream.write(f"\r{self.label} [{bar}] {self.done}/{self.total} {el:6.0f}s elapsed, ETA {eta_s} {note}")
        self.stream.flush()

    def close(self):
        self._draw(force=True)
        self.stream.write("\n")
        self.stream.flush()


class LazyProgress:
    """A :class:`Progress` drawn only once work is reported, so a run refused before its first
    step prints no bar. Call it as ``progress(done, total)`` or use ``update(n)``; ``close()``."""

    def __init__(self, total: int, label: str = "", stream=None):
        self.total, self.label, self.stream = total, label, stream
        self.bar = None

    def _bar(self):
        if self.bar is None:
            self.bar = Progress(self.total, self.label, stream=self.stream)
        return self.bar

    def __call__(self, done, total=None):
        bar = self._bar()
        bar.update(done - bar.done)

    def update(self, n: int = 1, note: str = "") -> None:
        self._bar().update(n, note)

    def close(self):
        if self.bar is not None:
            self.bar.close()
