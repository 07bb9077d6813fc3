"""What the benchmark scripts share: the tail that prints their markdown table and writes it atomically, and the
timing of whole ``leafspring`` commands of one install or two, in alternating order."""
from __future__ import annotations

import os
import shlex
import subprocess
import sys
import time
from pathlib import Path

from leafspring.io import atomic_write


def command() -> str:
    """The command line that runs this benchmark, as a user retypes it from the repository root."""
    return "python " + " ".join(shlex.quote(a) for a in [os.path.relpath(sys.argv[0]), *sys.argv[1:]])


def emit(lines, out) -> str:
    """Join ``lines``, print them, write them to ``out`` atomically; returns the text.

    A table that does not already quote the command that wrote it gets it as its last line, so every
    file in benchmarks/results says how to regenerate it."""
    cmd = command()
    text = "\n".join(lines)
    if cmd not in text:
        text = text.rstrip("\n") + f"\n\nWritten by `{cmd}`.\n"
    print(text)
    with atomic_write(Path(out)) as fh:
        fh.write(text)
    return text


#: ``python -c CLI ARGS...`` runs the ``leafspring`` command of whichever install that interpreter has
CLI = "import sys; from leafspring.cli import main; sys.exit(main())"


def time_cli(python, args, out, cwd=None) -> float:
    """Wall time [s] of one whole ``leafspring ARGS --out OUT`` process of ``python``, its output discarded. Run in a
    scratch folder (``cwd``), an interpreter imports its own install, not the checkout it is started from."""
    t0 = time.perf_counter()
    subprocess.run([python, "-c", CLI, *args, "--out", str(out)], check=True, cwd=cwd,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - t0


def alternate(names, r) -> list:
    """``names`` in the order of round ``r``: reversed every other round (before, after, after, before, ...), so that
    a drift of the machine's speed hits each alike."""
    return list(names) if r % 2 == 0 else list(names)[::-1]
