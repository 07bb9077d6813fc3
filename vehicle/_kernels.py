"""Numba kernels of the vehicle side: arrays and scalars in SI units only, outputs written in place.

Public wrappers: :func:`leafspring.vehicle.track.RandomTrack.evaluate_grid` (rail sum, direct or
through :func:`czt_combine`) and
:func:`leafspring.vehicle.ride.simulate` (ride integration). Plain-NumPy twins live in
``tests/test_vehicle.py``.

The ride kernel :func:`ride_rk4` takes its inputs in named bundles (namedtuples, defined here at
module level so that numba caches the kernel): :class:`RideSystem` (the state equations and the
state layout), :class:`RideTracker` (the STFT tracker), :class:`SurfaceGrid` (k1, c1 on the
surfaces' grid), :class:`RideSchedule` (online tracking or a given k1, c1 schedule),
:class:`RideState` (the carried state, updated chunk after chunk) and :class:`RideOutputs` (output
coefficients and the whole-ride output arrays).
"""
from __future__ import annotations

from collections import namedtuple

import numpy as np
from numba import njit

RESEED = 256  # samples between exact re-evaluations of cos/sin in the rotation recurrence (bounds round-off drift)

# The bundles of ride_rk4 (its docstring gives shapes and units).
RideSystem = namedtuple("RideSystem", ["A0", "Ak", "Ac", "B0", "Bc", "rowptr", "cols", "browptr", "bcols",
                                       "axle_states"])
RideTracker = namedtuple("RideTracker", ["dec", "hop", "nwin", "win_cos", "win_sin", "kmin", "kmax", "df", "band"])
SurfaceGrid = namedtuple("SurfaceGrid", ["amplitudes", "frequencies", "k1", "c1"])
RideSchedule = namedtuple("RideSchedule", ["online", "k1", "c1"])
RideState = namedtuple("RideState", ["x", "k1", "c1", "acc"])
RideOutputs = namedtuple("RideOutputs", ["stride", "body_mass", "half_pivot_distance", "body_inertia", "bogie_mass",
                                         "output_states", "x", "xdot", "body", "peak", "dec", "k1", "c1", "amp",
                                         "freq"])


@njit(cache=True)
def rail_sum_grid(amp, wavenumber, phase, x0, dx, n, out_r, out_d1, out_d2):
    """r(x) = sum_k a_k cos(kappa_k x + phi_k) and its first two x-derivatives on x = x0 + i dx.

    amp [m], wavenumber kappa [rad/m], phase [rad], shapes (n_lines,); out_* shape (n,),
    overwritten. Uses the rotation recurrence cos/sin((i+1) kappa dx + c) from step i, re-seeded
    exactly every RESEED samples.
    """
    for i in range(n):
        out_r[i] = 0.0
        out_d1[i] = 0.0
        out_d2[i] = 0.0
    for k in range(amp.size):
        a = amp[k]
        kap = wavenumber[k]
        cd = np.cos(kap * dx)
        sd = np.sin(kap * dx)
        c = 0.0
        s = 0.0
        for i in range(n):
            if i % RESEED == 0:
                arg = kap * (x0 + i * dx) + phase[k]
                c = np.cos(arg)
                s = np.sin(arg)
            out_r[i] += a * c
            out_d1[i] -= a * kap * s
            out_d2[i] -= a * kap * kap * c
            c, s = c * cd - s * sd, s * cd + c * sd


