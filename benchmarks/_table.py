"""The tail every benchmark script shares: print its markdown table and write it atomically."""
from __future__ import annotations

from pathlib import Path

from leafspring.io import atomic_write


def emit(lines, out) -> str:
    """Join ``lines``, print them, write them to ``out`` atomically; returns the text.

    A table that does not already quote the command that wrote it gets it as its last line, so every
    file in benchmarks/results says how to regenerate it."""
    import sys

    command = " ".join(["python", *sys.argv])
    text = "\n".join(lines)
    if command not in text:
        text = text.rstrip("\n") + f"\n\nWritten by `{command}`.\n"
    print(text)
    with atomic_write(Path(out)) as fh:
        fh.write(text)
    return text
