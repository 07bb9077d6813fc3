"""leafspring.fem.surfaces: stiffness and damping surfaces over an amplitude x frequency grid.

The package owns the surfaces' file format and its reader (this module), the resumable sweep that writes them
(:mod:`~leafspring.fem.surfaces.sweep`), their plots (:mod:`~leafspring.fem.surfaces.plots`) and an analytic
stand-in point function (:mod:`~leafspring.fem.surfaces.synthetic`). It may import the rig protocols and
everything below them; the ride and the diagnosis import it. This module itself imports nothing of the FE,
so the ride reads surfaces without loading the solver.

The file format and its reader:

:func:`load` reads a sweep's ``surfaces.csv`` (and ``surfaces.json``) back as a frozen
:class:`Surfaces` with interpolators ``k1(A, f)`` [N/m] and ``c1(A, f)`` [N s/m], the inputs of the
vehicle model (paper section "Vehicle model": k_1 and c_1 depend on the amplitude and frequency of
the spring's displacement, taken from Fig. 15). The sweep that writes these files is
:func:`leafspring.fem.surfaces.sweep.run_sweep`; its plots are :mod:`leafspring.fem.surfaces.plots`.

``surfaces.csv`` has one row per grid point, amplitude-major (all frequencies of the first amplitude
first), with the columns of :data:`CSV_COLUMNS` (meanings in :data:`COLUMN_DOC`); ``amplitude_m`` and
``frequency_Hz`` are the *commanded* grid values, ``measured_amplitude_m`` the x0 measured on the loop.
"""
from __future__ import annotations

import csv
import json
import logging
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

log = logging.getLogger(__name__)

__all__ = ["CSV_COLUMNS", "POINT_COLUMNS", "COLUMN_DOC", "Surfaces", "load", "SweepError"]

#: Columns of ``surfaces.csv``, in order (units in the names; see :mod:`leafspring.fem.metrics.loops` for definitions).
CSV_COLUMNS = (
    "amplitude_m", "frequency_Hz", "measured_amplitude_m", "force_amplitude_N", "loop_energy_J",
    "stiffness_N_per_m", "damping_D", "loss_factor", "equivalent_viscous_N_s_per_m", "damping_ratio",
    "energy_balance_error", "cycles", "steady", "cycle_scatter",
)
#: Columns a point function returns (its ``amplitude_m`` is the measured x0 -> ``measured_amplitude_m``).
POINT_COLUMNS = CSV_COLUMNS[3:]
#: Meaning and source of every surfaces.csv column (copied into surfaces.json).
COLUMN_DOC = {
    "amplitude_m": "commanded displacement amplitude A of x = x_pre + A sin(2 pi f t) [m] (paper eq. 1)",
    "frequency_Hz": "commanded frequency f [Hz] (paper eq. 1)",
    "measured_amplitude_m": "x0 = half peak-to-peak displacement of the steady loop [m]",
    "force_amplitude_N": "F0 = half peak-to-peak force of the steady loop [N]",
    "loop_energy_J": "E = closed-loop integral of F dx, energy dissipated per cycle [J] (Berg 1998)",
    "stiffness_N_per_m": "S = F0/x0 [N/m] (paper eq. 2); k1 of the vehicle model",
    "damping_D": "D = E/(F0 x0) [-] (paper eq. 3, Berg 1998)",
    "loss_factor": "D/pi [-]",
    "equivalent_viscous_N_s_per_m": "c_eq = E/(pi omega x0^2) [N s/m]; c1 of the vehicle model",
    "damping_ratio": "xi = c_eq/(2 sqrt(S m)), m = preload/g [-] (paper eq. 9)",
    "energy_balance_error": "relative energy-balance error of the explicit run [-]",
    "cycles": "cycles run [-]",
    "steady": "cycle-to-cycle change of S and D below 1 % (true) or cycle limit reached (false)",
    # the flat layout's module name (an alias now): this text goes into every surfaces.json, which stays byte for
    # byte as before the sub-package layout until the aliases go (then: fem.metrics.loops.cycle_scatter)
    "cycle_scatter": "larger relative change of S and D between the last two cycles [-] (fem.loops.cycle_scatter); "
                     "steady when below 0.01",
}
_AXIS_UNITS = {"amplitude": "m", "frequency": "Hz"}


