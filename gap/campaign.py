"""Rig campaigns on disk: reader and writer for the format of ``gap/campaign-format.md``.

A campaign is one folder holding a manifest ``campaign.toml``, the nominal spring file it
names and one CSV file per test. The reader opens **only** the files the manifest names
(manifest, spring, test CSVs); anything else in the folder (for instance a label file of a
synthetic campaign) is never read. Every problem raises :class:`CampaignError` naming the
file, the row and column where applicable and what was expected; nothing partial is returned.
"""
from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

__all__ = ["CampaignError", "RigTest", "Campaign", "read_campaign", "write_campaign", "identify_record", "COLUMNS",
           "KINDS", "IMPACT_COLUMNS"]

KINDS = ("static", "cyclic", "impact")
# Required leading columns per kind (more may follow); impact may add hammer_force_N.
COLUMNS = {
    "static": ("time_s", "displacement_m", "force_N"),
    "cyclic": ("time_s", "displacement_m", "force_N"),
    "impact": ("time_s", "acceleration_m_per_s2"),
}
OPTIONAL_COLUMNS = {"impact": ("hammer_force_N",)}


class CampaignError(ValueError):
    """A campaign folder or file is malformed; the message names path, row, column and what was expected."""


@dataclass(frozen=True)
class RigTest:
    """One rig test: its manifest entry and its record (SI units).

    Attributes
    ----------
    name, kind : str
        unique name; ``static`` | ``cyclic`` | ``impact``.
    time : ndarray, shape (n,), [s]
    displacement, force : ndarray, shape (n,), [m], [N] (static, cyclic; ``None`` for impact)
    acceleration : ndarray, shape (n,), [m/s^2] (impact; positive down)
    hammer_force : ndarray, shape (n,), [N] or None (impact, optional)
    preload : float [N] or None; amplitude [m], frequency [Hz] (cyclic)
    extra : dict of manifest keys this reader does not know (kept, ignored)
    """

    name: str
    kind: str
    time: np.ndarray
    displacement: np.ndarray | None = None
    force: np.ndarray | None = None
    acceleration: np.ndarray | None = None
    hammer_force: np.ndarray | None = None
    preload: float | None = None
    amplitude: float | None = None
    frequency: float | None = None
    file: str = ""
    extra: dict = field(default_factory=dict, compare=False)

    def conditions(self) -> dict:
        """The test's manifest conditions (what a virtual rig needs to repeat it)."""
        d = {"name": self.name, "kind": self.kind}
        for k in ("preload", "amplitude", "frequency"):
            v = getattr(self, k)
            if v is not None:
                d[k] = v
        return d


@dataclass(frozen=True)
class Campaign:
    """A read campaign: the nominal spring, its tests in manifest order, and where it came from."""

    spring: object  # leafspring.fem.spring.SpringSpec
    tests: tuple[RigTest, ...]
    description: str = ""
    path: Path | None = None
    spring_file: str = "spring.toml"

    def test(self, name: str) -> RigTest:
        for t in self.tests:
            if t.name == name:
                return t
        raise KeyError(name)

    def conditions(self) -> list[dict]:
        """Every test's conditions in manifest order (what a virtual rig needs to repeat it), a static test
        without a preload at the spring's."""
        conds = []
        for t in self.tests:
            c = t.conditions()
            if t.kind == "static" and c.get("preload") is None:
                c["preload"] = self.spring.preload
            conds.append(c)
        return conds


def _number(value, where, key, *, positive=False):
    try:
        v = float(value) if isinstance(value, (int, float)) and not isinstance(value, bool) else math.nan
    except OverflowError:  # an integer beyond float range
        v = math.inf
    if not math.isfinite(v):
        shown = repr(value) if len(repr(value)) < 40 else repr(value)[:37] + "..."
        raise CampaignError(f"{where}: key '{key}' = {shown}: expected a finite number")
    if positive and v <= 0:
        raise CampaignError(f"{where}: key '{key}' = {v!r}: expected a number > 0")
    return v