@njit(cache=True, nogil=True)
def czt_combine(conv, off, wj, k0, dk, s, m, out_r, out_d1, out_d2):
    """The last step of the chunked chirp-z rail synthesis (:func:`leafspring.vehicle.track.rail_czt_grid`).

    conv (3, L) complex: the convolutions a*b, a*(m b), a*(m^2 b); off: index of j = 0 in them;
    wj (>= m,) complex: w^(j^2/2) times the ramp exp(i kappa_0 j dx); k0 = kappa_0, dk = kappa
    spacing [rad/m]. Writes r, r', r'' of chunk samples j < m to out_*[s + j].
    """
    for j in range(m):
        c0 = conv[0, off + j]
        c1 = conv[1, off + j]
        c2 = conv[2, off + j]
        w = wj[j]
        s0 = w * c0
        s1 = w * (j * c0 - c1)                     # sum_k k C_k w^(kj), with the ramp
        s2 = w * (j * (j * c0 - 2.0 * c1) + c2)    # sum_k k^2 C_k w^(kj)
        out_r[s + j] = s0.real
        out_d1[s + j] = -(k0 * s0 + dk * s1).imag
        out_d2[s + j] = -(k0 * k0 * s0 + 2.0 * k0 * dk * s1 + dk * dk * s2).real


@njit(cache=True)
def csr_deriv(rowptr, cols, vals, browptr, bcols, bvals, x, u, out):
    """out = A x + B u with A, B in compressed-row form (the wagon's A is ~30 % full)."""
    for i in range(out.size):
        acc = 0.0
        for e in range(rowptr[i], rowptr[i + 1]):
            acc += vals[e] * x[cols[e]]
        for e in range(browptr[i], browptr[i + 1]):
            acc += bvals[e] * u[bcols[e]]
        out[i] = acc


@njit(cache=True)
def _gather(A, rowptr, cols, vals):
    for i in range(rowptr.size - 1):
        for e in range(rowptr[i], rowptr[i + 1]):
            vals[e] = A[i, cols[e]]


@njit(cache=True, nogil=True)
def _hermite1(x0, h, f, df, xq):
    """Cubic Hermite interpolation of samples f, df (= f') on the grid x0 + i h at one point (NaN outside)."""
    n = f.size
    s = (xq - x0) / h
    if s != s:
        return np.nan
    i = int(np.floor(s))
    if i == n - 1 and s <= n - 1 + 1e-12:
        i = n - 2
    if i < 0 or i > n - 2:
        return np.nan
    t = s - i
    t2 = t * t
    t3 = t2 * t
    return ((2 * t3 - 3 * t2 + 1) * f[i] + (t3 - 2 * t2 + t) * h * df[i]
            + (-2 * t3 + 3 * t2) * f[i + 1] + (t3 - t2) * h * df[i + 1])


@njit(cache=True, nogil=True)
def hermite_uniform(x0, h, f, df, xq, out):
    """Cubic Hermite interpolation of samples f, df (= f') on the uniform grid x0 + i h at xq.

    xq, out : same shape (flattened); NaN outside the grid.
    """
    xf = xq.ravel()
    of = out.ravel()
    for q in range(xf.size):
        of[q] = _hermite1(x0, h, f, df, xf[q])


@njit(cache=True, nogil=True)
def rail_velocity_half_steps(x0, h, d1, d2, speed, dt, step0, n_steps, delays, out):
    """Rail velocity V r'(x) under each axle at the half steps t = (2 step0 + i) dt / 2, i <= 2 n_steps.

    x = V t + delay_a; r' by cubic Hermite interpolation of the stored r', r'' samples (grid x0 + j h).
    out (2 n_steps + 1, n_axles), overwritten (NaN off the rail). The same arithmetic as
    ``track.slope(V * (0.5 dt * i) + delays) * V``, bit for bit.
    """
    c = 0.5 * dt
    for i in range(2 * n_steps + 1):
        vt = speed * (c * (2 * step0 + i))
        for a in range(delays.size):
            out[i, a] = _hermite1(x0, h, d1, d2, vt + delays[a]) * speed


@njit(cache=True)
def _assemble(A0, Ak, Ac, B0, Bc, k, c, A, B):
    n = A0.shape[0]
    for i in range(n):
        for j in range(n):
            v = A0[i, j]
            for a in range(k.size):
                v += k[a] * Ak[a, i, j] + c[a] * Ac[a, i, j]
            A[i, j] = v
        for j in range(B0.shape[1]):
            v = B0[i, j]
            for a in range(k.size):
                v += c[a] * Bc[a, i, j]
            B[i, j] = v


