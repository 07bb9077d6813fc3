"""Which model code made a stored result: :data:`MODEL_VERSION` and the digest of the sources it stands for.

Every stored FE result (the gap's FE records, its fitted-surrogate cache, the model-form budget, the sweep's
point files) is keyed by :func:`model_key`, so results of another model version are never reused: a change to
the model recomputes them.

The key is an explicit version, not the digest of the sources itself, and :data:`SOURCE_DIGESTS` ties the two:
``tests/test_model_code.py`` fails whenever the model sources (:func:`source_files`) differ from the digest
recorded for the current version. Whoever changes them then decides, visibly in the diff, between

* bumping :data:`MODEL_VERSION` and recording the new digest under it (results may change: everything stored
  is recomputed), or
* recording the new digest under the current version (a change that cannot alter a result: a comment, a
  docstring, a rename, a moved line; the stored records stay valid).

Why not key on the digest alone: a first campaign of a spring costs minutes of FE records and its model-form
budget much more (the CalculiX comparison), and most edits of ``fem/`` are of the second kind; a raw digest
would throw all of it away on a comment. The test makes a silent reuse impossible all the same: the sources
cannot change without a decision recorded next to the version.

The digest is the same on every machine and install (editable, wheel): SHA-256 over the files in sorted
order of their package-relative names (``fem/solver/beam.py``), each name and its bytes with line endings
normalised to ``\\n`` (a checkout with CRLF endings gives the same digest); no floats, no absolute paths,
no ``__pycache__``.
"""
from __future__ import annotations

import hashlib
from pathlib import Path

__all__ = ["MODEL_VERSION", "SOURCE_DIGESTS", "EXCLUDED", "model_key", "source_files", "source_digest",
           "check_sources"]

#: Bump when a change to the model sources can change a stored result (and record the new digest below).
MODEL_VERSION = 2

#: The digest of :func:`source_files` for each model version (the latest entry is the current sources).
SOURCE_DIGESTS = {
    1: "38fc1662ce038bd176c2f865cf3e1f5b594762bc0d93aaa535099afadc7dcc1c",
    # the quasi-static path's secant predictor and one converged state per relaxation: static results and
    # every preload move within the relaxation's residual; the beam element's chord angle from the chord vector
    # and the velocity update by dt/m: results move in the last bits (issue 23); recorded again for the transverse
    # mass coupling and the rotary scale (Model.mass_coupling, fem.rig.cyclic.selectively_scaled: used only when asked
    # for, every result without them bit for bit as before; the sweep points that use them have keys of their own)
    2: "3d1a1e80c1037573f1738b6c74dbfa598e2974cacbe2048b242023a510c19643",
}

#: Files of the model packages that cannot change a stored result: plotting and the command-line
#: front ends (argument parsing, output folders; they call the rig and sweep functions, which are hashed).
EXCLUDED = frozenset({"fem/rig/plots.py", "fem/surfaces/plots.py", "fem/commands.py", "fem/sweep_commands.py"})


def model_key() -> int:
    """The model part of every stored-result key (the current :data:`MODEL_VERSION`)."""
    return MODEL_VERSION


def _package_dirs() -> dict[str, Path]:
    """The installed folders of the model packages, found without importing them (this module sits below them)."""
    from importlib.util import find_spec

    return {name: Path(find_spec(pkg).submodule_search_locations[0])
            for name, pkg in (("fem", "leafspring.fem"), ("contact", "leafspring.contact"), ("leafspring", "leafspring"))}


def source_files(dirs: dict[str, Path] | None = None) -> list[tuple[str, Path]]:
    """The model sources as (package-relative name, path), sorted by name: every ``.py`` file of ``fem/`` and
    ``contact/`` except :data:`EXCLUDED`, and ``leafspring/constants.py`` (gravity, used by the rig protocols).
    ``dirs`` maps ``fem``, ``contact``, ``leafspring`` to folders (default: the installed packages)."""
    dirs = dirs or _package_dirs()
    out = []
    for pkg in ("fem", "contact"):
        for p in sorted(Path(dirs[pkg]).rglob("*.py")):
            name = f"{pkg}/{p.relative_to(dirs[pkg]).as_posix()}"
            if name not in EXCLUDED:
                out.append((name, p))
    out.append(("leafspring/constants.py", Path(dirs["leafspring"]) / "constants.py"))
    return sorted(out)


def source_digest(dirs: dict[str, Path] | None = None) -> str:
    """SHA-256 (hex) of the model sources (:func:`source_files`): each name, its length and its bytes
    (``\\r\\n`` read as ``\\n``), in sorted order of names."""
    h = hashlib.sha256()
    for name, path in source_files(dirs):
        data = path.read_bytes().replace(b"\r\n", b"\n")
        h.update(name.encode() + b"\0" + str(len(data)).encode() + b"\0" + data)
    return h.hexdigest()


def check_sources(dirs: dict[str, Path] | None = None) -> str | None:
    """None when the model sources are those recorded for :data:`MODEL_VERSION`; else one message saying
    what to do."""
    digest = source_digest(dirs)
    recorded = SOURCE_DIGESTS.get(MODEL_VERSION)
    if digest == recorded:
        return None
    return (f"the model sources (fem/, contact/, leafspring/constants.py) differ from those recorded for "
            f"MODEL_VERSION {MODEL_VERSION} in leafspring/model_code.py (digest {digest}, recorded {recorded}): "
            f"if the change can alter a stored result, bump MODEL_VERSION and record {digest} under it; if it "
            f"cannot (comments, docstrings, renames), record {digest} under version {MODEL_VERSION}")