def read_csv_columns(path: Path, required: tuple[str, ...], optional: tuple[str, ...] = ()) -> dict:
    """Read a campaign CSV; return {column: ndarray} for the required (and present optional) columns.

    Raises :class:`CampaignError` naming file, row (1-based, header = row 1) and column for any
    missing header, short row, empty or non-numeric cell, non-finite value or non-increasing time.
    """
    try:
        lines = path.read_text().splitlines()
    except FileNotFoundError:
        raise CampaignError(f"{path}: test file not found (named by the manifest)") from None
    except UnicodeDecodeError:
        raise CampaignError(f"{path}: not a text CSV file") from None
    except (OSError, ValueError) as exc:  # a folder, no permission, a NUL in the name, ...
        raise CampaignError(f"{path}: cannot read the test file ({getattr(exc, 'strerror', None) or exc})") from None
    if not lines or not lines[0].strip():
        raise CampaignError(f"{path}: row 1: empty file; expected a header row {','.join(required)}")
    header = [h.strip() for h in lines[0].split(",")]
    if tuple(header[:len(required)]) != tuple(required):
        raise CampaignError(f"{path}: row 1: header {','.join(header)!r}; expected the columns "
                            f"{','.join(required)} first, in this order (more may follow)")
    want = list(required) + [c for c in optional if c in header]
    idx = [header.index(c) for c in want]
    rows = [ln for ln in lines[1:]]
    while rows and not rows[-1].strip():  # a trailing newline / blank last lines are fine
        rows.pop()
    if len(rows) < 2:
        raise CampaignError(f"{path}: {len(rows)} data rows; expected at least 2")
    data = np.empty((len(rows), len(want)))
    for r, ln in enumerate(rows):
        cells = ln.split(",")
        for j, (c, name) in enumerate(zip(idx, want)):
            where = f"{path}: row {r + 2}, column {c + 1} ({name})"
            if c >= len(cells) or not cells[c].strip():
                raise CampaignError(f"{where}: missing value; expected a number")
            try:
                v = float(cells[c])
            except ValueError:
                raise CampaignError(f"{where}: {cells[c].strip()!r} is not a number") from None
            if not math.isfinite(v):
                raise CampaignError(f"{where}: {cells[c].strip()!r} is not finite; expected a finite number")
            data[r, j] = v
    t = data[:, 0]
    bad = np.nonzero(np.diff(t) <= 0)[0]
    if bad.size:
        r = int(bad[0]) + 1
        raise CampaignError(f"{path}: row {r + 2}, column 1 (time_s): time {float(t[r])!r} s is not after "
                            f"{float(t[r - 1])!r} s of row {r + 1}; expected strictly increasing time")
    return {name: data[:, j].copy() for j, name in enumerate(want)}


def read_campaign(path, *, allow_unknown_keys: bool = False) -> Campaign:
    """Read and validate a campaign folder (or its ``campaign.toml``).

    Only the manifest, the spring file it names and the test files it names are opened.
    ``allow_unknown_keys``: passed to :func:`~leafspring.fem.spring.load_spring` for the spring file.

    Raises
    ------
    CampaignError
        for any malformed manifest, spring reference or CSV (path, row, column, expectation).
    """
    from leafspring.fem.spring import SpringFileError, load_spring

    p = Path(path)
    manifest = p if p.suffix == ".toml" else p / "campaign.toml"
    root = manifest.parent
    try:
        meta = tomllib.loads(manifest.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise CampaignError(f"{manifest}: campaign manifest not found (a campaign folder holds campaign.toml)") from None
    except tomllib.TOMLDecodeError as exc:
        raise CampaignError(f"{manifest}: not valid TOML ({exc})") from None
    except UnicodeDecodeError:
        raise CampaignError(f"{manifest}: not a UTF-8 text file; the manifest is TOML text") from None
    except (OSError, ValueError) as exc:  # not a folder, no permission, ...
        raise CampaignError(f"{p}: cannot read the campaign manifest ({getattr(exc, 'strerror', None) or exc}); "
                            f"give a campaign folder holding campaign.toml") from None
    spring_file = meta.get("spring")
    if not isinstance(spring_file, str) or not spring_file:
        raise CampaignError(f"{manifest}: key 'spring' missing or not a string; expected the spring file "
                            f"path relative to the manifest, e.g. spring = \"spring.toml\"")
    try:
        spring = load_spring(root / spring_file, allow_unknown_keys=allow_unknown_keys)
    except SpringFileError as exc:
        raise CampaignError(f"{manifest}: spring = {spring_file!r}: {exc}") from None
    entries = meta.get("test")
    if not isinstance(entries, list) or not entries or not all(isinstance(e, dict) for e in entries):
        raise CampaignError(f"{manifest}: no [[test]] tables; expected at least one [[test]] with name, kind, file")
    tests, names = [], set()
    for i, e in enumerate(entries):
        where = f"{manifest}: [[test]] #{i + 1}"
        for key in ("name", "kind", "file"):
            if not isinstance(e.get(key), str) or not e.get(key):
                raise CampaignError(f"{where}: key '{key}' missing or not a string")
        name, kind, file = e["name"], e["kind"], e["file"]
        where = f"{manifest}: [[test]] '{name}'"
        if name in names:
            raise CampaignError(f"{where}: duplicate name; test names must be unique")
        names.add(name)
        if kind not in KINDS:
            raise CampaignError(f"{where}: kind = {kind!r}; expected one of {', '.join(KINDS)}")
        kw = {}
        if kind in ("cyclic", "impact"):
            if "preload" not in e:
                raise CampaignError(f"{where}: key 'preload' missing; expected the preload [N]")
            kw["preload"] = _number(e["preload"], where, "preload", positive=True)
        elif "preload" in e:
            kw["preload"] = _number(e["preload"], where, "preload", positive=True)
        if kind == "cyclic":
            for key in ("amplitude", "frequency"):
                if key not in e:
                    raise CampaignError(f"{where}: key '{key}' missing; expected a number > 0 "
                                        f"({'m' if key == 'amplitude' else 'Hz'})")
                kw[key] = _number(e[key], where, key, positive=True)
        cols = read_csv_columns(root / file, COLUMNS[kind], OPTIONAL_COLUMNS.get(kind, ()))
        extra = {k: v for k, v in e.items() if k not in ("name", "kind", "file", "preload", "amplitude", "frequency")}
        if kind == "impact":
            rec = dict(acceleration=cols["acceleration_m_per_s2"], hammer_force=cols.get("hammer_force_N"))
        else:
            rec = dict(displacement=cols["displacement_m"], force=cols["force_N"])
        tests.append(RigTest(name=name, kind=kind, time=cols["time_s"], file=file, extra=extra, **rec, **kw))
    desc = meta.get("description", "")
    return Campaign(spring=spring, tests=tuple(tests), description=desc if isinstance(desc, str) else "",
                    path=root, spring_file=spring_file)


def _toml_value(v):
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n") + '"'
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float, np.floating, np.integer)):
        return repr(float(v)) if isinstance(v, (float, np.floating)) else str(int(v))
    raise TypeError(f"cannot write {v!r} to the manifest")


