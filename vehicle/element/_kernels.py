"""Numba kernels of the hysteretic spring element (:mod:`leafspring.vehicle.element`): SI units only, outputs in place.

The element, per spring, about its preload (q the deflection about the preload, positive in the sense of the
force):

    F(q, q') = k_inf q + sum_j k_j (q - s_j) + c_s q',   |k_j (q - s_j)| <= f_j = k_j d_j lambda(q),

lambda(q) = max(0, 1 + gl q) the load factor of the slip limits (gl [1/m], 0: constant limits, an exact Iwan
model),

N Jenkins elements (a spring k_j in series with a Coulomb slider of slip force f_j; d_j = f_j / k_j its
slip displacement, s_j the slider position) in parallel with the spring k_inf and the damper c_s: an Iwan
model. The slider positions follow the exact return map of a displacement increment (:func:`slider_force`):
for a monotone increment from a committed state the result does not depend on how the increment is split.

Public wrappers: :meth:`leafspring.vehicle.element.SpringElement.force_history` (a prescribed deflection
history) and :func:`leafspring.vehicle.element.ride.simulate_element` (the ride, :func:`ride_element_rk4`).
"""
from __future__ import annotations

from collections import namedtuple

import numpy as np
from numba import njit

from leafspring.vehicle._kernels import csr_deriv, keep_peak

# Bundles of ride_element_rk4 (its docstring gives shapes and units).
ElementSystem = namedtuple("ElementSystem", ["rowptr", "cols", "vals", "browptr", "bcols", "bvals", "axle_states",
                                             "force_rows", "force_cols"])
ElementSpring = namedtuple("ElementSpring", ["elastic_stiffness", "stiffness", "slip", "damping", "offset",
                                             "load_gain"])
ElementOutputs = namedtuple("ElementOutputs", ["stride", "body_mass", "half_pivot_distance", "body_inertia",
                                               "bogie_mass", "output_states", "x", "xdot", "force", "body", "peak",
                                               "force_sq", "work", "bogie_sq"])


@njit(cache=True, nogil=True, inline="always")
def slider_force(q, s, k, d, lam, commit):
    """Force of the Jenkins elements at deflection q from the slider positions s (the exact return map).

    q [m]; s (n,) [m] slider positions of the committed state (overwritten with the new ones if
    ``commit``); k (n,) [N/m] stiffnesses; d (n,) [m] slip displacements, scaled by the load factor
    ``lam`` >= 0. Returns sum_j k_j (q - s_j).
    """
    f = 0.0
    for j in range(k.size):
        e = q - s[j]
        dj = d[j] * lam
        if e > dj:
            e = dj
        elif e < -dj:
            e = -dj
        if commit:
            s[j] = q - e
        f += k[j] * e
    return f


@njit(cache=True, nogil=True)
def element_history(q, qdot, k_inf, k, d, c, offset, gl, s, out_force, out_slider_work):
    """Force along a prescribed deflection history, committing the sliders at every sample.

    q, qdot (n,) [m], [m/s]; k_inf [N/m]; k, d (n_sliders,); c [N s/m]; offset [N] added to the force (the
    force about the preload of a state whose sliders carry part of it); gl [1/m] the load gain of the slip
    limits (lambda = max(0, 1 + gl q)); s (n_sliders,) slider positions, updated in place.
    out_force (n,) [N]; out_slider_work (n,) [J]: the work dissipated in the sliders
    up to each sample, sum_j f_j |ds_j| (exact for the return map: a slider moves only when it slips).
    """
    w = 0.0
    for i in range(q.size):
        f = k_inf * q[i] + c * qdot[i] + offset
        lam = 1.0 + gl * q[i]
        if lam < 0.0:
            lam = 0.0
        for j in range(k.size):
            e = q[i] - s[j]
            dj = d[j] * lam
            if e > dj:
                w += k[j] * dj * (e - dj)
                e = dj
            elif e < -dj:
                w += k[j] * dj * (-dj - e)
                e = -dj
            s[j] = q[i] - e
            f += k[j] * e
        out_force[i] = f
        out_slider_work[i] = w


@njit(cache=True, nogil=True, inline="always")
def _deriv_element(system, spring, x, u, s, out, force):
    """out = A0 x + B0 u (:func:`leafspring.vehicle._kernels.csr_deriv`) plus each axle's element force through its
    column of A (trial return maps from s); force (n_axles,) receives the force of one spring per axle [N]."""
    rowptr, cols, vals, browptr, bcols, bvals, idx, frows, fcols = system
    k_inf, k, d, c, offset, gl = spring
    csr_deriv(rowptr, cols, vals, browptr, bcols, bvals, x, u, out)
    for a in range(idx.size):
        q = x[idx[a]]
        qd = out[idx[a]]              # the axle spring's extension rate (kinematics: no force terms in its row)
        lam = 1.0 + gl * q
        if lam < 0.0:
            lam = 0.0
        f = k_inf * q + c * qd + slider_force(q, s[a], k, d, lam, False) + offset
        force[a] = f
        for r in range(frows.shape[1]):
            out[frows[a, r]] += fcols[a, r] * f


