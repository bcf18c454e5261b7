"""The hot loops: small numba kernels over plain arrays, nothing else.

Each parallel loop runs over rows and sums a row in storage order, so the result is
identical to the last bit whatever the number of threads.  Work arrays are passed in:
nothing is allocated per step.
"""

from __future__ import annotations

import numba as nb
import numpy as np


@nb.njit(parallel=True, cache=True, fastmath=False)
def apply_laplacian(indptr, indices, weights, diagonal, field, out):
    """out = L field."""
    for i in nb.prange(diagonal.size):
        acc = diagonal[i] * field[i]
        for k in range(indptr[i], indptr[i + 1]):
            acc += weights[k] * field[indices[k]]
        out[i] = acc


@nb.njit(parallel=True, cache=True)
def euler_heat(indptr, indices, weights, diagonal, diffusivity, source, dt, n_steps, theta, work):
    """n_steps explicit Euler steps of theta' = diffusivity L theta + source, in place."""
    n = diagonal.size
    for _ in range(n_steps):
        for i in nb.prange(n):
            acc = diagonal[i] * theta[i]
            for k in range(indptr[i], indptr[i + 1]):
                acc += weights[k] * theta[indices[k]]
            work[i] = theta[i] + dt * (diffusivity * acc + source[i])
        theta[:] = work


@nb.njit(parallel=True, cache=True)
def euler_coupled(indptr, indices, weights, diagonal, thermal, moisture, cross, source, dt, n_steps,
                  theta, w, work_theta, work_w):
    """n_steps explicit Euler steps of the paper's (9)-(10), in place.

    theta' = thermal L theta + source;  w' = cross L theta + moisture L w.
    One pass over the operator serves both fields.
    """
    n = diagonal.size
    for _ in range(n_steps):
        for i in nb.prange(n):
            lt = diagonal[i] * theta[i]
            lw = diagonal[i] * w[i]
            for k in range(indptr[i], indptr[i + 1]):
                col = indices[k]
                lt += weights[k] * theta[col]
                lw += weights[k] * w[col]
            work_theta[i] = theta[i] + dt * (thermal * lt + source[i])
            work_w[i] = w[i] + dt * (cross * lt + moisture * lw)
        theta[:] = work_theta
        w[:] = work_w


@nb.njit(parallel=True, cache=True)
def axpby(a, x, b, y, out):
    """out = a x + b y."""
    for i in nb.prange(x.size):
        out[i] = a * x[i] + b * y[i]


# Reductions are summed in fixed blocks, then the block sums in order, so a dot product
# is the same to the last bit whatever the number of threads.
_BLOCK = 4096


@nb.njit(parallel=True, cache=True)
def dot(x, y):
    n = x.size
    n_blocks = (n + _BLOCK - 1) // _BLOCK
    partial = np.zeros(n_blocks)
    for b in nb.prange(n_blocks):
        acc = 0.0
        for i in range(b * _BLOCK, min(n, (b + 1) * _BLOCK)):
            acc += x[i] * y[i]
        partial[b] = acc
    total = 0.0
    for b in range(n_blocks):
        total += partial[b]
    return total


@nb.njit(parallel=True, cache=True)
def lanczos_step(indptr, indices, weights, diagonal, sqrt_volume, v, v_prev, beta, u):
    """One Lanczos step on S = M^(1/2) L M^(-1/2): u = S v - beta v_prev - alpha v.

    Returns (alpha, |u|).  M^(-1/2) is applied on the fly: no scaled copy of v.
    """
    for i in nb.prange(diagonal.size):
        acc = diagonal[i] * v[i] / sqrt_volume[i]
        for k in range(indptr[i], indptr[i + 1]):
            col = indices[k]
            acc += weights[k] * v[col] / sqrt_volume[col]
        u[i] = sqrt_volume[i] * acc - beta * v_prev[i]
    alpha = dot(v, u)
    for i in nb.prange(u.size):
        u[i] -= alpha * v[i]
    return alpha, np.sqrt(dot(u, u))
