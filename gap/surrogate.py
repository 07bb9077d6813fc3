"""A fast 1-D surrogate of the leaf spring on the rig, fitted to (cached) FE runs.

Why a surrogate: one FE cyclic point costs seconds, and ranking eight candidate effects by
cross-validated fits over a campaign needs thousands of model evaluations. The surrogate
runs a whole campaign in milliseconds, so it carries every fit; it is itself fitted to the
FE records of the campaign's tests, and its error against the FE is reported
(:func:`surrogate_error`). Diagnosis only uses *differences* of surrogate predictions
(effect on minus effect off) added to the FE prediction, so the surrogate's own error
cancels to first order (see :mod:`leafspring.gap.diagnose`).

Model (all SI): clamp force

    F = m x'' + c x' + F_el(x) + sum_i z_i,      F_el = k1 x + k2 x^2 + k3 x^3,

with Iwan friction elements z_i (stiffness k_stick/N, slip limit mu(v) g A_i max(F_el, 0)),
i.e. the classic leaf-spring envelope F_load ~ (1 + mu g) F_el, F_unload ~ (1 - mu g) F_el
(Fancher, Ervin, MacAdam, Winkler, UMTRI-80-11, 1980) with stick stiffness at the reversals.
A series Kelvin element (k_b, c_b) and extra mass/damping are physical options used by the
effect library.
"""
from __future__ import annotations

import logging
from dataclasses import asdict, dataclass, fields, replace

import numpy as np

from . import _kernels as K

log = logging.getLogger(__name__)

__all__ = ["Surrogate", "Record", "HAMMER_PEAK", "HAMMER_DURATION", "IMPACT_DURATION", "fit_surrogate",
           "surrogate_error", "kelvin_deflection"]

HAMMER_PEAK = 5000.0  # N, half-sine hammer pulse peak (as fem.rig.HAMMER_PEAK)
HAMMER_DURATION = 1.0e-3  # s, default hammer contact time (as fem.rig.HAMMER_DURATION)
HAMMER_TIME = 0.0  # s, the blow starts the record (as fem.rig.impact_test)
IMPACT_DURATION = 0.25  # s, impact record length: many periods of the ~50-100 Hz first mode
IMPACT_RATE = 10000.0  # Hz, impact sampling rate
STATIC_STEPS = 400  # samples per static branch: smooth enough for tangent-stiffness features
SAMPLES_PER_CYCLE = 200  # cyclic sampling: resolves the reversal zones and the 5th harmonic well
HOLD_TIME = 0.05  # s of preload hold written before the cycles


@dataclass(frozen=True)
class Record:
    """A rig record from a model. ``kind`` static/cyclic: time, displacement, force;
    impact: time, acceleration, hammer_force (arrays shape (n,), SI)."""

    kind: str
    time: np.ndarray
    displacement: np.ndarray | None = None
    force: np.ndarray | None = None
    acceleration: np.ndarray | None = None
    hammer_force: np.ndarray | None = None
    branch: np.ndarray | None = None


