"""leafspring.fem.spring: the spring description. Spring files: TOML in, a validated frozen :class:`SpringSpec` out.

The package owns the loader (this module), the keys of ``[[leaf]]`` and ``[supports]``
(:mod:`~leafspring.fem.spring.schema`), :class:`Leaf` and :class:`SpringFileError` (:mod:`~leafspring.fem.spring.leaf`),
the leaf shapes and whole-spring arcs (:mod:`~leafspring.fem.spring.shapes`) and what the ``[damping]`` table
means (:mod:`~leafspring.fem.spring.damping`). It is read by the FE, the diagnosis and the CalculiX deck alike,
so it may import only the standard library, numpy, scipy and leafspring's core, nothing of the FE.

The keys, meanings and units are those of the shipped default spring
(``leafspring/data/reference-spring.toml``): SI units throughout, x along the
spring with 0 at the centre, y up, leaf 1 the main (lowest) leaf whose tips rest
on rollers, displacement = downward motion of the centre clamp, force = actuator
force on the clamp, positive pushing down.

Every error names the file, the key, the value found and what is allowed, so
a user can fix the file without reading this code.
"""
from __future__ import annotations

import difflib
import hashlib
import logging
import math
import tomllib
import warnings
from dataclasses import dataclass, field, replace
from importlib import resources
from pathlib import Path

from .leaf import Leaf, SpringFileError

log = logging.getLogger(__name__)

__all__ = ["SpringSpec", "Leaf", "SpringFileError", "load_spring", "default_spring_path", "loads_spring"]


