"""Spring files: TOML in, a validated frozen :class:`SpringSpec` out.

The keys, meanings and units are those of the shipped default spring
(``leafspring/data/reference-spring.toml``): SI units throughout, x along the
spring with 0 at the centre, y up, leaf 1 the main (lowest) leaf whose tips rest
on rollers, displacement = downward motion of the centre clamp, force = actuator
force on the clamp, positive pushing down.

Every error names the file, the key, the value found and what is allowed, so
a user can fix the file without reading this code.
"""
from __future__ import annotations

import hashlib
import logging
import math
import tomllib
import warnings
from dataclasses import dataclass, field, replace
from importlib import resources
from pathlib import Path

log = logging.getLogger(__name__)

__all__ = ["SpringSpec", "Leaf", "SpringFileError", "load_spring", "default_spring_path", "loads_spring"]


class SpringFileError(ValueError):
    """A spring file is malformed or physically impossible; the message says where and how to fix it."""


@dataclass(frozen=True)
class Leaf:
    """One leaf. Lengths along the arc, tip to tip [m]; thicknesses [m]."""

    length: float
    center_thickness: float
    tip_thickness: float
    liner_length: float = 0.0  # [m] liner pad under each tip (leaves 2..); 0 = no liner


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

    def __post_init__(self):
        if self.damping_ratio is None:
            object.__setattr__(self, "damping_ratio", DEFAULT_DAMPING_RATIO)
        if self.damping_frequency is None:
            object.__setattr__(self, "damping_frequency", DEFAULT_DAMPING_FREQUENCY)
        if self.damping_upper_frequency is None:
            object.__setattr__(self, "damping_upper_frequency", DEFAULT_DAMPING_UPPER_FREQUENCY)

    @property
    def damping_alpha(self) -> float:
        """Mass-proportional coefficient alpha [1/s] of the structural damping (``leafspring.fem.damping``)."""
        return self.damping_coefficients[0]

    @property
    def damping_coefficients(self) -> tuple[float, float, float]:
        """(alpha [1/s], beta [s], tau [s]) of the frequency-range structural damping (``fem.damping.band``)."""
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
            lines += ["", "[[leaf]]", f"length = {lf.length!r}", f"center_thickness = {lf.center_thickness!r}",
                      f"tip_thickness = {lf.tip_thickness!r}"]
            if lf.liner_length > 0:
                lines.append(f"liner_length = {lf.liner_length!r}")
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
# The ratio holds from DEFAULT_DAMPING_FREQUENCY up to this frequency (``fem.damping``): the band of the modes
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
_OPTIONAL_SECTIONS = {"damping": {"ratio", "frequency", "upper_frequency"}}
_LEAF_KEYS = {"length", "center_thickness", "tip_thickness"}
_LEAF_OPTIONAL = {"liner_length"}


def default_spring_path() -> Path:
    """Path of the shipped default spring (the reference parabolic spring)."""
    return Path(str(resources.files("leafspring") / "data" / "reference-spring.toml"))


def load_spring(path: str | Path | None = None) -> SpringSpec:
    """Read and validate a spring file; ``None`` loads the shipped default spring.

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
    return loads_spring(text, source=str(p))


def loads_spring(text: str, source: str = "<string>") -> SpringSpec:
    """Validate spring-file text; see :func:`load_spring`."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SpringFileError(f"{source}: not valid TOML ({exc}); fix the syntax at that line") from None

    def fail(key, msg):
        raise SpringFileError(f"{source}: {key}: {msg}")

    for key in data:
        if key not in _SCHEMA and key not in _OPTIONAL_SECTIONS and key != "leaf":
            warnings.warn(f"{source}: unknown section or key '{key}' ignored (known: "
                          f"{', '.join(sorted(list(_SCHEMA) + list(_OPTIONAL_SECTIONS) + ['leaf']))})", stacklevel=2)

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
                warnings.warn(f"{source}: unknown key '{sect}.{key}' ignored (known: {', '.join(sorted(keys))})",
                              stacklevel=2)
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
            warnings.warn(f"{source}: unknown key 'damping.{key}' ignored (known: "
                          f"{', '.join(sorted(_OPTIONAL_SECTIONS['damping']))})", stacklevel=2)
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
    leaves = []
    for i, t in enumerate(raw_leaves):
        sect = f"leaf[{i + 1}]"
        for key in t:
            if key not in _LEAF_KEYS | _LEAF_OPTIONAL:
                warnings.warn(f"{source}: unknown key '{sect}.{key}' ignored (known: "
                              f"{', '.join(sorted(_LEAF_KEYS | _LEAF_OPTIONAL))})", stacklevel=2)
        L = number(t, sect, "length")
        h0 = number(t, sect, "center_thickness")
        ht = number(t, sect, "tip_thickness")
        liner = number(t, sect, "liner_length", positive=False, lo=0.0) if "liner_length" in t else 0.0
        if ht > h0:
            fail(f"{sect}.tip_thickness", f"value {ht!r} is above center_thickness {h0!r}; "
                                          f"a parabolic leaf tapers, so it must be <= {h0!r}")
        if L <= clamp:
            fail(f"{sect}.length", f"value {L!r} must exceed geometry.clamp_length {clamp!r}")
        half_free = 0.5 * (L - clamp)
        if liner > half_free:
            fail(f"{sect}.liner_length", f"value {liner!r} is longer than the half-leaf outside the clamp "
                                         f"({half_free!r} m); allowed range 0 <= liner_length <= {half_free!r}")
        if i == 0 and liner > 0:
            warnings.warn(f"{source}: leaf[1].liner_length ignored: leaf 1 is the lowest leaf, liners sit "
                          f"under the tips of the leaves above it", stacklevel=2)
            liner = 0.0
        if i > 0 and L >= leaves[-1].length:
            fail(f"{sect}.length", f"value {L!r} is not shorter than the leaf below it "
                                   f"(leaf[{i}].length = {leaves[-1].length!r}); leaves must get shorter upward")
        leaves.append(Leaf(L, h0, ht, liner))

    if camber > 0:
        limit = leaves[0].length / math.pi  # a half circle: the largest rise an arc of that length can have
        if camber >= limit:
            fail("geometry.camber", f"value {camber!r} is too large for leaf 1's length "
                                    f"{leaves[0].length!r}; a circular arc of that length needs camber < {limit:.4g}")
    return SpringSpec(E, nu, rho, width, clamp, camber, tuple(leaves), mu, preload, xi, f_xi, f_up, source=source)
