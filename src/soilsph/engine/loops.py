"""The hot loops: small numba kernels over plain arrays, nothing else.

Each parallel loop runs over rows (a particle's in CSR, a lattice row's on a stencil) and
sums a row in an order fixed by the operator alone, so the result is identical to the
last bit whatever the number of threads.  Work arrays are passed in: nothing is
allocated per step.
"""

from __future__ import annotations

import numba as nb
import numpy as np
from llvmlite import ir
from numba.core import cgutils, types
from numba.extending import intrinsic


@intrinsic
def _prefetch(typingctx, array, index):
    """Ask the caches for ``array[index]`` ahead of its use (LLVM's prefetch: a read, kept
    in every level).  It changes no value and cannot fault; callers keep ``index`` in range
    all the same, so the address is a real element's."""
    sig = types.void(array, index)

    def codegen(context, builder, signature, args):
        arraytype = signature.args[0]
        arr = context.make_array(arraytype)(context, builder, args[0])
        ptr = cgutils.get_item_pointer(context, builder, arraytype, arr, [args[1]],
                                       wraparound=False, boundscheck=False)
        byte_ptr = ir.IntType(8).as_pointer()
        i32 = ir.IntType(32)
        # declare_intrinsic mangles the name for this llvmlite's pointers (p0 or p0i8).
        fn = builder.module.declare_intrinsic(
            "llvm.prefetch", [byte_ptr], ir.FunctionType(ir.VoidType(), [byte_ptr, i32, i32, i32]))
        builder.call(fn, [builder.bitcast(ptr, byte_ptr), i32(0), i32(3), i32(1)])
        return context.get_dummy_value()

    return sig, codegen


@nb.njit(parallel=True, cache=True, fastmath=False)
def apply_laplacian(indptr, indices, weights, diagonal, field, out):
    """out = L field."""
    for i in nb.prange(diagonal.size):
        out[i] = _row_sum(indptr, indices, weights, diagonal, field, i)


# The Euler loops keep their prange in the function itself, and swap buffers by writing
# the two half-steps out: a cached function calling another parallel one crashed when
# loaded from numba's cache, and a prange over arrays chosen in a branch computed wrong
# values (both seen here, numba 0.68).


# Rows are summed with two interleaved accumulators (even and odd entries), then those
# two: with a single accumulator its chain of dependent additions, not memory, limits the
# step while the operator is in cache (docs/measurements.md).  The order is fixed by the
# row alone, so the thread count still cannot change a bit.
_ZERO = np.uint64(0)
_ONE = np.uint64(1)
_TWO = np.uint64(2)


# Each row first asks for the operator entries _AHEAD entries on (about ten rows), one
# row's worth: 32 entries, 64-byte lines of 8 float64 weights or 16 column indices (with
# float32 weights two of the four are repeats, which cost little).  The hardware
# prefetcher alone does not keep one core's stream of operator entries full once the
# operator is out of cache; the distance is the best of those tried (docs/measurements.md).
# Skipped near the end, so every address is a real element's.
_AHEAD = np.uint64(256)
_EIGHT = np.uint64(8)
_SIXTEEN = np.uint64(16)
_TWENTY_FOUR = np.uint64(24)
_SPAN = np.uint64(32)


@nb.njit(inline="always")
def _prefetch_ahead(indices, weights, k):
    start = k + _AHEAD
    if start + _SPAN <= np.uint64(weights.size):
        _prefetch(weights, start)
        _prefetch(weights, start + _EIGHT)
        _prefetch(weights, start + _SIXTEEN)
        _prefetch(weights, start + _TWENTY_FOUR)
        _prefetch(indices, start)
        _prefetch(indices, start + _SIXTEEN)


@nb.njit(inline="always")
def _row_sum(indptr, indices, weights, diagonal, field, i):
    even = diagonal[i] * field[i]
    odd = 0.0
    k, end = indptr[i], indptr[i + 1]
    _prefetch_ahead(indices, weights, k)
    while k + _ONE < end:
        even += weights[k] * field[indices[k]]
        odd += weights[k + _ONE] * field[indices[k + _ONE]]
        k += _TWO
    if k < end:
        even += weights[k] * field[indices[k]]
    return even + odd


@nb.njit(inline="always")
def _row_sums(indptr, indices, weights, diagonal, theta, w, i):
    t_even = diagonal[i] * theta[i]
    w_even = diagonal[i] * w[i]
    t_odd = 0.0
    w_odd = 0.0
    k, end = indptr[i], indptr[i + 1]
    _prefetch_ahead(indices, weights, k)
    while k + _ONE < end:
        c0, c1 = indices[k], indices[k + _ONE]
        g0, g1 = weights[k], weights[k + _ONE]
        t_even += g0 * theta[c0]
        w_even += g0 * w[c0]
        t_odd += g1 * theta[c1]
        w_odd += g1 * w[c1]
        k += _TWO
    if k < end:
        c0, g0 = indices[k], weights[k]
        t_even += g0 * theta[c0]
        w_even += g0 * w[c0]
    return t_even + t_odd, w_even + w_odd


@nb.njit(parallel=True, cache=True)
def euler_heat(indptr, indices, weights, diagonal, diffusivity, source, dt, n_steps, theta, work):
    """n_steps explicit Euler steps of theta' = diffusivity L theta + source, in place.

    The two buffers swap roles each step (no copy back), so a step streams the operator
    and the field once.
    """
    n = diagonal.size
    for half in range(n_steps):
        if half % 2 == 0:
            for i in nb.prange(n):
                lt = _row_sum(indptr, indices, weights, diagonal, theta, i)
                work[i] = theta[i] + dt * (diffusivity * lt + source[i])
        else:
            for i in nb.prange(n):
                lt = _row_sum(indptr, indices, weights, diagonal, work, i)
                theta[i] = work[i] + dt * (diffusivity * lt + source[i])
    if n_steps % 2 == 1:
        theta[:] = work