@dataclass(frozen=True)
class Surrogate:
    """Parameters of the 1-D surrogate (see module docstring); frozen, use ``replace``."""

    k1: float  # N/m, linear backbone stiffness
    k2: float = 0.0  # N/m^2
    k3: float = 0.0  # N/m^3
    k_stick: float = 0.0  # N/m, stick stiffness of the friction elements
    friction_gain: float = 0.25  # g: full-slip friction = mu g F_el
    mu_static: float = 0.3  # mu_s (= mu_k for Coulomb friction)
    mu_kinetic: float = 0.3
    v_stribeck: float = 0.0  # m/s; 0 = plain Coulomb (mu = mu_s)
    mass: float = 20.0  # kg effective mass at the clamp
    damping: float = 0.0  # N s/m parallel viscous
    series_stiffness: float = 0.0  # N/m; 0 = no series element
    series_damping: float = 0.0  # N s/m of the series Kelvin element

    @classmethod
    def from_spring(cls, spec) -> "Surrogate":
        """A prior from the spring's geometry (used before any FE run is available).

        Stiffness of a parabolic leaf h = h0 sqrt(s/l) loaded as two cantilevers of length l
        carrying F/2 each: k = E b h0^3 / (4 l^3) (twice as soft as a uniform leaf, Roark 8th
        ed. Table 8.1 integrated for I ~ s^1.5); leaves in parallel. Effective mass: a third
        of the leaves' mass (cantilever tip-mass equivalent ~ 0.24 m plus the clamp zone).
        """
        if spec.needs_full_model:
            return cls._from_whole_spring(spec)
        E, b = spec.youngs_modulus, spec.width
        k = 0.0
        mass = 0.0
        for i, lf in enumerate(spec.leaves):
            l = spec.half_free_length(i)
            k += E * b * lf.center_thickness ** 3 / (4.0 * l ** 3)
            s = np.linspace(0.0, l, 200)
            mass += spec.density * b * (2 * np.trapezoid(spec.thickness(i, s), s)
                                        + spec.clamp_length * lf.center_thickness)
        return cls._beam_prior(spec, k, mass)

    @classmethod
    def _beam_prior(cls, spec, k, mass) -> "Surrogate":
        """The prior from a beam-theory stiffness ``k`` and the leaves' ``mass``: stuck 1.5 k, the spring's mu,
        a third of the mass."""
        return cls(k1=k, k_stick=1.5 * k, friction_gain=0.25, mu_static=spec.friction,
                   mu_kinetic=spec.friction, mass=mass / 3.0)

    @classmethod
    def _from_whole_spring(cls, spec) -> "Surrogate":
        """The same beam-theory prior for a spring meshed whole (``spec.needs_full_model``): each leaf's two
        halves, each with its own length and thickness law or profile table (``spec.leaf_thickness``,
        ``leaf_width``), are cantilevers from the clamp edge carrying a tip force; their tip compliances
        c = int_0^l u^2 / (E I(u)) du (u from the tip, I = w h^3 / 12) add as springs in parallel, leaves in
        parallel. For the symmetric parabolic leaf this is the closed form of :meth:`from_spring` (up to the
        tip clipping the closed form ignores). Eyes, shackles and pins are left out: a starting point, not a
        model. Mass: a third of the leaves' mass, as there."""
        E = spec.youngs_modulus
        k = mass = 0.0
        for i, lf in enumerate(spec.leaves):
            front, rear = lf.half_lengths
            for sign, half in ((-1.0, front), (1.0, rear)):
                l = half - 0.5 * spec.clamp_length
                if l <= 0.0:
                    continue
                u = np.linspace(0.0, l, 401)
                pos = sign * (half - u)
                inertia = spec.leaf_width(i, pos) * spec.leaf_thickness(i, pos) ** 3 / 12.0
                k += 1.0 / np.trapezoid(u ** 2 / (E * inertia), u)
            s = np.linspace(-front, rear, 801)
            mass += spec.density * np.trapezoid(spec.leaf_width(i, s) * spec.leaf_thickness(i, s), s)
        return cls._beam_prior(spec, k, mass)

    # ---- parameter vector for the kernels ------------------------------------------
    def vector(self) -> np.ndarray:
        return np.array([self.k1, self.k2, self.k3, self.k_stick, self.friction_gain, self.mu_static,
                         self.mu_kinetic, self.v_stribeck, self.mass, self.damping, self.series_stiffness,
                         self.series_damping], dtype=np.float64)

    def with_friction(self, mu: float) -> "Surrogate":
        return replace(self, mu_static=float(mu), mu_kinetic=float(mu), v_stribeck=0.0)

    # ---- drivers ---------------------------------------------------------------------
    def preload_state(self, preload: float):
        """Friction state and spring deflection after quasi-static loading 0 -> preload."""
        p = self.vector()
        z = np.zeros(K.N_ELEM)
        dx = max(preload / max(self.k1, 1.0) / 2000.0, 1e-8)
        nmax = 20000
        ox, of = np.empty(nmax), np.empty(nmax)
        n = K.static_path(p, K.SHARES, np.array([preload]), dx, z, ox, of, 0.0)
        # interpolate the last step to hit the preload exactly (bisection-free: linear within dx)
        return z, float(ox[n - 1]), (ox[:n], of[:n])

    def force(self, x, t, z=None) -> np.ndarray:
        """Clamp force along a prescribed displacement history x(t) (shape (n,), [m], [s]) from z."""
        x = np.asarray(x, float)
        t = np.asarray(t, float)
        v = np.gradient(x, t)
        a = np.gradient(v, t)
        p = self.vector()
        z = np.zeros(K.N_ELEM) if z is None else z
        out = np.empty_like(x)
        K.hysteretic_force(x, v, p, K.SHARES, z, out, 0.0)
        return out + self.mass * a + self.damping * v

    def static_test(self, preload: float) -> Record:
        """Load 0 -> 1.5 P, unload -> 0.3 P, reload -> P (quasi-static), like ``fem.rig.static_test``."""
        p = self.vector()
        z = np.zeros(K.N_ELEM)
        targets = np.array([1.5, 0.3, 1.0]) * preload
        dx = 1.5 * preload / max(self.k1, 1.0) / STATIC_STEPS
        nmax = 40 * STATIC_STEPS
        ox, of = np.empty(nmax), np.empty(nmax)
        n = K.static_path(p, K.SHARES, targets, dx, z, ox, of, 0.0)
        x, f = ox[:n], of[:n]
        d = np.sign(np.diff(x, prepend=0.0))
        turns = np.cumsum(np.abs(np.diff(d, prepend=d[0])) > 0)
        branch = np.array(["load", "unload", "reload"])[np.clip(turns, 0, 2)]
        # a slow test: 100 s per full stroke, time uniform in path length
        t = np.concatenate([[0.0], np.cumsum(np.abs(np.diff(x)))]) / (np.ptp(x) + 1e-12) * 100.0 + 1e-3
        if self.series_stiffness > 0:
            x = x + f / self.series_stiffness
        return Record("static", t, displacement=x, force=f, branch=branch)

    def cyclic_test(self, preload: float, amplitude: float, frequency: float, max_cycles: int = 6,
                    samples_per_cycle: int = SAMPLES_PER_CYCLE) -> Record:
        """Hold the preload, then x = x_P + A sin(2 pi f t) for ``max_cycles`` cycles (force record).

        A series element, if any, adds its deflection F/k_b to the displacement channel (see
        :mod:`leafspring.gap.effects` for the convention).
        """
        z, x_p, _ = self.preload_state(preload)
        dt = 1.0 / (frequency * samples_per_cycle)
        n_hold = max(int(HOLD_TIME / dt), 2)
        n_cyc = max_cycles * samples_per_cycle + 1
        t = np.arange(n_hold + n_cyc) * dt
        x = np.full(t.size, x_p)
        tc = t[n_hold:] - t[n_hold]
        x[n_hold:] = x_p + amplitude * np.sin(2 * np.pi * frequency * tc)
        # force: hysteretic part continues from the preload state; inertia from the analytic x''
        p = self.vector()
        v = np.zeros_like(x)
        a = np.zeros_like(x)
        w = 2 * np.pi * frequency
        v[n_hold:] = amplitude * w * np.cos(w * tc)
        a[n_hold:] = -amplitude * w * w * np.sin(w * tc)
        out = np.empty_like(x)
        K.hysteretic_force(x, v, p, K.SHARES, z, out, x_p)
        f = out + self.mass * a + self.damping * v
        if self.series_stiffness > 0:
            x = x + kelvin_deflection(f, t, self.series_stiffness, self.series_damping)
        return Record("cyclic", t, displacement=x, force=f)

    def impact_test(self, preload: float, hammer_peak: float = HAMMER_PEAK,
                    hammer_duration: float = HAMMER_DURATION, duration: float = IMPACT_DURATION) -> Record:
        """Preload held, half-sine hammer pulse on the clamp; clamp acceleration (positive down)."""
        p = self.vector()
        z, x_p, _ = self.preload_state(preload)
        w_max = np.sqrt((abs(self.k1) + self.k_stick) / max(self.mass, 1e-3))
        dt = min(hammer_duration / 40.0, 2 * np.pi / w_max / 100.0, 1.0 / IMPACT_RATE)
        every = max(int(round(1.0 / IMPACT_RATE / dt)), 1)
        dt = 1.0 / IMPACT_RATE / every
        n_out = int(duration * IMPACT_RATE) + 2
        out = K.ImpactSamples(np.empty(n_out), np.empty(n_out), np.empty(n_out))
        n = K.impact(p, K.SHARES, preload, x_p, K.HammerPulse(HAMMER_TIME, hammer_duration, hammer_peak), duration,
                     dt, every, z, out)
        return Record("impact", out.time[:n], acceleration=out.acceleration[:n], hammer_force=out.hammer_force[:n])

    def run(self, conditions: dict) -> Record:
        """Repeat a test from its manifest conditions (kind, preload, amplitude, frequency)."""
        kind = conditions["kind"]
        if kind == "static":
            return self.static_test(conditions.get("preload") or conditions["spring_preload"])
        if kind == "cyclic":
            return self.cyclic_test(conditions["preload"], conditions["amplitude"], conditions["frequency"])
        return self.impact_test(conditions["preload"], **{k: conditions[k] for k in ("hammer_peak", "hammer_duration")
                                                           if k in conditions})