class SweepError(RuntimeError):
    """A sweep output is incomplete or inconsistent; the message says which file and point.

    Raised by the sweep engine (:mod:`leafspring.fem.surfaces.sweep`); defined with the format it writes."""


# --------------------------------------------------------------------------------------------
# Reading surfaces back: Surfaces and load()
# --------------------------------------------------------------------------------------------

def _readonly(a) -> np.ndarray:
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class Surfaces:
    """Spring surfaces on a regular amplitude x frequency grid, with bilinear interpolators.

    Attributes
    ----------
    amplitudes : ndarray, shape (n_A,), [m]
        Commanded amplitudes of the grid, increasing.
    frequencies : ndarray, shape (n_f,), [Hz]
        Commanded frequencies of the grid, increasing.
    grids : dict[str, ndarray of shape (n_A, n_f)]
        Every numeric column of ``surfaces.csv`` on the grid (``steady`` as 0/1).
    extrapolate : bool
        Default for the interpolators: False raises ValueError outside the grid, True
        clamps (A, f) to the grid's edge, i.e. holds the edge value constant. Clamping,
        not linear extrapolation, is the chosen rule: a linearly extrapolated stiffness
        or damping can turn negative, which no spring has.
    metadata : dict
        ``surfaces.json`` of the sweep if it was found next to the CSV, else ``{}``.
    source : str
        The CSV read.

    Notes
    -----
    Interpolation is bilinear (scipy ``RegularGridInterpolator``, method "linear") in
    (A [m], f [Hz]); it reproduces the grid values exactly at the nodes.
    """

    amplitudes: np.ndarray
    frequencies: np.ndarray
    grids: dict = field(repr=False)
    extrapolate: bool = False
    metadata: dict = field(default_factory=dict, repr=False)
    source: str = "<memory>"

    # -- interpolation ----------------------------------------------------------------------
    def interpolate(self, name: str, amplitude, frequency, extrapolate: bool | None = None):
        """Bilinear interpolation of column ``name`` at (amplitude [m], frequency [Hz]).

        ``amplitude`` and ``frequency`` broadcast against each other; the result has the
        broadcast shape (a float for two scalars).

        Raises
        ------
        ValueError
            outside the grid (unless ``extrapolate``), naming the value, the axis and the range.
        KeyError
            for an unknown column name.
        """
        if name not in self.grids:
            raise KeyError(f"{self.source}: no column {name!r}; known: {', '.join(self.grids)}")
        extrapolate = self.extrapolate if extrapolate is None else bool(extrapolate)
        A, f = np.broadcast_arrays(np.asarray(amplitude, dtype=float), np.asarray(frequency, dtype=float))
        scalar = A.ndim == 0
        pts = []
        for axis, values, nodes in (("amplitude", A, self.amplitudes), ("frequency", f, self.frequencies)):
            lo, hi = float(nodes[0]), float(nodes[-1])
            if not np.all(np.isfinite(values)):
                bad = values[~np.isfinite(values)].ravel()[0]
                raise ValueError(f"{axis} {float(bad)!r} {_AXIS_UNITS[axis]} is not finite")
            if extrapolate:
                values = np.clip(values, lo, hi)
            else:
                out = (values < lo) | (values > hi)
                if np.any(out):
                    bad = float(values[out].ravel()[0])
                    n = int(np.count_nonzero(out))
                    raise ValueError(
                        f"{axis} {bad!r} {_AXIS_UNITS[axis]} is outside the grid of {self.source}: "
                        f"{axis} range [{lo!r}, {hi!r}] {_AXIS_UNITS[axis]}"
                        + (f" ({n} values outside)" if n > 1 else "")
                        + "; pass extrapolate=True to hold the edge value")
            pts.append(values)
        interp = self._interpolator(name)
        out = interp(np.stack([p.ravel() for p in pts], axis=-1)).reshape(A.shape)
        return float(out) if scalar else out

    def k1(self, amplitude, frequency, extrapolate: bool | None = None):
        """Dynamic stiffness S = F0/x0 [N/m] (paper eq. 2) at (amplitude [m], frequency [Hz])."""
        return self.interpolate("stiffness_N_per_m", amplitude, frequency, extrapolate)

    def c1(self, amplitude, frequency, extrapolate: bool | None = None):
        """Equivalent viscous damping c_eq = E/(pi*omega*x0^2) [N s/m] at (amplitude [m], frequency [Hz])."""
        return self.interpolate("equivalent_viscous_N_s_per_m", amplitude, frequency, extrapolate)

    @property
    def mean_k1(self) -> float:
        """Grid average of S [N/m]: the constant stiffness of a linear vehicle model (paper: "found from averaging")."""
        return float(np.mean(self.grids["stiffness_N_per_m"]))

    @property
    def mean_c1(self) -> float:
        """Grid average of c_eq [N s/m]: the constant damping of a linear vehicle model."""
        return float(np.mean(self.grids["equivalent_viscous_N_s_per_m"]))

    def _interpolator(self, name):
        cache = self.__dict__.setdefault("_interp_cache", {})
        if name not in cache:
            from scipy.interpolate import RegularGridInterpolator

            axes, values = [], self.grids[name]
            for i, nodes in enumerate((self.amplitudes, self.frequencies)):
                if nodes.size == 1:
                    # RegularGridInterpolator needs 2 nodes per axis; a single-node axis is padded
                    # with a copy (constant along it). Only the node itself is inside the grid.
                    nodes = np.array([nodes[0], nodes[0] + 1.0])
                    values = np.concatenate([values, values], axis=i)
                axes.append(nodes)
            cache[name] = RegularGridInterpolator(tuple(axes), values, method="linear", bounds_error=False,
                                                  fill_value=None)
        return cache[name]