@nb.njit(parallel=True, cache=True)
def euler_coupled(indptr, indices, weights, diagonal, lam, d_w, d_t, source, dt, n_steps,
                  theta, w, work_theta, work_w):
    """n_steps explicit Euler steps of the paper's (9)-(10), in place.

    theta' = lam L theta + source;  w' = d_t L theta + d_w L w, with lam, d_w and d_t the
    thermal, moisture and thermal-moisture diffusivities.
    One pass over the operator serves both fields; buffers swap instead of copying.
    """
    n = diagonal.size
    for half in range(n_steps):
        if half % 2 == 0:
            for i in nb.prange(n):
                lt, lw = _row_sums(indptr, indices, weights, diagonal, theta, w, i)
                work_theta[i] = theta[i] + dt * (lam * lt + source[i])
                work_w[i] = w[i] + dt * (d_t * lt + d_w * lw)
        else:
            for i in nb.prange(n):
                lt, lw = _row_sums(indptr, indices, weights, diagonal, work_theta, work_w, i)
                theta[i] = work_theta[i] + dt * (lam * lt + source[i])
                w[i] = work_w[i] + dt * (d_t * lt + d_w * lw)
    if n_steps % 2 == 1:
        theta[:] = work_theta
        w[:] = work_w


@nb.njit(parallel=True, cache=True)
def divide(x, by):
    """x /= by in place, on every thread: the same division as NumPy's, element by element,
    so the same bits (Lanczos normalises a vector every step)."""
    for i in nb.prange(x.size):
        x[i] /= by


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


# -- the stencil on one lattice row ----------------------------------------------------
#
# The stencil tuple (``stencil.Stencil.loop_args``), its entries by the names below.
#: Each lattice row's first particle and count (uint64, rows), its first lattice column
#: and which table it uses (int64; the odd rows of a staggered lattice see their
#: neighbours from the other side).
ROW_START, ROW_LENGTH, ROW_X0, ROW_KIND = 0, 1, 2, 3
#: The domain row that offset dy of a row reads, -1 for none (held: zero), and the sign it
#: carries (an image row: its edge's) (rows x dy).
SOURCE_ROW, SOURCE_SIGN = 4, 5
#: Each offset's column shift and the column of SOURCE_ROW that holds its row (int64,
#: kinds x offsets); its weight V_j c_ij; each kind's diagonal, -sum of the weights; the
#: sign of the images beyond a row's first and last columns, 0 where beyond is held (2).
OFFSET_DX, OFFSET_DY, WEIGHT, DIAGONAL, IMAGE_SIGN = 6, 7, 8, 9, 10
#: Each row's coefficient of each offset (rows x offsets) and its segment (rows x offsets x
#: 6, ``_segment``), which depend on the lattice alone (``stencil_segments``).
COEFFICIENT, SEGMENT = 11, 12
#: Each row's fast run and its row pairs' rows, each kind's weights by column class and row
#: pair, and its classes' taps (``stencil._fast_rows``, ``stencil._classes``).
RUN, ROW_PAIR_START, CLASS_WEIGHT, TAPS = 13, 14, 15, 16
#: The rows each parallel task takes (int64, chunks + 1); each task's scratch (chunks x
#: classes, at least 2, times the longest row and RANK_ONE_REACH beyond each end: its G,
#: or a rank-one table's column sums of both fields, one in each half); each chunk's
#: lattice columns, which its tiles cover.
CHUNKS, SCRATCH, CHUNK_COLUMNS = 17, 18, 19
#: The particles outside the fast runs and their terms (``stencil_edges``).
EDGE_ROW_START, EDGE_PARTICLE, EDGE_TERM_START, EDGE_COLUMN, EDGE_VALUE = 20, 21, 22, 23, 24
#: A rank-one table's padded columns and the values they read (``stencil_padding``),
#: empty for the others.
PAD_ROW_START, PAD_COLUMN, PAD_SOURCE, PAD_SIGN = 25, 26, 27, 28
#: The tile width in lattice columns (``stencil.TILE``); how the fast run is summed
#: (BY_OFFSET, BY_SYMMETRY or BY_RANK_ONE, below); a rank-one table's factors a1 / a0 and
#: a2 / a0, the a0^2 that scales their sums back, and its centre's share d - a0^2
#: (``stencil._rank_one``), else 0; the lag, the farthest any row reads from itself, in
#: rows (``_rank_one_pass``).
TILE_WIDTH, SUM, FACTORS, LAG = 29, 30, 31, 32
#
# Where every row the stencil reads is a lattice row holding the columns it needs (all but
# the rows and columns next to an edge), a row is summed the cheapest way its table
# allows.  By symmetry (``stencil._classes``): first each column class's G from the sums
# of row pairs, then each particle's handful of taps into G; on the square lattice that is
# about half the arithmetic of one product per offset, which, not memory, limits the step
# while the fields are in cache.  Both passes take BLOCK classes and row pairs at a time
# so that their terms stay in registers.  A table that is a product of one factor per
# axis (a full five-by-five square, as the Gaussian's at h = spacing) needs less again: a
# pass down the columns, then one along the row, five taps each, over whole rows: the
# columns next to an edge read the field padded as set-up lists it, held values zero and
# images included.  For the other tables, the rest (a row's ends, and whole rows beside
# an edge: few, on a large lattice) reads each particle's terms as listed at set-up,
# which costs less than walking the offsets.
# The fast run goes through a chunk's rows a tile of columns at a time, so that the rows
# it reads again are still near the core (docs/measurements.md).
#
# The row's code is inlined into each parallel loop (called, it costs each row a copy of
# the stencil tuple and its reference counts, which both threads contend for); so all it
# needs is worked out at set-up, and each loop holds one copy of it per way of stepping
# (the Euler loop two: row by row for a rank-one table, tile by tile for the others),
# which keeps numba's first compilation short.


@nb.njit(inline="always")
def _segment(op, r, kind, k, n):
    """Offset k of row r (n particles): (coefficient, index of column 0's source, first and
    end column whose source lies inside its row, that row's first particle, its length,
    the column shift).  No source row: coefficient 0 over the whole row, reading the row
    itself."""
    g = op[OFFSET_DY][kind, k]
    r2 = op[SOURCE_ROW][r, g]
    start = np.int64(op[ROW_START][r])
    if r2 < 0:
        return 0.0, start, np.int64(0), n, start, n, np.int64(0)
    first = np.int64(op[ROW_START][r2])
    length = np.int64(op[ROW_LENGTH][r2])
    shift = op[ROW_X0][r] + op[OFFSET_DX][kind, k] - op[ROW_X0][r2]
    a = min(max(np.int64(0), -shift), n)
    b = max(min(n, length - shift), a)
    return op[SOURCE_SIGN][r, g] * op[WEIGHT][kind, k], first + shift, a, b, first, length, shift