def kelvin_deflection(force, t, k, c):
    """Deflection of a series Kelvin element k x + c x' = F(t) (exact for piecewise-linear F)."""
    force = np.asarray(force, float)
    if c <= 0:
        return force / k
    x = np.empty_like(force)
    K.kelvin_deflection(force, np.asarray(t, float), float(k), float(c), x)
    return x


# ---------------------------------------------------------------------------------------
# Fitting the surrogate to FE records
# ---------------------------------------------------------------------------------------
FIT_FIELDS = ("k1", "k2", "k3", "k_stick", "friction_gain", "mass")


def _pack(s: Surrogate, base: Surrogate):
    return np.array([s.k1 / base.k1, s.k2 / base.k1 * 0.02, s.k3 / base.k1 * 4e-4, s.k_stick / base.k1,
                     s.friction_gain, s.mass / 20.0])


def _unpack(v, base: Surrogate) -> Surrogate:
    return replace(base, k1=v[0] * base.k1, k2=v[1] * base.k1 / 0.02, k3=v[2] * base.k1 / 4e-4,
                   k_stick=abs(v[3]) * base.k1, friction_gain=float(np.clip(v[4], 0.0, 3.0)),
                   mass=abs(v[5]) * 20.0)


def fit_surrogate(base: Surrogate, records: list[tuple[dict, Record]], max_nfev: int = 60) -> Surrogate:
    """Least-squares fit of backbone, friction gain, stick stiffness and mass to model records.

    ``records`` pairs manifest conditions with FE records (static and cyclic force histories;
    impact natural frequency). Static/cyclic residuals: the surrogate is driven by the
    record's own (noise-free) displacement history, residual = force difference scaled by
    the record's force range. Impact: the relative natural-frequency difference.
    """
    from scipy.optimize import least_squares

    from .features import impact_features

    def resid(v):
        s = _unpack(v, base)
        out = []
        for cond, rec in records:
            if rec.kind in ("static", "cyclic"):
                ss = replace(s, mass=0.0, damping=0.0) if rec.kind == "static" else s
                f = ss.force(rec.displacement, rec.time)
                scale = np.ptp(rec.force) + 1e-9
                sel = slice(None, None, max(rec.time.size // 400, 1))
                out.append((f[sel] - rec.force[sel]) / scale)
            else:
                sim = s.run(cond)
                fa = impact_features(sim.time, sim.acceleration, sim.hammer_force)["natural_frequency_Hz"]
                fb = impact_features(rec.time, rec.acceleration, rec.hammer_force)["natural_frequency_Hz"]
                out.append(np.array([5.0 * (fa - fb) / fb]) if np.isfinite(fa * fb) else np.zeros(1))
        return np.concatenate(out)

    v0 = _pack(base, base)
    sol = least_squares(resid, v0, max_nfev=max_nfev, x_scale=np.maximum(np.abs(v0), 0.05))
    fitted = _unpack(sol.x, base)
    log.info("surrogate fitted: %s (cost %.3g)", {f: getattr(fitted, f) for f in FIT_FIELDS}, sol.cost)
    return fitted


def surrogate_error(s: Surrogate, records: list[tuple[dict, Record]]) -> dict:
    """Relative RMS force error of the surrogate against model records, per test (kind static/cyclic),
    and the impact natural-frequency error; a dict name -> value."""
    from .features import impact_features

    out = {}
    for cond, rec in records:
        if rec.kind in ("static", "cyclic"):
            ss = replace(s, mass=0.0, damping=0.0) if rec.kind == "static" else s
            f = ss.force(rec.displacement, rec.time)
            out[cond["name"]] = float(np.sqrt(np.mean((f - rec.force) ** 2)) / (np.ptp(rec.force) + 1e-9))
        else:
            sim = s.run(cond)
            fa = impact_features(sim.time, sim.acceleration, sim.hammer_force)["natural_frequency_Hz"]
            fb = impact_features(rec.time, rec.acceleration, rec.hammer_force)["natural_frequency_Hz"]
            out[cond["name"]] = float(abs(fa - fb) / fb)
    return out


def as_dict(s: Surrogate) -> dict:
    return asdict(s)


def from_dict(d: dict) -> Surrogate:
    names = {f.name for f in fields(Surrogate)}
    return Surrogate(**{k: float(v) for k, v in d.items() if k in names})