@dataclass(frozen=True)
class SpringSpec:
    """A validated parabolic leaf spring (all SI units).

    Attributes mirror the spring file: ``[material]``, ``[geometry]``, ``[[leaf]]``
    (leaf 1 first, the lowest), ``[contact]``, ``[test]`` and the optional ``[damping]``
    (``ratio`` [-] at ``frequency`` [Hz]; default DEFAULT_DAMPING_RATIO at DEFAULT_DAMPING_FREQUENCY).
    """

    youngs_modulus: float  # [Pa]
    poisson_ratio: float  # [-]
    density: float  # [kg/m^3]
    width: float  # [m]
    clamp_length: float  # [m]
    camber: float  # [m] free-state rise of leaf 1's mid-line at the centre above its tips
    leaves: tuple[Leaf, ...]
    friction: float  # [-] Coulomb coefficient between leaves
    preload: float  # [N]
    damping_ratio: float = None  # [-] structural damping ratio at damping_frequency ([damping] ratio)
    damping_frequency: float = None  # [Hz] frequency at which damping_ratio holds ([damping] frequency)
    damping_upper_frequency: float = None  # [Hz] upper end of the band of the damping ratio (0: mass-proportional)
    source: str = field(default="<memory>", compare=False)
    support_front: str = "roller"  # [supports] front: "roller", "pin" or "shackle"
    support_rear: str = "roller"  # [supports] rear
    shackle_length: float | None = None  # [m] pin-to-pin length of a shackle link
    shackle_angle: float = 0.0  # [deg] free-state angle of a shackle from the vertical, top pin outboard
    clamp_x: str = "held"  # [supports] clamp_x: the rig clamp's horizontal motion, "held" or "free"

    def __post_init__(self):
        if self.damping_ratio is None:
            object.__setattr__(self, "damping_ratio", DEFAULT_DAMPING_RATIO)
        if self.damping_frequency is None:
            object.__setattr__(self, "damping_frequency", DEFAULT_DAMPING_FREQUENCY)
        if self.damping_upper_frequency is None:
            object.__setattr__(self, "damping_upper_frequency", DEFAULT_DAMPING_UPPER_FREQUENCY)

    @property
    def damping_alpha(self) -> float:
        """Mass-proportional coefficient alpha [1/s] of the structural damping (``leafspring.fem.rig.damping``)."""
        return self.damping_coefficients[0]

    @property
    def damping_coefficients(self) -> tuple[float, float, float]:
        """(alpha [1/s], beta [s], tau [s]) of the frequency-range structural damping (``fem.rig.damping.band``)."""
        from .damping import band

        return band(self.damping_ratio, self.damping_frequency, self.damping_upper_frequency)

    def with_damping(self, ratio: float, frequency: float | None = None) -> "SpringSpec":
        """The spring with the structural damping ``ratio`` [-] at ``frequency`` [Hz] (default: unchanged).

        ``frequency`` is the band's lower end; the upper end stays unless the new lower end reaches it, when the
        band keeps its width ratio (upper / lower).
        """
        f1 = float(self.damping_frequency if frequency is None else frequency)
        f2 = self.damping_upper_frequency
        if f2 > 0 and f1 >= f2:
            f2 = f1 * f2 / self.damping_frequency
        return replace(self, damping_ratio=float(ratio), damping_frequency=f1, damping_upper_frequency=float(f2))

    @property
    def n_leaves(self) -> int:
        return len(self.leaves)

    @property
    def needs_full_model(self) -> bool:
        """True when the spring breaks the symmetric half model (asymmetry, own cambers, eyes, pins, shackles,
        profile tables, rebound leaves, polymer liners): it is then meshed whole (``fem.assembly.fullmesh``)."""
        return (any(lf.uses_new_keys for lf in self.leaves)
                or (self.support_front, self.support_rear) != ("roller", "roller"))

    def leaf_thickness(self, k: int, s):
        """Thickness [m] of leaf k at signed arc position ``s`` from the spring centre (front x < 0).

        Parabolic law per half, h = max(h0 sqrt(s_tip / l), h_tip) with that half's l = half length -
        clamp_length / 2 and h0 inside the clamp; a profile table is interpolated piecewise linearly.
        """
        import numpy as np

        lf = self.leaves[k]
        s = np.asarray(s, dtype=float)
        if lf.profile is not None:
            return np.interp(s, lf.profile[0], lf.profile[1])
        front, rear = lf.half_lengths
        half = np.where(s < 0.0, front, rear)
        l = half - 0.5 * self.clamp_length
        s_tip = half - np.abs(s)
        h = np.maximum(lf.center_thickness * np.sqrt(np.clip(s_tip, 0.0, None) / l), lf.tip_thickness)
        return np.where(s_tip >= l, lf.center_thickness, h)

    def leaf_width(self, k: int, s):
        """Width [m] of leaf k at signed arc position ``s`` (profile ``width`` or ``[geometry] width``)."""
        import numpy as np

        lf = self.leaves[k]
        s = np.asarray(s, dtype=float)
        if lf.profile is not None and lf.profile[2] is not None:
            return np.interp(s, lf.profile[0], lf.profile[2])
        return np.full_like(s, self.width)

    def half_free_length(self, k: int) -> float:
        """l of the thickness law for leaf k (0-based): (length - clamp_length) / 2 [m]."""
        return 0.5 * (self.leaves[k].length - self.clamp_length)

    def thickness(self, k: int, s_from_tip):
        """Thickness of leaf k at arc distance ``s_from_tip`` from its tip [m].

        h(s) = max(h0*sqrt(s/l), h_tip) outside the clamp, h0 inside it.
        """
        import numpy as np

        lf = self.leaves[k]
        l = self.half_free_length(k)
        s = np.asarray(s_from_tip, dtype=float)
        h = np.maximum(lf.center_thickness * np.sqrt(np.clip(s, 0.0, None) / l), lf.tip_thickness)
        return np.where(s >= l, lf.center_thickness, h)

    def with_friction(self, mu: float) -> "SpringSpec":
        return replace(self, friction=float(mu))

    def to_toml(self) -> str:
        """The spring as a spring-file text (round-trips through :func:`loads_spring`)."""
        lines = [
            "[material]",
            f"youngs_modulus = {self.youngs_modulus!r}",
            f"poisson_ratio = {self.poisson_ratio!r}",
            f"density = {self.density!r}",
            "",
            "[geometry]",
            f"width = {self.width!r}",
            f"clamp_length = {self.clamp_length!r}",
            f"camber = {self.camber!r}",
        ]
        for lf in self.leaves:
            if not lf.uses_new_keys:  # the reference keys only: the text (and the content hash) of old files
                lines += ["", "[[leaf]]", f"length = {lf.length!r}", f"center_thickness = {lf.center_thickness!r}",
                          f"tip_thickness = {lf.tip_thickness!r}"]
                if lf.liner_length > 0:
                    lines.append(f"liner_length = {lf.liner_length!r}")
            else:
                from .schema import leaf_toml

                lines += ["", *leaf_toml(lf)]
        if self.needs_full_model:
            from .schema import supports_toml

            lines += ["", *supports_toml(self)]
        lines += ["", "[contact]", f"friction = {self.friction!r}", "", "[damping]",
                  f"ratio = {self.damping_ratio!r}", f"frequency = {self.damping_frequency!r}",
                  f"upper_frequency = {self.damping_upper_frequency!r}",
                  "", "[test]", f"preload = {self.preload!r}", ""]
        return "\n".join(lines)

    def content_hash(self) -> str:
        """SHA-256 of the spring's physical content (not its file name): a cache key."""
        return hashlib.sha256(self.to_toml().encode()).hexdigest()[:16]