@nb.njit(inline="always")
def _stored_segment(op, r, k):
    """``_segment`` of offset k of row r, as ``stencil_segments`` stored it."""
    seg = op[SEGMENT]
    return (op[COEFFICIENT][r, k], seg[r, k, 0], seg[r, k, 1], seg[r, k, 2], seg[r, k, 3], seg[r, k, 4],
            seg[r, k, 5])


@nb.njit(inline="always")
def _sums(op, r, kind, field, g, width, low, m, jb, eb):
    """G_j (=, or += after the first block of pairs) sum_e W_je (f(row + e) + f(row - e))
    for classes jb .. jb + 2 and row pairs eb .. eb + 2, over m columns from ``low``."""
    base, w = op[ROW_PAIR_START], op[CLASS_WEIGHT]
    p0, q0 = np.uint64(base[r, eb, 0] + low), np.uint64(base[r, eb, 1] + low)
    p1, q1 = np.uint64(base[r, eb + 1, 0] + low), np.uint64(base[r, eb + 1, 1] + low)
    p2, q2 = np.uint64(base[r, eb + 2, 0] + low), np.uint64(base[r, eb + 2, 1] + low)
    g0, g1, g2 = np.uint64(jb * width + low), np.uint64((jb + 1) * width + low), np.uint64((jb + 2) * width + low)
    w00, w01, w02 = w[kind, jb, eb], w[kind, jb, eb + 1], w[kind, jb, eb + 2]
    w10, w11, w12 = w[kind, jb + 1, eb], w[kind, jb + 1, eb + 1], w[kind, jb + 1, eb + 2]
    w20, w21, w22 = w[kind, jb + 2, eb], w[kind, jb + 2, eb + 1], w[kind, jb + 2, eb + 2]
    if eb == 0:
        for t in range(m):
            v0, v1, v2 = field[p0 + t] + field[q0 + t], field[p1 + t] + field[q1 + t], field[p2 + t] + field[q2 + t]
            g[g0 + t] = (w00 * v0 + w01 * v1) + w02 * v2
            g[g1 + t] = (w10 * v0 + w11 * v1) + w12 * v2
            g[g2 + t] = (w20 * v0 + w21 * v1) + w22 * v2
    else:
        for t in range(m):
            v0, v1, v2 = field[p0 + t] + field[q0 + t], field[p1 + t] + field[q1 + t], field[p2 + t] + field[q2 + t]
            g[g0 + t] += (w00 * v0 + w01 * v1) + w02 * v2
            g[g1 + t] += (w10 * v0 + w11 * v1) + w12 * v2
            g[g2 + t] += (w20 * v0 + w21 * v1) + w22 * v2


@nb.njit(inline="always")
def _taps(op, r, kind, out, g, width, lo, m, jb):
    """out (=, or += after the first block) sum_c G_c(x + a_c) + G_c(x + b_c) for classes
    jb .. jb + 2, over m columns from ``lo``."""
    taps = op[TAPS]
    o = op[ROW_START][r] + np.uint64(lo)
    a0, b0 = np.uint64(jb * width + taps[kind, jb, 0] + lo), np.uint64(jb * width + taps[kind, jb, 1] + lo)
    a1 = np.uint64((jb + 1) * width + taps[kind, jb + 1, 0] + lo)
    b1 = np.uint64((jb + 1) * width + taps[kind, jb + 1, 1] + lo)
    a2 = np.uint64((jb + 2) * width + taps[kind, jb + 2, 0] + lo)
    b2 = np.uint64((jb + 2) * width + taps[kind, jb + 2, 1] + lo)
    if jb == 0:
        for t in range(m):
            out[o + t] = ((g[a0 + t] + g[b0 + t]) + (g[a1 + t] + g[b1 + t])) + (g[a2 + t] + g[b2 + t])
    else:
        for t in range(m):
            out[o + t] += ((g[a0 + t] + g[b0 + t]) + (g[a1 + t] + g[b1 + t])) + (g[a2 + t] + g[b2 + t])


@nb.njit(inline="always")
def _row_edges(op, r, field, out):
    """out = L field on lattice row r outside its fast run: each such particle's terms,
    listed at set-up (``stencil_edges``) in the order of the offsets, images included."""
    d = op[DIAGONAL][op[ROW_KIND][r]]
    for e in range(op[EDGE_ROW_START][r], op[EDGE_ROW_START][r + 1]):
        out[op[EDGE_PARTICLE][e]] = _edge_sum(op, e, d, field)


@nb.njit(inline="always")
def _edge_sum(op, e, d, field):
    """L field at the edge particle e of the set-up's list (``stencil_edges``)."""
    i, ptr, col, val = op[EDGE_PARTICLE][e], op[EDGE_TERM_START], op[EDGE_COLUMN], op[EDGE_VALUE]
    acc = d * field[i]
    for q in range(ptr[e], ptr[e + 1]):
        acc += val[q] * field[col[q]]
    return acc


@nb.njit(inline="always")
def _axpy8(out, o, field, p0, p1, p2, p3, p4, p5, p6, p7, c0, c1, c2, c3, c4, c5, c6, c7, m):
    for t in range(m):
        out[o + t] += (((c0 * field[p0 + t] + c1 * field[p1 + t]) + (c2 * field[p2 + t] + c3 * field[p3 + t]))
                       + ((c4 * field[p4 + t] + c5 * field[p5 + t]) + (c6 * field[p6 + t] + c7 * field[p7 + t])))


@nb.njit(inline="always")
def _by_offset(op, r, field, out, lo, hi):
    """out = L field on columns [lo, hi) of row r's fast run, one product per offset, eight
    offsets to a pass: for the tables whose symmetry saves too little (``stencil._classes``)."""
    start = op[ROW_START][r] + np.uint64(lo)
    m = np.uint64(hi - lo)
    d = op[DIAGONAL][op[ROW_KIND][r]]
    for t in range(m):
        out[start + t] = d * field[start + t]
    c, seg = op[COEFFICIENT], op[SEGMENT]
    k = 0
    while k + 8 <= c.shape[1]:
        _axpy8(out, start, field, np.uint64(seg[r, k, 0] + lo), np.uint64(seg[r, k + 1, 0] + lo),
               np.uint64(seg[r, k + 2, 0] + lo), np.uint64(seg[r, k + 3, 0] + lo), np.uint64(seg[r, k + 4, 0] + lo),
               np.uint64(seg[r, k + 5, 0] + lo), np.uint64(seg[r, k + 6, 0] + lo), np.uint64(seg[r, k + 7, 0] + lo),
               c[r, k], c[r, k + 1], c[r, k + 2], c[r, k + 3], c[r, k + 4], c[r, k + 5], c[r, k + 6], c[r, k + 7], m)
        k += 8
    while k < c.shape[1]:
        p, ck = np.uint64(seg[r, k, 0] + lo), c[r, k]
        for t in range(m):
            out[start + t] += ck * field[p + t]
        k += 1


