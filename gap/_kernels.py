"""Numba kernels of the 1-D spring surrogate (arrays and scalars in SI units only).

Parameter vector ``p`` (float64, length N_PARAMS), see :mod:`leafspring.gap.surrogate`:

    p[0:3]  k1, k2, k3      elastic backbone F_el(x) = k1 x + k2 x^2 + k3 x^3          [N/m, N/m^2, N/m^3]
    p[3]    k_stick         total stiffness of the friction (Jenkins) elements in stick  [N/m]
    p[4]    g               friction gain: full-slip friction force = mu * g * max(F_el, 0) [-]
    p[5:8]  mu_s, mu_k, v_s Stribeck law mu(v) = mu_k + (mu_s - mu_k) exp(-|v| / v_s)    [-, -, m/s]
    p[8]    m               effective mass at the clamp                                  [kg]
    p[9]    c               parallel viscous damping                                     [N s/m]
    p[10]   k_b, p[11] c_b  series Kelvin element (k_b <= 0: rigid, no series element)    [N/m, N s/m]

The friction is an Iwan (parallel Jenkins) model whose slip limits scale with the elastic
force, the normal-load proxy of the leaf interfaces (Fancher et al.'s leaf-spring model,
UMTRI 1980; Iwan, J. Appl. Mech. 1966). Element i has stiffness k_stick/N_ELEM and slip
limit mu g A_i F_el with graded A_i (sum 1), which rounds the reversal corners of the loop.
The kernels write into arrays passed in; the friction state ``z`` is updated in place.
"""
from __future__ import annotations

from collections import namedtuple

import numpy as np
from numba import njit

N_PARAMS = 12
N_ELEM = 6  # Jenkins elements: enough for a smooth reversal, few enough to stay cheap
# Graded slip-limit shares A_i proportional to i (i = 1..N): the weakest slips first.
SHARES = np.arange(1, N_ELEM + 1, dtype=np.float64) / (N_ELEM * (N_ELEM + 1) / 2)

# Bundles of the impact kernel: the hammer's half-sine pulse (floats) and the output samples (float64
# arrays of one length, written in place).
HammerPulse = namedtuple("HammerPulse", ("start", "duration", "peak"))  # [s], [s], [N]
ImpactSamples = namedtuple("ImpactSamples", ("time", "acceleration", "hammer_force"))  # [s], [m/s^2], [N]


@njit(cache=True)
def _elastic(x, p):
    return p[0] * x + p[1] * x * x + p[2] * x * x * x


@njit(cache=True)
def _mu(v, p):
    if p[7] > 0.0:
        return p[6] + (p[5] - p[6]) * np.exp(-abs(v) / p[7])
    return p[5]


@njit(cache=True)
def _spring_force_update(x, dx, v, p, shares, z, commit):
    """Elastic + friction force after a displacement increment dx to x; updates z in place if ``commit``."""
    fel = _elastic(x, p)
    normal = fel if fel > 0.0 else 0.0
    lim0 = _mu(v, p) * p[4] * normal
    ke = p[3] / shares.size
    f = fel
    for i in range(shares.size):
        zi = z[i] + ke * dx
        lim = lim0 * shares[i]
        if zi > lim:
            zi = lim
        elif zi < -lim:
            zi = -lim
        if commit:
            z[i] = zi
        f += zi
    return f


@njit(cache=True)
def _spring_force(x, dx, v, p, shares, z):
    """Elastic + friction force after a displacement increment dx to x; updates z in place."""
    return _spring_force_update(x, dx, v, p, shares, z, True)


@njit(cache=True)
def _spring_force_trial(x, dx, v, p, shares, z):
    """As :func:`_spring_force` but leaves z untouched."""
    return _spring_force_update(x, dx, v, p, shares, z, False)


@njit(cache=True)
def hysteretic_force(x, v, p, shares, z, out, x_start):
    """Spring force (backbone + friction, no inertia) along a displacement history.

    x, v : (n,) [m], [m/s]; z : (N_ELEM,) friction state at x_start [m], updated; out : (n,) [N].
    """
    xo = x_start
    for n in range(x.size):
        out[n] = _spring_force(x[n], x[n] - xo, v[n], p, shares, z)
        xo = x[n]


