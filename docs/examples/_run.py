"""Helpers the worked examples share: run a ``leafspring`` command as a user would, and a work folder."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

#: the repository's root (the examples read committed files under it)
ROOT = Path(__file__).resolve().parents[2]
#: where the examples write their runs (beside the built pages, not in git): a rebuild reuses finished
#: sweep points, as ``leafspring sweep`` resumes any run
WORK = Path(__file__).resolve().parents[1] / "_build" / "example-runs"


def _arg(a) -> str:
    """A path under :data:`WORK` relative to it (the commands run there), anything else as text."""
    if isinstance(a, Path) and a.is_relative_to(WORK):
        return str(a.relative_to(WORK))
    return str(a)


def _shown(a) -> str:
    """As :func:`_arg`, and a committed file under :data:`ROOT` relative to it, as a user in the repository's
    root would type it."""
    if isinstance(a, Path) and not a.is_relative_to(WORK) and a.is_relative_to(ROOT):
        return str(a.relative_to(ROOT))
    return _arg(a)


def leafspring(*args) -> None:
    """Run ``leafspring ARGS`` in a fresh process in :data:`WORK`; print what it prints (without the progress
    bars)."""
    print("$ leafspring " + " ".join(_shown(a) for a in args))
    args = [_arg(a) for a in args]
    WORK.mkdir(parents=True, exist_ok=True)
    r = subprocess.run([sys.executable, "-m", "leafspring.cli", *args], capture_output=True, text=True,
                       stdin=subprocess.DEVNULL, cwd=WORK)
    for line in (r.stdout + r.stderr).splitlines():
        # paths as the user typed them
        line = line.split("\r")[-1].strip().replace(f"{WORK}/", "").replace(f"{ROOT}/", "")
        if line and "elapsed, ETA" not in line:
            print(line)
    if r.returncode != 0:
        raise RuntimeError(f"leafspring {' '.join(args)} exited with {r.returncode}")