def write_campaign(out, spring, tests, description: str = "") -> Path:
    """Write a campaign folder: CSVs first, the spring, then the manifest last (each atomically).

    ``tests`` is a sequence of :class:`RigTest`. A reader sees either no manifest or a complete
    campaign. Returns the folder.
    """
    from leafspring.io import atomic_write, write_csv

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    lines = ['spring = "spring.toml"']
    if description:
        lines.append(f"description = {_toml_value(description)}")
    for t in tests:
        file = t.file or f"{t.name}.csv"
        if t.kind == "impact":
            header, cols = ["time_s", "acceleration_m_per_s2"], [t.time, t.acceleration]
            if t.hammer_force is not None:
                header.append("hammer_force_N")
                cols.append(t.hammer_force)
        else:
            header, cols = ["time_s", "displacement_m", "force_N"], [t.time, t.displacement, t.force]
        write_csv(out / file, header, cols, fmt="%.10g")
        lines += ["", "[[test]]", f"name = {_toml_value(t.name)}", f"kind = {_toml_value(t.kind)}",
                  f"file = {_toml_value(file)}"]
        for k in ("preload", "amplitude", "frequency"):
            v = getattr(t, k)
            if v is not None:
                lines.append(f"{k} = {float(v)!r}")
        for k, v in (t.extra or {}).items():
            try:
                lines.append(f"{k} = {_toml_value(v)}")
            except TypeError:
                pass
    with atomic_write(out / "spring.toml") as fh:
        fh.write(spring.to_toml())
    with atomic_write(out / "campaign.toml") as fh:
        fh.write("\n".join(lines) + "\n")
    return out


IMPACT_COLUMNS = ("time_s", "acceleration_m_per_s2")  # the campaign format's impact record (and `leafspring impact`'s)


def identify_record(path) -> dict:
    """Natural frequency [Hz] and damping ratio [-] of a measured (or simulated) impact record.

    The record is a CSV in the campaign's impact format (``time_s,acceleration_m_per_s2`` first, optional
    ``hammer_force_N``; read by :func:`read_csv_columns`, which names file, row and column
    of any bad cell). The free decay starts one pulse length after the blow ends (from ``hammer_force_N``:
    the last sample above 1 % of its peak), or, without a force column, at the largest acceleration;
    f_n and xi come from :func:`leafspring.fem.metrics.decay.identify_decay` on the decay.

    Returns
    -------
    dict with ``natural_frequency_Hz``, ``damping_ratio``, ``decay_start_s``, ``record``.

    Raises
    ------
    CampaignError
        for an unreadable record or one whose decay cannot be identified.
    """
    from leafspring.fem.metrics.decay import identify_decay

    p = Path(path)
    cols = read_csv_columns(p, IMPACT_COLUMNS, ("hammer_force_N",))
    t, a = cols["time_s"], cols["acceleration_m_per_s2"]
    h = cols.get("hammer_force_N")
    if h is not None and np.max(np.abs(h)) > 0:
        on = np.nonzero(np.abs(h) > 0.01 * np.max(np.abs(h)))[0]
        t_end = float(t[on[-1]])
        t_start = t_end + (t_end - float(t[on[0]]))
    else:
        t_start = float(t[int(np.argmax(np.abs(a)))])
    fn, xi = identify_decay(t, a, t_start=t_start)
    if not (np.isfinite(fn) and np.isfinite(xi)):
        raise CampaignError(f"{p}: no free decay identified after t = {t_start:.6g} s (f_n = {fn:.4g} Hz, "
                            f"damping ratio {xi:.4g}); the record needs at least 3 periods of the decay above "
                            f"10 Hz after the blow")
    return {"record": str(p), "natural_frequency_Hz": float(fn), "damping_ratio": float(xi),
            "decay_start_s": t_start}