@njit(cache=True, nogil=True)
def ride_element_rk4(system, spring, x, s, out, u_half, dt, step0, n_steps):
    """Fixed-step RK4 of the wagon with the hysteretic element as each axle's primary force, over one chunk.

    dx/dt = A0 x + B0 u + sum_a g_a F(q_a, q_a'; s_a), A0, B0 the wagon's state equations with k1 = c1 = 0,
    g_a the column through which the pair of springs of axle a acts (dA/dk1 of that axle times its
    extension's unit vector: the pair's force is 2 F, the factor 2 is in g_a), F the force of one spring
    (:func:`slider_force` plus k_inf q + c_s q'). The sliders are committed once per step at the step's end
    state; the RK stages use trial return maps from the committed state, so F is a function of q within a
    step and the committed state is the exact return map of the step's increment.

    Bundles
    -------
    system : ElementSystem
        rowptr, cols, vals / browptr, bcols, bvals: A0 / B0 in compressed rows; axle_states (n_axles,) int:
        the state index of each axle's extension q_a; force_rows (n_axles, m) int and force_cols
        (n_axles, m) float: the nonzero rows of g_a and their values
    spring : ElementSpring
        elastic_stiffness k_inf [N/m]; stiffness k (n,) [N/m]; slip d (n,) [m]; damping c_s [N s/m]; offset [N]
        added to every force (the preloaded state's sliders carry -offset at q = 0); load_gain gl [1/m]: the
        slip limits scale with max(0, 1 + gl q) (in the ride's sense of q)
    x : (n_x,) state at step step0, **updated** to step0 + n_steps
    s : (n_axles, n) committed slider positions [m], **updated**
    out : ElementOutputs
        stride, body_mass, half_pivot_distance, body_inertia, bogie_mass, output_states: as in
        :class:`leafspring.vehicle._kernels.RideOutputs`; whole-ride arrays indexed by global step / sample:
        x, xdot (n_total // stride + 1, n_x) at the kept steps; force (n_total // stride + 1, n_axles) the
        force of one spring [N] there; body (n_total + 1,) body-centre acceleration at every step; peak
        (5 + n_axles,) running max |.| (accelerations, extensions); force_sq (n_axles,) running sum over
        every step of F^2 [N^2]; work (n_axles,) running work dissipated in one spring's sliders [J]; bogie_sq
        (2,) running sums over every step of the bogies' squared accelerations [m^2/s^4]
    u_half : (2 n_steps + 1, n_axles) rail velocities [m/s] at t = (2 step0 + i) dt / 2
    """
    nx = x.size
    idx = system.axle_states
    na = idx.size
    k_inf, k, d, c, offset, gl = spring
    stride = out.stride
    m_body, lw, i_body, m_bogie = out.body_mass, out.half_pivot_distance, out.body_inertia, out.bogie_mass
    iz, ith, ib1, ib2 = out.output_states[0], out.output_states[1], out.output_states[2], out.output_states[3]
    k1v = np.empty(nx)
    k2v = np.empty(nx)
    k3v = np.empty(nx)
    k4v = np.empty(nx)
    tmp = np.empty(nx)
    force = np.empty(na)
    scratch = np.empty(na)
    h2 = 0.5 * dt
    for n in range(n_steps + 1):
        _deriv_element(system, spring, x, u_half[2 * n], s, k1v, force)
        g = step0 + n
        body = k1v[iz] / m_body
        out.body[g] = body
        pitch = lw * k1v[ith] / i_body
        keep_peak(out.peak, 0, body)
        keep_peak(out.peak, 1, body + pitch)
        keep_peak(out.peak, 2, body - pitch)
        keep_peak(out.peak, 3, k1v[ib1] / m_bogie)
        keep_peak(out.peak, 4, k1v[ib2] / m_bogie)
        out.bogie_sq[0] += (k1v[ib1] / m_bogie) ** 2
        out.bogie_sq[1] += (k1v[ib2] / m_bogie) ** 2
        for a in range(na):
            keep_peak(out.peak, 5 + a, x[idx[a]])
            out.force_sq[a] += force[a] * force[a]
        if g % stride == 0:
            r = g // stride
            for i in range(nx):
                out.x[r, i] = x[i]
                out.xdot[r, i] = k1v[i]
            for a in range(na):
                out.force[r, a] = force[a]
        if n == n_steps:
            break
        for i in range(nx):
            tmp[i] = x[i] + h2 * k1v[i]
        _deriv_element(system, spring, tmp, u_half[2 * n + 1], s, k2v, scratch)
        for i in range(nx):
            tmp[i] = x[i] + h2 * k2v[i]
        _deriv_element(system, spring, tmp, u_half[2 * n + 1], s, k3v, scratch)
        for i in range(nx):
            tmp[i] = x[i] + dt * k3v[i]
        _deriv_element(system, spring, tmp, u_half[2 * n + 2], s, k4v, scratch)
        for i in range(nx):
            x[i] += dt / 6.0 * (k1v[i] + 2.0 * k2v[i] + 2.0 * k3v[i] + k4v[i])
        for a in range(na):        # commit the sliders at the step's end state (the exact return map)
            q = x[idx[a]]
            sa = s[a]
            lam = 1.0 + gl * q
            if lam < 0.0:
                lam = 0.0
            for j in range(k.size):
                e = q - sa[j]
                dj = d[j] * lam
                if e > dj:
                    out.work[a] += k[j] * dj * (e - dj)
                    sa[j] = q - dj
                elif e < -dj:
                    out.work[a] += k[j] * dj * (-dj - e)
                    sa[j] = q + dj