@nb.njit(inline="always")
def _columns(op, r, field, g, o, low, m):
    """g[o + t] = sum_dy (a_|dy| / a0) f(row + dy, low + t) for t < m: the rank-one table's
    pass down the columns of row r, from its row pairs' rows, where all five hold the
    columns.  Divided by a0, the row's own term needs no product."""
    base, a = op[ROW_PAIR_START], op[FACTORS]
    p0 = np.uint64(base[r, 0, 0] + low)
    p1, q1 = np.uint64(base[r, 1, 0] + low), np.uint64(base[r, 1, 1] + low)
    p2, q2 = np.uint64(base[r, 2, 0] + low), np.uint64(base[r, 2, 1] + low)
    c1, c2 = a[0], a[1]
    for t in range(m):
        g[o + t] = field[p0 + t] + (c1 * (field[p1 + t] + field[q1 + t]) + c2 * (field[p2 + t] + field[q2 + t]))


@nb.njit(inline="always")
def _rank_one_columns(op, r, field, g, at, first, end):
    """g[at + c - first] = sum_dy (a_|dy| / a0) F(row + dy, c) for the columns c in [first, end)
    of row r (some beyond the row's ends), F the field padded as the stencil reads it:
    by ``_columns`` where all five rows hold the column (``op[RUN][r, 2:]``), elsewhere
    from the values set-up lists (``stencil_padding``), the same sum in the same order.
    So a rank-one table needs no edge terms: a row's few padded columns cost less than
    its end particles' term lists (docs/measurements.md)."""
    low = min(max(op[RUN][r, 2], first), end)
    high = max(min(op[RUN][r, 3], end), low)
    _columns(op, r, field, g, at + np.uint64(low - first), low, np.uint64(high - low))
    c1, c2 = op[FACTORS][0], op[FACTORS][1]
    column, i, s = op[PAD_COLUMN], op[PAD_SOURCE], op[PAD_SIGN]
    for j in range(op[PAD_ROW_START][r], op[PAD_ROW_START][r + 1]):
        c = column[j]
        if first <= c < end:
            # s f, or zero where held (s = 0: its particle is only a stand-in).
            f0 = s[j, 0] * field[i[j, 0]] if s[j, 0] != 0.0 else 0.0
            f1 = s[j, 1] * field[i[j, 1]] if s[j, 1] != 0.0 else 0.0
            f2 = s[j, 2] * field[i[j, 2]] if s[j, 2] != 0.0 else 0.0
            f3 = s[j, 3] * field[i[j, 3]] if s[j, 3] != 0.0 else 0.0
            f4 = s[j, 4] * field[i[j, 4]] if s[j, 4] != 0.0 else 0.0
            g[at + np.uint64(c - first)] = f0 + (c1 * (f1 + f2) + c2 * (f3 + f4))


@nb.njit(inline="always")
def _across(c1, c2, g, c):
    """sum_dx (a_|dx| / a0) g(c + dx) at the index c of ``g`` (``_rank_one_columns``): L f
    is a0^2 times it, plus the centre's share of f."""
    return g[c] + (c1 * (g[c - _ONE] + g[c + _ONE]) + c2 * (g[c - _TWO] + g[c + _TWO]))


@nb.njit(inline="always")
def _tile_columns(op, r, tile):
    """The columns (first, end) of row r's fast run that lie in lattice columns [tile,
    tile + the tile width); first >= end where none do."""
    x0 = op[ROW_X0][r]
    return max(op[RUN][r, 0], tile - x0), min(op[RUN][r, 1], tile + op[TILE_WIDTH] - x0)


@nb.njit(inline="always")
def _row_fast(op, r, field, out, g, tile):
    """out = L field on the columns of lattice row r's fast run that lie in lattice
    columns [tile, tile + the tile width), summed as ``op[SUM]`` says, ``g`` the task's
    scratch; returns those columns (first, end) within the row."""
    lo, hi = _tile_columns(op, r, tile)
    if lo < hi and op[SUM] == BY_OFFSET:
        _by_offset(op, r, field, out, lo, hi)
    elif lo < hi and op[SUM] == BY_RANK_ONE:
        _rank_one_columns(op, r, field, g, _ZERO, lo - RANK_ONE_REACH, hi + RANK_ONE_REACH)
        c1, c2, square, centre = op[FACTORS][0], op[FACTORS][1], op[FACTORS][2], op[FACTORS][3]
        start = op[ROW_START][r]
        for t in range(np.uint64(lo), np.uint64(hi)):  # g holds column lo at _REACH
            out[start + t] = square * _across(c1, c2, g, t - np.uint64(lo) + _REACH) + centre * field[start + t]
    elif lo < hi:
        kind = op[ROW_KIND][r]
        classes, pairs = op[CLASS_WEIGHT].shape[1], op[CLASS_WEIGHT].shape[2]
        width = g.size // classes
        low = lo + (op[RUN][r, 2] - op[RUN][r, 0])
        span = np.uint64(hi + (op[RUN][r, 3] - op[RUN][r, 1]) - low)
        for jb in range(0, classes, BLOCK):
            for eb in range(0, pairs, BLOCK):
                _sums(op, r, kind, field, g, width, low, span, jb, eb)
        for jb in range(0, classes, BLOCK):
            _taps(op, r, kind, out, g, width, lo, np.uint64(hi - lo), jb)
    return lo, max(lo, hi)


#: ``_sums`` and ``_taps`` take column classes and row pairs this many at a time (their
#: code is written out for it); ``stencil._classes`` pads its tables to whole blocks.
BLOCK = 3

#: How a row's fast run is summed (``op[SUM]``).
BY_OFFSET, BY_SYMMETRY, BY_RANK_ONE = 0, 1, 2
SUMS = (BY_OFFSET, BY_SYMMETRY, BY_RANK_ONE)
#: A rank-one table's reach in rows and columns: its taps are written out for a
#: five-by-five square (``_columns``, ``_rank_one_columns``, ``_across``; ``stencil._rank_one``).
RANK_ONE_REACH = 2
_REACH = np.uint64(RANK_ONE_REACH)