@njit(cache=True)
def _cell(grid, v):
    """Cell index i and local coordinate t in [0, 1] of ``v`` on a sorted grid, clamped to its edges."""
    n = grid.size
    if v <= grid[0]:
        v = grid[0]
    if v >= grid[n - 1]:
        v = grid[n - 1]
    if n == 1:
        return 0, 0.0
    i = np.searchsorted(grid, v) - 1
    if i < 0:
        i = 0
    if i > n - 2:
        i = n - 2
    return i, (v - grid[i]) / (grid[i + 1] - grid[i])


@njit(cache=True)
def bilinear_clamped(xn, yn, tab, x, y):
    """Bilinear interpolation on a regular grid with clamping to its edges."""
    nxg = xn.size
    nyg = yn.size
    i, tx = _cell(xn, x)
    j, ty = _cell(yn, y)
    i1 = min(i + 1, nxg - 1)
    j1 = min(j + 1, nyg - 1)
    v = tab[i, j]
    if tab[i1, j] == v and tab[i, j1] == v and tab[i1, j1] == v:
        return v  # flat cell: exactly the node value (a constant surface gives exactly its constant)
    return ((1 - tx) * (1 - ty) * tab[i, j] + tx * (1 - ty) * tab[i1, j] + (1 - tx) * ty * tab[i, j1]
            + tx * ty * tab[i1, j1])


@njit(cache=True)
def window_amplitude_frequency(y, col, i_end, nwin, win_cos, win_sin, kmin, kmax, df, band, power):
    """Amplitude [m] and frequency [Hz] of the dominant line in y[i_end-nwin+1 : i_end+1, col].

    The window's plain mean is removed, then X_k = sum_n w_n y_n exp(-i 2 pi k n / N) for
    k = kmin..kmax (win_cos/win_sin hold w_n cos/sin, shape (kmax+1, N)); with the peak bin
    kp of |X_k|^2 and the bins kp-band..kp+band (clipped to [kmin, kmax]):
    A = sqrt(4 sum |X|^2 / (N sum w^2)) (scalloping-free sine amplitude), f = energy-weighted
    mean bin * df. ``power`` (shape (kmax+1,)) is scratch. Returns (A, f).
    """
    i0 = i_end - nwin + 1
    mean = 0.0
    for n in range(nwin):
        mean += y[i0 + n, col]
    mean /= nwin
    kp = kmin
    pmax = -1.0
    for k in range(kmin, kmax + 1):
        re = 0.0
        im = 0.0
        for n in range(nwin):
            v = y[i0 + n, col] - mean
            re += win_cos[k, n] * v
            im += win_sin[k, n] * v
        p = re * re + im * im
        power[k] = p
        if p > pmax:
            pmax = p
            kp = k
    e = 0.0
    ek = 0.0
    for k in range(max(kmin, kp - band), min(kmax, kp + band) + 1):
        e += power[k]
        ek += k * power[k]
    w2 = 0.0
    for n in range(nwin):
        w2 += win_cos[0, n] * win_cos[0, n]
    amp = np.sqrt(4.0 * e / (nwin * w2))
    freq = (ek / e) * df if e > 0.0 else kp * df
    return amp, freq


