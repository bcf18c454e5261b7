"""Kernels of ground whose properties depend on its state: each particle's coefficients from
its property curves, the weighted Laplacians with per-pair means of them, their row sums
(the explicit stability bound), and the Newton Jacobian's entries.

Terms are laid out by row (``row_start``): each reads domain particle ``read`` (-1: held,
zero) with ``sign`` and ``weight`` V_j c_ij, and takes its partner's coefficients from entry
``partner`` of the coefficient arrays (a domain particle's own, or a fixed one beyond the
domain, ``n + k``).  Pair means as ``interface.pair_mean`` and ``interface.coupling_mean``,
but for D_T within one material (``_cross``).
"""

from __future__ import annotations

import numba as nb
import numpy as np


@nb.njit(cache=True, inline="always")
def _harmonic(a, b):
    total = a + b
    if a == b:
        return a
    return 2.0 * a * b / total if total > 0.0 else 0.0


@nb.njit(cache=True, inline="always")
def _series(k_a, dw_a, dt_a, k_b, dw_b, dt_b):
    if k_a == k_b and dw_a == dw_b and dt_a == dt_b:
        return dt_a
    return _harmonic(dw_a, dw_b) * (dt_a / (k_a * dw_a) + dt_b / (k_b * dw_b)) / (1.0 / k_a + 1.0 / k_b)


@nb.njit(parallel=True, cache=True)
def evaluate(material, start, nodes, values, by_rise, w0, theta, w, out, slope):
    """out_i, slope_i: curve ``material_i``'s value and slope at particle i's state (its
    water content w0 + w_i, or its rise theta_i where ``by_rise[m]``); nodes and values of
    curve m at start[m]:start[m+1], constant beyond its ends (slope 0 there)."""
    for i in nb.prange(material.size):
        m = material[i]
        lo, hi = start[m], start[m + 1] - 1
        x = theta[i] if by_rise[m] else w0 + w[i]
        if x <= nodes[lo]:
            out[i] = values[lo]
            slope[i] = 0.0
        elif x >= nodes[hi]:
            out[i] = values[hi]
            slope[i] = 0.0
        else:
            a, b = lo, hi
            while b - a > 1:
                c = (a + b) // 2
                if nodes[c] <= x:
                    a = c
                else:
                    b = c
            s = (values[b] - values[a]) / (nodes[b] - nodes[a])
            out[i] = values[a] + s * (x - nodes[a])
            slope[i] = s


@nb.njit(cache=True, inline="always")
def _by_harmonic(same, dt_a, dt_b):
    """Whether D_T's pair mean is its harmonic one (``_cross``)."""
    return same or dt_a == 0.0 or dt_b == 0.0


@nb.njit(cache=True, inline="always")
def _cross(same, k_a, dw_a, dt_a, k_b, dw_b, dt_b):
    """D_T's pair mean: within one material, or where either end is dry (D_T = 0), the
    harmonic mean of D_T, which passes nothing from a dry end, as the liquid that is not
    there cannot move; otherwise, across materials, the series rule, consistent where
    D_T / D_w jumps.  The two agree where the ends' coefficients are equal."""
    if _by_harmonic(same, dt_a, dt_b):
        return _harmonic(dt_a, dt_b)
    return _series(k_a, dw_a, dt_a, k_b, dw_b, dt_b)


@nb.njit(parallel=True, cache=True)
def rates(row_start, read, sign, partner, weight, same, theta, w, k, dw, dt, out_t, out_w):
    """out_t = L(k) theta; with w (nonempty), out_w = L(D_w) w + L_cross theta (``same[t]``:
    term t's ends are of one material, ``_cross``)."""
    n = theta.size
    moist = w.size > 0
    for i in nb.prange(n):
        acc_t = 0.0
        acc_w = 0.0
        for t in range(row_start[i], row_start[i + 1]):
            j, p = read[t], partner[t]
            tj = sign[t] * theta[j] if j >= 0 else 0.0
            acc_t += weight[t] * _harmonic(k[i], k[p]) * (tj - theta[i])
            if moist:
                wj = sign[t] * w[j] if j >= 0 else 0.0
                acc_w += weight[t] * (_harmonic(dw[i], dw[p]) * (wj - w[i])
                                      + _cross(same[t], k[i], dw[i], dt[i], k[p], dw[p], dt[p]) * (tj - theta[i]))
        out_t[i] = acc_t
        if moist:
            out_w[i] = acc_w


