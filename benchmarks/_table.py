"""The tail every benchmark script shares: print its markdown table and write it atomically."""
from __future__ import annotations

from pathlib import Path

from leafspring.io import atomic_write


def emit(lines, out) -> str:
    """Join ``lines``, print them, write them to ``out`` atomically; returns the text."""
    text = "\n".join(lines)
    print(text)
    with atomic_write(Path(out)) as fh:
        fh.write(text)
    return text
