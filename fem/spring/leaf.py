"""The spring file's error and its leaf: :class:`SpringFileError` and the validated :class:`Leaf` that
``fem.spring.schema`` builds from each ``[[leaf]]`` table (below the loader, so the schema needs nothing above it)."""
from __future__ import annotations

from dataclasses import dataclass


class SpringFileError(ValueError):
    """A spring file is malformed or physically impossible; the message says where and how to fix it."""


@dataclass(frozen=True)
class Leaf:
    """One leaf. Lengths along the arc, tip to tip [m]; thicknesses [m].

    The optional fields (issue 16; ``None`` / 0 = the reference idealisation) are those of the spring file:
    ``kind`` ("main", "graduated", "rebound", "helper"), ``front_length`` / ``rear_length`` [m] (arc length
    from the spring centre to the front tip, x < 0, and to the rear tip), ``profile`` (``(s, thickness,
    width)`` tuples [m], piecewise linear, s from the spring centre, front tip first; ``width`` may be None),
    ``free_camber`` [m], ``eye_diameter`` [m] (main leaf), ``liner_thickness`` [m], ``liner_modulus`` [Pa],
    ``liner_friction`` [-]. For a profile leaf ``center_thickness`` and ``tip_thickness`` are the table's
    values at s = 0 and its thinner end.
    """

    length: float
    center_thickness: float
    tip_thickness: float
    liner_length: float = 0.0  # [m] liner pad under each tip (leaves 2..); 0 = no liner
    kind: str = "graduated"
    front_length: float | None = None
    rear_length: float | None = None
    profile: tuple | None = None
    free_camber: float | None = None
    eye_diameter: float = 0.0
    liner_thickness: float | None = None
    liner_modulus: float | None = None
    liner_friction: float | None = None

    @property
    def half_lengths(self) -> tuple[float, float]:
        """(front, rear) arc lengths from the spring centre to the tips [m]."""
        if self.front_length is None:
            return 0.5 * self.length, 0.5 * self.length
        return self.front_length, self.rear_length

    @property
    def uses_new_keys(self) -> bool:
        """True when the leaf leaves the reference idealisation (symmetric, parabolic, concentric, bonded liner)."""
        return (self.kind in ("rebound", "helper") or self.front_length is not None or self.profile is not None
                or self.free_camber is not None or self.eye_diameter > 0 or self.liner_thickness is not None
                or self.liner_modulus is not None or self.liner_friction is not None)