@nb.njit(parallel=True, cache=True)
def row_sums(row_start, partner, weight, k, capacity, dw, n):
    """Per row, 2 sum_j w_ij k_ij / C_i and 2 sum_j w_ij D_w,ij (dw empty: 0): Gershgorin's
    bound on each diagonal block's spectral radius at this state."""
    heat = np.empty(n)
    moist = np.zeros(n)
    has = dw.size > 0
    for i in nb.prange(n):
        a = 0.0
        b = 0.0
        for t in range(row_start[i], row_start[i + 1]):
            p = partner[t]
            a += weight[t] * _harmonic(k[i], k[p])
            if has:
                b += weight[t] * _harmonic(dw[i], dw[p])
        heat[i] = 2.0 * a / capacity[i]
        if has:
            moist[i] = 2.0 * b
    return heat, moist


@nb.njit(cache=True, inline="always")
def _d_harmonic(a, b):
    """d/da of 2ab/(a+b)."""
    total = a + b
    return 2.0 * b * b / (total * total) if total > 0.0 else 0.0


@nb.njit(cache=True)
def jacobian(row_start, read, sign, partner, weight, same, diagonal, entry, n, theta, w, k, dk, dw, ddw, dt, ddt,
             k_rise, dw_rise, dt_rise, tt, tw, wt, ww):
    """The Jacobian of (L(k) theta, L(D_w) w + L_cross theta) at this state, its four blocks'
    values on the terms' pattern (``entry[t]``: term t's column position, ``diagonal[i]``
    row i's own), each coefficient's slope (dk, ...) taken in its variable (``*_rise[i]``:
    the rise theta, else the water content w).  Beyond the domain a coefficient is fixed."""
    moist = w.size > 0
    for i in range(n):
        d = diagonal[i]
        for t in range(row_start[i], row_start[i + 1]):
            j, p, e = read[t], partner[t], entry[t]
            s, g = sign[t], weight[t]
            tj = s * theta[j] if j >= 0 else 0.0
            d_t = tj - theta[i]
            kk = _harmonic(k[i], k[p])
            # the pair term's own dependence on the two values
            tt[d] -= g * kk
            if j >= 0:
                tt[e] += g * kk * s
            # through k_i, and k_p where it is a domain particle's
            a = g * d_t * _d_harmonic(k[i], k[p]) * dk[i]
            if k_rise[i]:
                tt[d] += a
            elif moist:
                tw[d] += a
            if p < n:
                b = g * d_t * _d_harmonic(k[p], k[i]) * dk[p]
                if k_rise[p]:
                    tt[e] += b
                elif moist:
                    tw[e] += b
            if not moist:
                continue
            wj = s * w[j] if j >= 0 else 0.0
            d_w = wj - w[i]
            mm = _harmonic(dw[i], dw[p])
            cc = _cross(same[t], k[i], dw[i], dt[i], k[p], dw[p], dt[p])
            ww[d] -= g * mm
            wt[d] -= g * cc
            if j >= 0:
                ww[e] += g * mm * s
                wt[e] += g * cc * s
            # through D_w, k and D_T of both ends: D_T's pair mean's partial derivatives
            for end in range(2):
                q, o = (i, p) if end == 0 else (p, i)
                if q >= n:
                    continue
                pos = d if end == 0 else e
                ka, da, ta, kb, db, tb = k[q], dw[q], dt[q], k[o], dw[o], dt[o]
                m_dw = _d_harmonic(da, db)
                if _by_harmonic(same[t], ta, tb):  # the harmonic mean of D_T alone
                    c_dw, c_k, c_t = 0.0, 0.0, _d_harmonic(ta, tb)
                else:  # the series rule's partial derivatives
                    h = _harmonic(da, db)
                    big_s = ta / (ka * da) + tb / (kb * db)
                    big_p = 1.0 / ka + 1.0 / kb
                    c_dw = (m_dw * big_s - h * ta / (ka * da * da)) / big_p
                    c_k = h / (big_p * ka * ka) * (big_s / big_p - ta / da)
                    c_t = h / (big_p * ka * da)
                for which in range(3):
                    if which == 0:
                        val = g * (d_w * m_dw + d_t * c_dw) * ddw[q]
                        rise = dw_rise[q]
                    elif which == 1:
                        val = g * d_t * c_k * dk[q]
                        rise = k_rise[q]
                    else:
                        val = g * d_t * c_t * ddt[q]
                        rise = dt_rise[q]
                    if val == 0.0:
                        continue
                    if rise:
                        wt[pos] += val
                    else:
                        ww[pos] += val