@nb.njit(cache=True)
def stencil_segments(op):
    """Each row's segment of each offset (``_segment``: its coefficient, and the index of
    column 0's source, first and end column inside the source row, that row's first
    particle, its length and the column shift), from which the set-up lists every term
    (``_source``)."""
    rows_total = op[ROW_START].size
    count = op[WEIGHT].shape[1]
    coefficient = np.zeros((rows_total, count))
    segment = np.zeros((rows_total, count, 6), dtype=np.int64)
    for r in range(rows_total):
        kind = op[ROW_KIND][r]
        n = np.int64(op[ROW_LENGTH][r])
        for k in range(count):
            c, base, a, b, first, length, shift = _segment(op, r, kind, k, n)
            coefficient[r, k] = c
            segment[r, k, 0], segment[r, k, 1], segment[r, k, 2] = base, a, b
            segment[r, k, 3], segment[r, k, 4], segment[r, k, 5] = first, length, shift
    return coefficient, segment


# -- the stencil's loops ------------------------------------------------------------------
#
# The same steps on a stencil (``stencil.Stencil``): each parallel loop runs over chunks
# of lattice rows, each with its own scratch, and a row is summed in an order fixed by
# the stencil alone, whatever chunk it falls in.  Heat alone passes empty moisture arrays.


@nb.njit(parallel=True, cache=True)
def stencil_apply(op, field, out):
    """out = L field."""
    for c in nb.prange(op[CHUNKS].size - 1):
        _stencil_chunk(op, c, op[SCRATCH][c], field, out)


@nb.njit(inline="always")
def _stencil_chunk(op, c, g, field, out):
    """out = L field on chunk c's rows: their edges, then their fast runs tile by tile,
    ``g`` the chunk's scratch."""
    rows = range(op[CHUNKS][c], op[CHUNKS][c + 1])
    for r in rows:
        _row_edges(op, r, field, out)
    for tile in range(op[CHUNK_COLUMNS][c, 0], op[CHUNK_COLUMNS][c, 1], op[TILE_WIDTH]):
        for r in rows:
            _row_fast(op, r, field, out, g, tile)


@nb.njit(inline="always")
def _update(op, r, first, end, lam, d_w, d_t, source, dt, theta, w, out_theta, out_w):
    """The explicit Euler update of columns [first, end) of row r, whose L the outputs
    hold, in place."""
    start = op[ROW_START][r]
    if w.size == 0:
        for t in range(np.uint64(first), np.uint64(end)):
            i = start + t
            out_theta[i] = theta[i] + dt * (lam * out_theta[i] + source[i])
    else:
        for t in range(np.uint64(first), np.uint64(end)):
            i = start + t
            lt, lw = out_theta[i], out_w[i]
            out_theta[i] = theta[i] + dt * (lam * lt + source[i])
            out_w[i] = w[i] + dt * (d_t * lt + d_w * lw)