# Structural damping (material, clamp and liner joints; the inter-leaf friction is modelled apart) when a spring
# file has no [damping] table: logarithmic decrement 0.03 of steel bridges with high-resistance (preloaded)
# bolts, EN 1991-1-4:2005 Annex F, Table F.2 (xi = delta / 2 pi = 0.0048), taken at the frequency of the
# spring-on-clamp mode (about 50-60 Hz for the reference spring). An assumption for a leaf spring: no published
# figure for leaf springs alone was found; it is at the low (conservative) end of bolted-steel values.
DEFAULT_DAMPING_RATIO = 0.0048
DEFAULT_DAMPING_FREQUENCY = 50.0  # [Hz]
# The ratio holds from DEFAULT_DAMPING_FREQUENCY up to this frequency (``fem.rig.damping``): the band of the modes
# that the friction force's harmonics excite in a 2-15 Hz cyclic test, the spring-on-clamp mode at 56-61 Hz
# (impact test) up to the mode near 220 Hz that rings in the high-frequency loops (benchmarks/results/
# loop_ringing.md). Structural damping of bolted steel does not fall off as 1/f over that band.
DEFAULT_DAMPING_UPPER_FREQUENCY = 250.0  # [Hz]
DAMPING_RATIO_MAX = 0.2  # [-] above this the spring would not ring at all: not structural damping
DAMPING_FREQUENCY_MAX = 1000.0  # [Hz]

_SCHEMA = {
    "material": {"youngs_modulus", "poisson_ratio", "density"},
    "geometry": {"width", "clamp_length", "camber"},
    "contact": {"friction"},
    "test": {"preload"},
}
_OPTIONAL_SECTIONS = {"damping": {"ratio", "frequency", "upper_frequency"},
                      "supports": {"front", "rear", "shackle_length", "shackle_angle", "clamp_x"}}


def default_spring_path() -> Path:
    """Path of the shipped default spring (the reference parabolic spring)."""
    return Path(str(resources.files("leafspring") / "data" / "reference-spring.toml"))


def load_spring(path: str | Path | None = None, *, allow_unknown_keys: bool = False) -> SpringSpec:
    """Read and validate a spring file; ``None`` loads the shipped default spring.

    A key the format does not know (a typo such as ``liner_lenght``) is an error naming the nearest
    known key; ``allow_unknown_keys=True`` (CLI ``--allow-unknown-keys``) ignores it with a warning.

    Raises
    ------
    SpringFileError
        naming the file, key, offending value and the allowed range.
    """
    try:
        p = default_spring_path() if path is None else Path(path)
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise SpringFileError(f"{p}: spring file not found (give an existing TOML file, e.g. "
                              f"{default_spring_path()})") from None
    except UnicodeDecodeError:
        raise SpringFileError(f"{p}: not a UTF-8 text file; a spring file is TOML text") from None
    except (OSError, ValueError) as exc:  # a folder, no permission, a NUL in the name, ...
        reason = getattr(exc, "strerror", None) or str(exc)
        raise SpringFileError(f"{path}: cannot read the spring file ({reason}); give a readable TOML file") from None
    return loads_spring(text, source=str(p), allow_unknown_keys=allow_unknown_keys)


UNKNOWN_KEYS_OPT_OUT = "--allow-unknown-keys"  # the CLI option (and loader keyword) that lets unknown keys pass


