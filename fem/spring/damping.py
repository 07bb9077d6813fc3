"""What the spring file's ``[damping]`` table means: the coefficients of its frequency-range damping
(:func:`band`), which :class:`~leafspring.fem.spring.SpringSpec` exposes as ``damping_coefficients``. The
model, its reasons and how the runs apply it: ``leafspring.fem.rig.damping``.
"""
from __future__ import annotations

import numpy as np

__all__ = ["band", "FILTER_CORNER_FACTOR"]

FILTER_CORNER_FACTOR = 2.0  # corner of the beta term's low-pass an octave above the band's top: the top mode
# keeps 80 % of the unfiltered term, the mesh's fast modes (> 10 kHz) about 1 % of it


def _shape(f, fc):
    """Ratio per unit coefficient of the two terms at f [Hz]: (mass term 1/f, filtered beta term f/(1+(f/fc)^2))."""
    f = np.asarray(f, dtype=float)
    return 1.0 / f, f / (1.0 + (f / fc) ** 2)


def band(ratio: float, frequency: float, upper_frequency: float) -> tuple[float, float, float]:
    """Coefficients (alpha [1/s], beta [s], tau [s]) of a damping ratio ``ratio`` over a band of frequencies.

    xi(f) = A / f + B f / (1 + (f / f_c)^2): a mass-proportional term (alpha = 4 pi A) and a stiffness-proportional
    term (beta = B / pi) whose deformation rates pass a first-order low-pass of corner f_c = FILTER_CORNER_FACTOR x
    ``upper_frequency`` (tau = 1 / (2 pi f_c)). A and B make xi = ``ratio`` at both ends of the band,
    ``frequency`` and ``upper_frequency`` [Hz]; between them xi dips to about 0.8 x ratio for a 1:5 band, above
    it falls off (fast modes are not damped, so the step is not cut). ``upper_frequency`` = 0: the
    mass-proportional term alone (xi = ratio x frequency / f). ``ratio`` = 0: all zero.
    """
    if ratio <= 0.0:
        return 0.0, 0.0, 0.0
    if upper_frequency <= 0.0:
        return 4.0 * np.pi * ratio * frequency, 0.0, 0.0
    fc = FILTER_CORNER_FACTOR * upper_frequency
    m1, k1 = _shape(frequency, fc)
    m2, k2 = _shape(upper_frequency, fc)
    A, B = np.linalg.solve([[m1, k1], [m2, k2]], [ratio, ratio])
    return float(4.0 * np.pi * A), float(B / np.pi), float(1.0 / (2.0 * np.pi * fc))