def load(path, *, extrapolate: bool = False) -> Surfaces:
    """Read a sweep's surfaces.

    Parameters
    ----------
    path : str or Path
        A sweep output folder (holding ``surfaces.csv``) or the ``surfaces.csv`` itself.
    extrapolate : bool
        Default of the interpolators outside the grid: False raises ValueError, True clamps to
        the grid's edge (see :class:`Surfaces`).

    Returns
    -------
    Surfaces

    Raises
    ------
    FileNotFoundError
        if there is no ``surfaces.csv`` at ``path``.
    ValueError
        if the CSV lacks columns or is not a complete regular grid (names the missing point).
    """
    p = Path(path)
    csv_path = p / "surfaces.csv" if p.is_dir() else p
    if not csv_path.is_file():
        raise FileNotFoundError(f"{csv_path}: no surfaces.csv here (give a sweep output folder or its surfaces.csv)")
    with open(csv_path, newline="") as fh:
        reader = csv.DictReader(fh)
        header = reader.fieldnames or []
        missing = [c for c in ("amplitude_m", "frequency_Hz", "stiffness_N_per_m", "equivalent_viscous_N_s_per_m")
                   if c not in header]
        if missing:
            raise ValueError(f"{csv_path}: columns {missing} missing (found {header}); expected {list(CSV_COLUMNS)}")
        rows = list(reader)
    if not rows:
        raise ValueError(f"{csv_path}: no data rows")

    def num(v):
        s = v.strip().lower()
        if s in ("true", "false"):
            return 1.0 if s == "true" else 0.0
        return float(s) if s not in ("", "none", "null") else math.nan

    cols = {c: np.array([num(r[c]) for r in rows]) for c in header}
    amps = np.unique(cols["amplitude_m"])
    freqs = np.unique(cols["frequency_Hz"])
    ia = np.searchsorted(amps, cols["amplitude_m"])
    jf = np.searchsorted(freqs, cols["frequency_Hz"])
    seen = np.zeros((amps.size, freqs.size), dtype=int)
    np.add.at(seen, (ia, jf), 1)
    if np.any(seen != 1):
        i, j = np.argwhere(seen != 1)[0]
        what = "missing" if seen[i, j] == 0 else f"present {seen[i, j]} times"
        raise ValueError(f"{csv_path}: not a complete regular grid: point amplitude_m={float(amps[i])!r}, "
                         f"frequency_Hz={float(freqs[j])!r} is {what}")
    grids = {}
    for c in header:
        g = np.empty((amps.size, freqs.size))
        g[ia, jf] = cols[c]
        grids[c] = _readonly(g)
    meta_path = csv_path.with_name("surfaces.json")
    metadata = {}
    if meta_path.is_file():
        try:
            metadata = json.loads(meta_path.read_text())
        except json.JSONDecodeError as exc:
            log.warning("%s: unreadable (%s); metadata left empty", meta_path, exc)
    return Surfaces(_readonly(amps), _readonly(freqs), grids, bool(extrapolate), metadata, str(csv_path))