def loads_spring(text: str, source: str = "<string>", *, allow_unknown_keys: bool = False) -> SpringSpec:
    """Validate spring-file text; see :func:`load_spring`."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SpringFileError(f"{source}: not valid TOML ({exc}); fix the syntax at that line") from None

    def fail(key, msg):
        raise SpringFileError(f"{source}: {key}: {msg}")

    def unknown(sect, key, known):
        """A key the format does not know: an error with the nearest known key, or a warning if allowed."""
        name = f"{sect}.{key}" if sect else key
        what = "key" if sect else "section or key"
        known = sorted(known)
        if allow_unknown_keys:
            warnings.warn(f"{source}: unknown {what} '{name}' ignored (known: {', '.join(known)})", stacklevel=4)
            return
        close = difflib.get_close_matches(str(key), known, n=1, cutoff=0.6)
        hint = f"did you mean '{close[0]}'?" if close else f"known: {', '.join(known)}"
        fail(name, f"unknown {what}; {hint} (to ignore unknown keys, give {UNKNOWN_KEYS_OPT_OUT} "
                   f"or allow_unknown_keys=True)")

    for key in data:
        if key not in _SCHEMA and key not in _OPTIONAL_SECTIONS and key != "leaf":
            unknown("", key, list(_SCHEMA) + list(_OPTIONAL_SECTIONS) + ["leaf"])

    def number(table, sect, key, *, positive=True, lo=None, hi=None, lo_open=False):
        name = f"{sect}.{key}"
        if key not in table:
            fail(name, "missing; add it (SI units, see the default spring file for its meaning)")
        v = table[key]
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            fail(name, f"value {v!r} has type {type(v).__name__}; a number is required")
        try:
            v = float(v)
        except OverflowError:
            fail(name, f"value {v!r} is too large")
        if not math.isfinite(v):
            fail(name, f"value {v!r} is not finite")
        if positive and not v > 0:
            fail(name, f"value {v!r} must be > 0")
        if lo is not None and (v < lo or (lo_open and v == lo)):
            fail(name, f"value {v!r} must be {'>' if lo_open else '>='} {lo}")
        if hi is not None and v >= hi:
            fail(name, f"value {v!r} must be < {hi}")
        return v

    sections = {}
    for sect, keys in _SCHEMA.items():
        if sect not in data:
            fail(f"[{sect}]", f"section missing; it must hold {', '.join(sorted(keys))}")
        tab = data[sect]
        if not isinstance(tab, dict):
            fail(f"[{sect}]", f"must be a table, found {type(tab).__name__}")
        for key in tab:
            if key not in keys:
                unknown(sect, key, keys)
        sections[sect] = tab

    m, g = sections["material"], sections["geometry"]
    E = number(m, "material", "youngs_modulus")
    nu = number(m, "material", "poisson_ratio", positive=False, lo=-1.0, hi=0.5, lo_open=True)
    rho = number(m, "material", "density")
    width = number(g, "geometry", "width")
    clamp = number(g, "geometry", "clamp_length")
    camber = number(g, "geometry", "camber", positive=False, lo=0.0)
    mu = number(sections["contact"], "contact", "friction", positive=False, lo=0.0)
    preload = number(sections["test"], "test", "preload")
    damp = data.get("damping", {})
    if not isinstance(damp, dict):
        fail("[damping]", f"must be a table, found {type(damp).__name__}")
    for key in damp:
        if key not in _OPTIONAL_SECTIONS["damping"]:
            unknown("damping", key, _OPTIONAL_SECTIONS["damping"])
    xi = (number(damp, "damping", "ratio", positive=False, lo=0.0, hi=DAMPING_RATIO_MAX) if "ratio" in damp
          else DEFAULT_DAMPING_RATIO)
    f_xi = (number(damp, "damping", "frequency", hi=DAMPING_FREQUENCY_MAX) if "frequency" in damp
            else DEFAULT_DAMPING_FREQUENCY)
    f_up = (number(damp, "damping", "upper_frequency", positive=False, lo=0.0, hi=DAMPING_FREQUENCY_MAX)
            if "upper_frequency" in damp else DEFAULT_DAMPING_UPPER_FREQUENCY)
    if 0.0 < f_up <= f_xi:
        fail("damping.upper_frequency", f"value {f_up!r} is not above damping.frequency {f_xi!r}; give the "
                                        f"band's upper end above its lower end, or 0 for mass-proportional damping")

    raw_leaves = data.get("leaf")
    if raw_leaves is None:
        fail("[[leaf]]", "no leaves; add at least one [[leaf]] table (leaf 1 = main leaf, lowest)")
    if not isinstance(raw_leaves, list) or not all(isinstance(t, dict) for t in raw_leaves):
        fail("[[leaf]]", "must be an array of tables ([[leaf]] ... [[leaf]])")
    if not raw_leaves:
        fail("[[leaf]]", "no leaves; add at least one [[leaf]] table (leaf 1 = main leaf, lowest)")
    from .schema import parse_leaves, parse_supports

    leaves = parse_leaves(raw_leaves, clamp, camber, width, number, fail, source, unknown)
    supports = parse_supports(data.get("supports"), number, fail, source, unknown)
    for i, lf in enumerate(leaves):
        if lf.liner_friction is not None and lf.liner_friction > 0 and mu == 0:
            # the liner's friction is a factor liner_friction / friction on the contact's friction law
            fail(f"leaf[{i + 1}].liner_friction", f"value {lf.liner_friction!r} with contact.friction = 0: a liner "
                                                  f"friction needs a nonzero [contact] friction (give e.g. 0.3)")
    return SpringSpec(E, nu, rho, width, clamp, camber, tuple(leaves), mu, preload, xi, f_xi, f_up, source=source,
                      **supports)