@njit(cache=True, nogil=True)
def ride_rk4(system, tracker, surfaces, schedule, state, out, u_half, dt, step0, n_steps):
    """Fixed-step RK4 of dx/dt = A(k1, c1) x + B(c1) u with k1, c1 per axle updated every hop,
    over one chunk: steps step0 .. step0 + n_steps of a ride (called chunk after chunk).

    Bundles (namedtuples of this module; n_axles = 4, n_x = 14)
    -------
    system : RideSystem
        A0 (n_x, n_x); Ak, Ac (n_axles, n_x, n_x); B0 (n_x, n_axles); Bc (n_axles, n_x, n_axles);
        rowptr, cols / browptr, bcols : int arrays, compressed-row pattern of the entries of A / B
        that can be nonzero; axle_states : (n_axles,) int, state index of each axle spring's extension
    tracker : RideTracker
        dec : fine steps per tracker sample; the tracker sample is the mean of the last dec steps'
        extensions (a boxcar anti-alias filter), sample 0 is the initial state (set by the caller);
        hop : tracker samples between updates of k1, c1; nwin: window length [samples];
        win_cos, win_sin, kmin, kmax, df, band : see :func:`window_amplitude_frequency`
    surfaces : SurfaceGrid
        amplitudes, frequencies : the grid axes; k1, c1 : the surfaces on it (bilinear, clamped)
    schedule : RideSchedule
        online : if True, update u = m >= 1 uses the trailing window ending at tracker sample
        m*hop once it holds nwin samples (before that the values of k1[0], c1[0]); if False,
        update m uses k1[m], c1[m]; k1, c1 : (n_upd, n_axles), n_upd = n_total // (dec*hop) + 1
    state : RideState, **updated**
        x : (n_x,) state at step step0, on return at step0 + n_steps; k1, c1 : (n_axles,) in force;
        acc : (n_axles,) sum of the extensions since the last tracker sample
    out : RideOutputs
        stride : steps per kept sample; body_mass, half_pivot_distance (lw), body_inertia, bogie_mass
        and output_states (4,) int: the state indices of the body bounce and pitch momenta and of the
        two bogies' bounce momenta, for the outputs below. Whole-ride arrays, indexed by global step /
        sample / update (the caller fills row 0 of dec, k1, c1, amp, freq):
        x, xdot (n_total // stride + 1, n_x): state and dx/dt (k1, c1 in force there) at the
        kept steps 0, stride, 2 stride, ...; body (n_total + 1,): body-centre acceleration at every
        step; peak (5 + n_axles,): running max |.| of body centre, pivot 1, pivot 2, bogie 1,
        bogie 2 accelerations and the axle springs' extensions (updated); dec (n_total//dec + 1,
        n_axles); k1, c1, amp, freq (n_upd, n_axles): values in force from update m on
        (amp/freq NaN where not tracked)

    Chunk
    -----
    u_half : (2 n_steps + 1, n_axles), rail velocities [m/s] at t = (2 step0 + i) dt / 2
    dt [s]; step0, n_steps : the chunk's first global step and its number of steps
    """
    A0, Ak, Ac, B0, Bc, rowptr, cols, browptr, bcols, idx_defl = system
    dec, hop, nwin, win_cos, win_sin, kmin, kmax, df, band = tracker
    amp_nodes, freq_nodes, k_tab, c_tab = surfaces
    online, sched_k, sched_c = schedule
    x, k, c, acc = state
    stride = out.stride
    out_x, out_xdot, out_body, out_peak = out.x, out.xdot, out.body, out.peak
    out_dec, out_k, out_c, out_amp, out_freq = out.dec, out.k1, out.c1, out.amp, out.freq
    nx = x.size
    na = idx_defl.size
    A = np.empty((nx, nx))
    B = np.empty(B0.shape)
    _assemble(A0, Ak, Ac, B0, Bc, k, c, A, B)
    vals = np.empty(cols.size)
    bvals = np.empty(bcols.size)
    _gather(A, rowptr, cols, vals)
    _gather(B, browptr, bcols, bvals)
    k1v = np.empty(nx)
    k2v = np.empty(nx)
    k3v = np.empty(nx)
    k4v = np.empty(nx)
    tmp = np.empty(nx)
    power = np.empty(kmax + 1)
    per_update = dec * hop
    h2 = 0.5 * dt
    m_body, lw, i_body, m_bogie = out.body_mass, out.half_pivot_distance, out.body_inertia, out.bogie_mass
    iz, ith, ib1, ib2 = out.output_states[0], out.output_states[1], out.output_states[2], out.output_states[3]
    for n in range(n_steps + 1):
        csr_deriv(rowptr, cols, vals, browptr, bcols, bvals, x, u_half[2 * n], k1v)
        g = step0 + n                       # the outputs of step g (x and dx/dt with the k1, c1 in force)
        body = k1v[iz] / m_body            # the same arithmetic as the outputs of ride.simulate
        out_body[g] = body
        pitch = lw * k1v[ith] / i_body
        keep_peak(out_peak, 0, body)
        keep_peak(out_peak, 1, body + pitch)
        keep_peak(out_peak, 2, body - pitch)
        keep_peak(out_peak, 3, k1v[ib1] / m_bogie)
        keep_peak(out_peak, 4, k1v[ib2] / m_bogie)
        for a in range(na):
            keep_peak(out_peak, 5 + a, x[idx_defl[a]])
        if g % stride == 0:
            r = g // stride
            for i in range(nx):
                out_x[r, i] = x[i]
                out_xdot[r, i] = k1v[i]
        if n == n_steps:
            break
        for i in range(nx):
            tmp[i] = x[i] + h2 * k1v[i]
        csr_deriv(rowptr, cols, vals, browptr, bcols, bvals, tmp, u_half[2 * n + 1], k2v)
        for i in range(nx):
            tmp[i] = x[i] + h2 * k2v[i]
        csr_deriv(rowptr, cols, vals, browptr, bcols, bvals, tmp, u_half[2 * n + 1], k3v)
        for i in range(nx):
            tmp[i] = x[i] + dt * k3v[i]
        csr_deriv(rowptr, cols, vals, browptr, bcols, bvals, tmp, u_half[2 * n + 2], k4v)
        for i in range(nx):
            x[i] += dt / 6.0 * (k1v[i] + 2.0 * k2v[i] + 2.0 * k3v[i] + k4v[i])
        for a in range(na):
            acc[a] += x[idx_defl[a]]
        step = step0 + n + 1
        if step % dec == 0:
            m = step // dec
            for a in range(na):
                out_dec[m, a] = acc[a] / dec
                acc[a] = 0.0
            if step % per_update == 0:
                u = step // per_update
                changed = False
                for a in range(na):
                    if online:
                        if m + 1 >= nwin:
                            amp, fr = window_amplitude_frequency(out_dec, a, m, nwin, win_cos, win_sin, kmin, kmax,
                                                                 df, band, power)
                            k[a] = bilinear_clamped(amp_nodes, freq_nodes, k_tab, amp, fr)
                            c[a] = bilinear_clamped(amp_nodes, freq_nodes, c_tab, amp, fr)
                            out_amp[u, a] = amp
                            out_freq[u, a] = fr
                            changed = True
                        else:
                            out_amp[u, a] = np.nan
                            out_freq[u, a] = np.nan
                    else:
                        if k[a] != sched_k[u, a] or c[a] != sched_c[u, a]:
                            changed = True
                        k[a] = sched_k[u, a]
                        c[a] = sched_c[u, a]
                        out_amp[u, a] = np.nan
                        out_freq[u, a] = np.nan
                    out_k[u, a] = k[a]
                    out_c[u, a] = c[a]
                if changed:
                    _assemble(A0, Ak, Ac, B0, Bc, k, c, A, B)
                    _gather(A, rowptr, cols, vals)
                    _gather(B, browptr, bcols, bvals)


@njit(cache=True, nogil=True, inline="always")
def keep_peak(peaks, j, v):
    """peaks[j] = max(peaks[j], |v|) (NaN sticks): the running maxima of the ride kernels."""
    if v < 0:
        v = -v
    if v > peaks[j] or v != v:
        peaks[j] = v