@njit(cache=True)
def static_path(p, shares, targets, dx, z, out_x, out_f, start_x):
    """Quasi-static force-targeted path: step x by +-dx until F crosses each target in turn.

    targets : (k,) [N]; out_x, out_f : (nmax,) written; returns the number of samples n.
    Stribeck friction is at rest (v = 0 -> mu_s).
    """
    x = start_x
    n = 0
    f = _spring_force(x, 0.0, 0.0, p, shares, z)
    nmax = out_x.size
    for k in range(targets.size):
        tgt = targets[k]
        d = dx if tgt > f else -dx
        while n < nmax:
            x += d
            f = _spring_force(x, d, 0.0, p, shares, z)
            out_x[n] = x
            out_f[n] = f
            n += 1
            if (d > 0 and f >= tgt) or (d < 0 and f <= tgt):
                break
    return n


@njit(cache=True)
def _solve_series(xc, xs0, xb_old, dt, p, shares, z):
    """Spring deflection xs with F_spring(xs) = k_b (xc - xs) + c_b ((xc - xs) - xb_old)/dt.

    Modified Newton with a constant upper-bound tangent: monotone convergence because the
    residual is increasing in xs with slope below that tangent.
    """
    kb, cb = p[10], p[11]
    kt = abs(p[0]) + 2.0 * abs(p[1]) * 0.2 + 3.0 * abs(p[2]) * 0.04 + p[3] + kb + cb / dt
    xs = xs0
    for _ in range(60):
        xb = xc - xs
        r = _spring_force_trial(xs, xs - xs0, 0.0, p, shares, z) - kb * xb - cb * (xb - xb_old) / dt
        step = r / kt
        xs -= step
        if abs(step) < 1e-13:
            break
    return xs


@njit(cache=True)
def impact(p, shares, preload, xs0, pulse, t_end, dt, every, z, out):
    """Preloaded clamp hit by a half-sine hammer pulse (a :data:`HammerPulse`); semi-implicit Euler in time.

    m xc'' = P + H(t) - F_spring(xs) - c xc',  F_spring(xs) = k_b (xc - xs) + c_b (xc - xs)'
    (series Kelvin element between the spring's supports and ground; k_b <= 0: xs = xc).
    The state starts in static equilibrium reached by loading 0 -> P (z is that state, xs0 the
    spring's deflection there). Writes every ``every``-th step into ``out`` (an :data:`ImpactSamples`);
    returns the number of samples.
    """
    t_hit, t_pulse, hammer_peak = pulse.start, pulse.duration, pulse.peak
    out_t, out_a, out_h = out.time, out.acceleration, out.hammer_force
    m, c, kb = p[8], p[9], p[10]
    series = kb > 0.0
    xs = xs0
    zz = z
    xb = preload / kb if series else 0.0
    xc = xs + xb
    vc = 0.0
    n_steps = int(t_end / dt)
    n = 0
    for k in range(n_steps + 1):
        t = k * dt
        h = 0.0
        if t >= t_hit and t <= t_hit + t_pulse:
            h = hammer_peak * np.sin(np.pi * (t - t_hit) / t_pulse)
        if series:
            fs = _spring_force_trial(xs, 0.0, vc, p, shares, zz)
        else:
            fs = _spring_force_trial(xc, 0.0, vc, p, shares, zz)
        a = (preload + h - fs - c * vc) / m
        if k % every == 0 and n < out_t.size:
            out_t[n] = t
            out_a[n] = a
            out_h[n] = h
            n += 1
        vc += dt * a
        xc_new = xc + dt * vc
        if series:
            xs_new = _solve_series(xc_new, xs, xb, dt, p, shares, zz)
            _spring_force(xs_new, xs_new - xs, vc, p, shares, zz)
            xb = xc_new - xs_new
            xs = xs_new
        else:
            _spring_force(xc_new, xc_new - xc, vc, p, shares, zz)
        xc = xc_new
    return n


@njit(cache=True)
def kelvin_deflection(force, t, k, c, out):
    """Deflection of a series Kelvin element k x + c x' = F(t): exponential integrator with a
    first-order hold on F (exact for piecewise-linear F); out[0] = F[0]/k (relaxed start)."""
    tau = c / k
    out[0] = force[0] / k
    for n in range(1, force.size):
        h = t[n] - t[n - 1]
        e = np.exp(-h / tau)
        f0 = force[n - 1] / k
        f1 = force[n] / k
        slope = (f1 - f0) / h
        out[n] = e * out[n - 1] + (1.0 - e) * f0 + slope * (h - tau * (1.0 - e))
