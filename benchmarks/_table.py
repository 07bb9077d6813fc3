"""The tail every benchmark script shares: print its markdown table and write it atomically."""
from __future__ import annotations

import os
import shlex
import sys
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