@nb.njit(inline="always")
def _rank_one_update(op, r, g, lam, d_w, d_t, source, sourced, dt, theta, w, out_theta, out_w):
    """One explicit Euler step of lattice row r alone, for a rank-one table, the whole row
    in one pass: both fields' passes down the columns land in the scratch
    (``_rank_one_columns``), and each particle's sums along the row go straight into its
    update, whose coefficients absorb dt, the diffusivities and L's a0^2 and centre: 34
    operations a particle-step without a source, against 40 for L then the update (the
    values differ at round-off; docs/measurements.md).  A row with no source (``sourced``
    false) does not read the source array."""
    c1, c2, square, centre = op[FACTORS][0], op[FACTORS][1], op[FACTORS][2], op[FACTORS][3]
    start, n = op[ROW_START][r], op[ROW_LENGTH][r]
    other = np.uint64(g.size // 2)  # w's columns (the scratch's second half: ``op[SCRATCH]``)
    end = np.int64(n) + RANK_ONE_REACH
    # theta + dt (lam L theta + s) = own theta + by_sum S(theta) + dt s, where L f is
    # a0^2 S(f) + the centre's share of f, S the sums along the row (``_across``).
    own, by_sum = 1.0 + dt * lam * centre, dt * lam * square
    _rank_one_columns(op, r, theta, g, _ZERO, -RANK_ONE_REACH, end)
    if w.size == 0 and sourced:
        for t in range(n):
            i = start + t
            out_theta[i] = (own * theta[i] + by_sum * _across(c1, c2, g, t + _REACH)) + dt * source[i]
        return
    if w.size == 0:
        for t in range(n):
            i = start + t
            out_theta[i] = own * theta[i] + by_sum * _across(c1, c2, g, t + _REACH)
        return
    _rank_one_columns(op, r, w, g, other, -RANK_ONE_REACH, end)
    # w + dt (d_t L theta + d_w L w), the same way.
    own_w, w_by_sum, w_by_theta, w_by_theta_sum = (1.0 + dt * d_w * centre, dt * d_w * square, dt * d_t * centre,
                                                   dt * d_t * square)
    if sourced:
        for t in range(n):
            i = start + t
            st, sw = _across(c1, c2, g, t + _REACH), _across(c1, c2, g, other + t + _REACH)
            out_theta[i] = (own * theta[i] + by_sum * st) + dt * source[i]
            out_w[i] = ((own_w * w[i] + w_by_sum * sw) + w_by_theta_sum * st) + w_by_theta * theta[i]
        return
    for t in range(n):
        i = start + t
        st, sw = _across(c1, c2, g, t + _REACH), _across(c1, c2, g, other + t + _REACH)
        out_theta[i] = own * theta[i] + by_sum * st
        out_w[i] = ((own_w * w[i] + w_by_sum * sw) + w_by_theta_sum * st) + w_by_theta * theta[i]


@nb.njit(inline="always")
def _rank_one_pass(op, c, fill, count, g, lam, d_w, d_t, source, sourced, dt, theta, w, work_theta, work_w):
    """``count`` explicit Euler steps of chunk c's rows for a rank-one table in one pass over
    them, the buffers taking turns (fields to work, work to fields, ...), so that the
    fields cross memory once for all of them.  Step s of row r - s lag follows step s - 1
    of row r - (s - 1) lag: the rows it reads (within ``lag``) hold step s - 1 and no row
    still to be read has step s + 1.  Near a boundary between chunks step s leaves the s
    lag rows on each side, whose neighbours the other chunk's thread writes; they take
    their steps in a second pass (``fill``), step by step, each chunk those at its first
    row, after every chunk's first pass.  A chunk must span (2 count - 1) lag rows
    (``_steps_per_pass``), so that the zone at its first row, with the rows it reads, stays
    clear of the zone at its end, which another thread fills."""
    bounds, lag = op[CHUNKS], op[LAG]
    last = bounds.size - 2
    first, end, rows = bounds[c], bounds[c + 1], bounds[last + 1]
    # One call site for the row's step (each is a copy of its code).  In the first pass
    # i is the row that step 0 reaches and step j takes row i - j lag; in the second, i is
    # the step and j the row from the zone's start.  The first pass holds each step to the
    # chunk's rows less s lag at each boundary with another chunk; a zone lies within the
    # rows, so the second needs no bounds.
    outer = range(first, end + (count - 1) * lag) if not fill else range(1 if c > 0 else count, count)
    for i in outer:
        inner = count if not fill else 2 * i * lag
        for j in range(inner):
            s, x = (j, i - j * lag) if not fill else (i, first - i * lag + j)
            low = first + s * lag if c > 0 and not fill else 0
            high = end - s * lag if c < last and not fill else rows
            if low <= x < high:
                a_theta, a_w, b_theta, b_w = (theta, w, work_theta, work_w) if s % 2 == 0 else \
                    (work_theta, work_w, theta, w)
                _rank_one_update(op, x, g, lam, d_w, d_t, source, sourced[x], dt, a_theta, a_w, b_theta, b_w)


#: A rank-one table's explicit steps per pass over the rows (``_rank_one_pass``), fewer
#: where the chunks are too short for them.  Each pass moves the fields once; the rows
#: its steps keep in cache grow with it (docs/measurements.md).
STEPS_PER_PASS = 4


@nb.njit(inline="always")
def _steps_per_pass(op):
    """The most steps a pass of a rank-one table can take, up to ``STEPS_PER_PASS``, with
    every chunk spanning (2 count - 1) lag rows; one chunk always takes
    ``STEPS_PER_PASS``: it has no boundary to fill."""
    bounds, lag = op[CHUNKS], op[LAG]
    count = STEPS_PER_PASS
    for c in range(bounds.size - 1 if bounds.size > 2 else 0):
        while count > 1 and bounds[c + 1] - bounds[c] < (2 * count - 1) * lag:
            count -= 1
    return count


@nb.njit(inline="always")
def _euler_chunk(op, c, g, lam, d_w, d_t, source, dt, theta, w, out_theta, out_w):
    """One explicit Euler step of chunk c's rows, for a table not of rank one: L lands in the outputs, which the update
    then overwrites in place, tile by tile while they are in cache.  The fields take
    turns through one copy of each part of the row's code."""
    fields = 1 if w.size == 0 else 2
    rows = range(op[CHUNKS][c], op[CHUNKS][c + 1])
    for r in rows:
        for f in range(fields):
            field, out = (theta, out_theta) if f == 0 else (w, out_w)
            _row_edges(op, r, field, out)
    for tile in range(op[CHUNK_COLUMNS][c, 0], op[CHUNK_COLUMNS][c, 1], op[TILE_WIDTH]):
        for r in rows:
            lo, hi = 0, 0
            for f in range(fields):
                field, out = (theta, out_theta) if f == 0 else (w, out_w)
                lo, hi = _row_fast(op, r, field, out, g, tile)
            _update(op, r, lo, hi, lam, d_w, d_t, source, dt, theta, w, out_theta, out_w)
    for r in rows:
        _update(op, r, 0, op[RUN][r, 0], lam, d_w, d_t, source, dt, theta, w, out_theta, out_w)
        _update(op, r, op[RUN][r, 1], op[ROW_LENGTH][r], lam, d_w, d_t, source, dt, theta, w, out_theta, out_w)


@nb.njit(parallel=True, cache=True)
def stencil_euler(op, lam, d_w, d_t, source, dt, n_steps, theta, w, work_theta, work_w):
    """n_steps explicit Euler steps of the paper's (9)-(10) in place, as ``euler_coupled``
    (heat alone: w and work_w empty); the buffers swap roles each step."""
    bounds = op[CHUNKS]
    # A rank-one table takes its steps several to a pass (``_rank_one_pass``): on the
    # largest lattices its step is bounded by the bytes it moves, and the pass moves the
    # fields once.  It reads the source only on the rows that have one, marked at each
    # call (a schedule changes the source between calls), not at each step.
    rank_one = op[SUM] == BY_RANK_ONE
    sourced = np.zeros(op[ROW_START].size if rank_one else 0, dtype=np.bool_)
    for r in nb.prange(sourced.size):
        # Every value, not up to the first that is not zero: a loop that may stop early
        # does not vectorise, and most rows have none (docs/measurements.md).
        start, seen = op[ROW_START][r], False
        for t in range(op[ROW_LENGTH][r]):
            seen |= source[start + t] != 0.0
        sourced[r] = seen
    most = _steps_per_pass(op) if rank_one else 1
    done, odd = 0, False
    while done < n_steps:
        count = min(most, n_steps - done)
        a_theta, a_w, b_theta, b_w = (work_theta, work_w, theta, w) if odd else (theta, w, work_theta, work_w)
        for fill in range(2 if count > 1 and bounds.size > 2 else 1):
            for c in nb.prange(bounds.size - 1):  # one loop: each is a copy of the row's code
                if rank_one:
                    _rank_one_pass(op, c, fill == 1, count, op[SCRATCH][c], lam, d_w, d_t, source, sourced, dt,
                                   a_theta, a_w, b_theta, b_w)
                else:
                    _euler_chunk(op, c, op[SCRATCH][c], lam, d_w, d_t, source, dt, a_theta, a_w, b_theta, b_w)
        done += count
        odd ^= count % 2 == 1
    if odd:
        theta[:] = work_theta
        w[:] = work_w


@nb.njit(parallel=True, cache=True)
def stencil_lanczos_step(op, v, v_prev, beta, u):
    """``lanczos_step`` on a stencil, whose particles share one volume: S = L.

    Each dot product is summed row by row as the row is written, then the rows in order,
    which saves two passes over the fields (a quarter of the spectral bound's set-up
    time) and still fixes every sum's order by the rows alone.
    """
    rows, bounds = op[ROW_START].size, op[CHUNKS]
    partial = np.empty(rows)
    for c in nb.prange(bounds.size - 1):
        _stencil_chunk(op, c, op[SCRATCH][c], v, u)
        for r in range(bounds[c], bounds[c + 1]):
            partial[r] = _row_update_dot(op, r, u, beta, v_prev, v)
    alpha = _in_order(partial)
    for r in nb.prange(rows):
        partial[r] = _row_update_dot(op, r, u, alpha, v, u)
    return alpha, np.sqrt(_in_order(partial))


@nb.njit(inline="always")
def _row_update_dot(op, r, u, c, x, y):
    """u -= c x on lattice row r, then the row's sum of y u."""
    first, n = op[ROW_START][r], op[ROW_LENGTH][r]
    for t in range(n):
        u[first + t] -= c * x[first + t]
    return _row_dot(y, u, first, n)


@nb.njit(inline="always")
def _in_order(values):
    total = 0.0
    for k in range(values.size):
        total += values[k]
    return total


@nb.njit(inline="always")
def _row_dot(x, y, first, n):
    """sum of x y over one row, with two interleaved accumulators (see ``_row_sum``)."""
    even, odd = 0.0, 0.0
    t = np.uint64(0)
    while t + _ONE < n:
        even += x[first + t] * y[first + t]
        odd += x[first + t + _ONE] * y[first + t + _ONE]
        t += _TWO
    if t < n:
        even += x[first + t] * y[first + t]
    return even + odd


# -- the stencil's set-up ----------------------------------------------------------------


@nb.njit(inline="always")
def _padded_source(op, r, k, x):
    """(particle, sign) of what row r reads at its row offset k (``op[SOURCE_ROW]``'s
    column) and lattice column x: the particle itself (sign 1), an image's carrier with
    the image's signs, or (-1, 0) where held.  The rule ``_source`` applies from the stored
    segments, for a lattice column rather than an offset; ``_source`` built on this one
    made counting the entries at 1e6 particles 0.09 s against 0.002 (docs/measurements.md)."""
    r2 = op[SOURCE_ROW][r, k]
    if r2 < 0:
        return np.int64(-1), 0.0
    sign, n = op[SOURCE_SIGN][r, k], np.int64(op[ROW_LENGTH][r2])
    c = x - op[ROW_X0][r2]
    if c < 0:
        c, sign = -1 - c, sign * op[IMAGE_SIGN][0]
    elif c >= n:
        c, sign = 2 * n - 1 - c, sign * op[IMAGE_SIGN][1]
    return (np.int64(op[ROW_START][r2]) + c, sign) if sign != 0.0 else (np.int64(-1), 0.0)


@nb.njit(inline="always")
def _source(op, r, k, t):
    """(particle, coefficient) that offset k of column t of row r reads; particle -1: held."""
    c, base, a, b, first, length, shift = _stored_segment(op, r, k)
    if c == 0.0:
        return np.int64(-1), 0.0
    if t < a:
        c *= op[IMAGE_SIGN][0]
        return (first - 1 - (t + shift), c) if c != 0.0 else (np.int64(-1), 0.0)
    if t >= b:
        c *= op[IMAGE_SIGN][1]
        return (first + 2 * length - 1 - (t + shift), c) if c != 0.0 else (np.int64(-1), 0.0)
    return base + t, c


@nb.njit(cache=True)
def stencil_padding(op):
    """A rank-one table's padded columns (``_rank_one_columns``): each row's columns in
    [-RANK_ONE_REACH, length + RANK_ONE_REACH) outside its fast ones (``op[RUN][r, 2:]``),
    and for each the particle and sign of each of the five values it sums, in
    ``_columns``' order (the row itself, then the rows +1 and -1, then +2 and -2), as
    ``_padded_source`` finds them (a held value: particle 0, sign 0).  Returns (first
    entry of each row (rows + 1), column, particles (entries x 5), signs (entries x 5))."""
    rows_total, reach, mid = op[ROW_START].size, RANK_ONE_REACH, (op[SOURCE_ROW].shape[1] - 1) // 2
    total = 0
    for r in range(rows_total):
        total += np.int64(op[ROW_LENGTH][r]) + 2 * reach - max(op[RUN][r, 3] - op[RUN][r, 2], 0)
    row_ptr = np.zeros(rows_total + 1, dtype=np.uint64)
    column = np.empty(total, dtype=np.int64)
    particle = np.zeros((total, 5), dtype=np.uint64)
    sign = np.zeros((total, 5))
    j = 0
    for r in range(rows_total):
        row_ptr[r] = j
        low, high = op[RUN][r, 2], max(op[RUN][r, 3], op[RUN][r, 2])
        for c in range(-reach, np.int64(op[ROW_LENGTH][r]) + reach):
            if low <= c < high:
                continue
            column[j] = c
            for m in range(5):  # the row, then each pair e's rows as ``_columns`` sums them: +e, -e
                e, side = (m + 1) // 2, (m + 1) % 2
                q, s = _padded_source(op, r, mid + e - 2 * e * side, op[ROW_X0][r] + c)
                if q >= 0:
                    particle[j, m], sign[j, m] = q, s
            j += 1
    row_ptr[rows_total] = j
    return row_ptr, column, particle, sign


@nb.njit(cache=True)
def stencil_triplets(op):
    """The stencil's off-diagonal terms as (row, column, value) triplets, one per particle
    and offset that reads a particle (a column may repeat; an image of the row's own
    particle gives its own row as column), for scipy to sum into a matrix."""
    rows_total = op[ROW_START].size
    count = op[WEIGHT].shape[1]
    size = 0
    for r in range(rows_total):
        size += np.int64(op[ROW_LENGTH][r]) * count
    row = np.empty(size, dtype=np.int64)
    col = np.empty(size, dtype=np.int64)
    val = np.empty(size)
    m = 0
    for r in range(rows_total):
        start = np.int64(op[ROW_START][r])
        for t in range(np.int64(op[ROW_LENGTH][r])):
            for k in range(count):
                j, c = _source(op, r, k, t)
                if j >= 0:
                    row[m], col[m], val[m] = start + t, j, c
                    m += 1
    return row[:m], col[:m], val[:m]


@nb.njit(cache=True)
def stencil_edges(op):
    """The particles outside each row's fast run and their terms: (first entry of each
    row's particles (rows + 1), particle, first term of each particle, column, value),
    the terms in the order of the offsets, the coefficient with its signs, as the
    stencil reads them (``_source``)."""
    rows_total = op[ROW_START].size
    count = op[WEIGHT].shape[1]
    total = 0
    for r in range(rows_total):
        total += np.int64(op[ROW_LENGTH][r]) - (op[RUN][r, 1] - op[RUN][r, 0])
    row_ptr = np.zeros(rows_total + 1, dtype=np.uint64)
    particle = np.empty(total, dtype=np.uint64)
    ptr = np.zeros(total + 1, dtype=np.uint64)
    col = np.empty(total * count, dtype=np.uint64)
    val = np.empty(total * count)
    e, q = 0, 0
    for r in range(rows_total):
        row_ptr[r] = e
        start = np.int64(op[ROW_START][r])
        lo, hi = op[RUN][r, 0], op[RUN][r, 1]
        for t in range(np.int64(op[ROW_LENGTH][r])):
            if lo <= t < hi:
                continue
            particle[e], ptr[e] = start + t, q
            for k in range(count):
                j, c = _source(op, r, k, t)
                if j >= 0:
                    col[q], val[q] = j, c
                    q += 1
            e += 1
    row_ptr[rows_total], ptr[e] = e, q
    return row_ptr, particle, ptr, col[:q].copy(), val[:q].copy()


@nb.njit(cache=True)
def stencil_entries(op, direct):
    """How many entries the operator's CSR form stores off its diagonal: per particle, the
    distinct particles other than itself that its offsets read.

    ``direct[r, g]`` says that offset row g of row r is the lattice row itself, not an
    image; a particle whose every offset reads such rows inside their extent reads one
    distinct neighbour per offset, and only the others are counted one by one.
    """
    rows_total = op[ROW_START].size
    count = op[WEIGHT].shape[1]
    seen = np.empty(count, dtype=np.int64)
    total = 0
    for r in range(rows_total):
        kind = op[ROW_KIND][r]
        n = np.int64(op[ROW_LENGTH][r])
        start = np.int64(op[ROW_START][r])
        lo, hi, reading = np.int64(0), n, 0
        all_direct = True
        for k in range(count):
            c, _, a, b, _, _, _ = _stored_segment(op, r, k)
            if c != 0.0:
                reading += 1
                lo, hi = max(lo, a), min(hi, b)
                all_direct = all_direct and direct[r, op[OFFSET_DY][kind, k]]
        if not all_direct:
            lo, hi = n, n
        hi = max(lo, hi)
        total += (hi - lo) * reading
        for t in range(n):
            if lo <= t < hi:
                continue
            found = 0
            for k in range(count):
                j, _ = _source(op, r, k, t)
                if j < 0 or j == start + t:
                    continue
                new = True
                for q in range(found):
                    if seen[q] == j:
                        new = False
                        break
                if new:
                    seen[found] = j
                    found += 1
            total += found
    return total


@nb.njit(cache=True)
def row_totals(indptr, values):
    """Each row's sum of ``values``, in float64 (zero for an empty row)."""
    n = indptr.size - 1
    out = np.zeros(n)
    for i in range(n):
        acc = 0.0
        for k in range(indptr[i], indptr[i + 1]):
            acc += values[k]
        out[i] = acc
    return out


@nb.njit(cache=True)
def _sort_row(cols, vals, start, stop):
    """Insertion sort of one short row by column (rows hold a few dozen entries)."""
    for a in range(start + 1, stop):
        c, v = cols[a], vals[a]
        b = a - 1
        while b >= start and cols[b] > c:
            cols[b + 1] = cols[b]
            vals[b + 1] = vals[b]
            b -= 1
        cols[b + 1] = c
        vals[b + 1] = v


@nb.njit(cache=True)
def csr_counts(n_inner, first, second, coefficient, volume, carrier, sign, indptr, diagonal):
    """First pass of ``operator.csr_from_pairs``: row pointers and the diagonal, in place.

    Pair (i, j) with coefficient c gives row i an entry at the column of j, and row j one
    at column i; only rows of domain particles (index < n_inner) are kept.  A particle
    beyond the domain (index n_inner + m) carries ``sign[m]`` times the value of domain
    particle ``carrier[m]`` (a mirror image), or zero where ``carrier[m] < 0`` (the held
    layer, whose entries go to the diagonal alone); an image of the row's own particle
    lands on the diagonal too.  ``indptr`` and ``diagonal`` come in zeroed.
    """
    for k in range(first.size):
        i, j = first[k], second[k]
        if i < n_inner:
            diagonal[i] -= volume[j] * coefficient[k]
        if j < n_inner:
            diagonal[j] -= volume[i] * coefficient[k]
        if i < n_inner and j < n_inner:
            indptr[i + 1] += 1
            indptr[j + 1] += 1
        elif i < n_inner:
            col = carrier[j - n_inner]
            if col == i:
                diagonal[i] += sign[j - n_inner] * volume[j] * coefficient[k]
            elif col >= 0:
                indptr[i + 1] += 1
    for r in range(n_inner):
        indptr[r + 1] += indptr[r]


@nb.njit(cache=True)
def csr_fill(n_inner, first, second, coefficient, volume, carrier, sign, indptr, cols, vals):
    """Second pass: row i gets V_j c at the column of j, row j gets V_i c at column i (an
    image's entry carries its sign).  Rows end sorted by column, so the result does not
    depend on the order the pairs came in."""
    cursor = indptr[:-1].copy()
    for k in range(first.size):
        i, j = first[k], second[k]
        if i < n_inner and j < n_inner:
            cols[cursor[i]] = j
            vals[cursor[i]] = volume[j] * coefficient[k]
            cursor[i] += 1
            cols[cursor[j]] = i
            vals[cursor[j]] = volume[i] * coefficient[k]
            cursor[j] += 1
        elif i < n_inner:
            col = carrier[j - n_inner]
            if col >= 0 and col != i:
                cols[cursor[i]] = col
                vals[cursor[i]] = sign[j - n_inner] * volume[j] * coefficient[k]
                cursor[i] += 1
    for r in range(n_inner):
        _sort_row(cols, vals, indptr[r], indptr[r + 1])


@nb.njit(cache=True)
def csr_merge(indptr, cols, vals):
    """Sum the entries of a row that share a column (a particle and its image both within
    reach), in place; returns the new row pointers and the number of entries kept."""
    out_ptr = np.zeros_like(indptr)
    w = 0
    for r in range(indptr.size - 1):
        start = w
        for k in range(indptr[r], indptr[r + 1]):
            if w > start and cols[w - 1] == cols[k]:
                vals[w - 1] += vals[k]
            else:
                cols[w] = cols[k]
                vals[w] = vals[k]
                w += 1
        out_ptr[r + 1] = w
    return out_ptr, w
