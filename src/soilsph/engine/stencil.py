"""The SPH operator on a lattice, applied as a stencil: no neighbour search, no stored pairs.

On the rectangular and staggered lattices every domain particle sees its neighbours at
the same offsets with the same weights, so L is one small table of (offset, weight)
per kind of row, applied row by row to the fields as the geometry stores them
(``geometry.Lattice``).  What lies beyond the domain is padding: held particles read as
zero (their value in the engine's variables), mirror images as their carrier's value
times their edge's sign.  Both enter the diagonal exactly as in ``operator.assemble``, so
the two paths are the same operator to round-off.

The corrected operator needs no factor per particle here: each particle's factor is
2 dim / sum_j V_j c_ij r_ij^2, and on a lattice whose every point within reach is present
(which ``build`` requires) that sum is the same for every particle, so every pair's mean
factor is that one number and the corrected operator is the Brookshaw table scaled by it.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
import scipy.sparse as sp

from . import loops
from .geometry import Lattice, Particles
from .kernels import KERNELS
from .operator import LinearOperator


@dataclass(frozen=True)
class Table:
    """The stencil's weights: for each kind of row (one, or the even and odd rows of a
    staggered lattice), each offset's column and row shift and its weight V_j c_ij."""

    dx: np.ndarray  # int64 (kinds, offsets)
    dy: np.ndarray  # int64 (kinds, offsets)
    weight: np.ndarray  # float64 (kinds, offsets), 1/m^2
    distance: float  # the farthest offset, m

    @property
    def diagonal(self) -> np.ndarray:
        """-sum of each kind's weights, 1/m^2: every neighbour counts, held ones too."""
        return -self.weight.sum(axis=1)


def table(kernel: str, smoothing_ratio: float, spacing: float, staggered: bool, corrected: bool) -> Table:
    """The weights of ``kernel`` on the lattice of ``spacing``, offsets ordered by row then column."""
    spec = KERNELS[kernel]
    h = smoothing_ratio * spacing
    most = int(np.ceil(spec.support * smoothing_ratio)) + 1
    dy, dx = (g.ravel() for g in np.meshgrid(np.arange(-most, most + 1), np.arange(-most, most + 1), indexing="ij"))
    per_kind = []
    for kind in (0, 1) if staggered else (0,):
        # The odd rows of a staggered lattice sit half a column right of the even ones.
        shift = 0.5 * ((kind + dy) % 2 - kind) if staggered else np.zeros(dx.size)
        distance = spacing * np.hypot(dx + shift, dy)
        c = 2.0 * spec.minus_gradient_over_r(distance, h, 2)
        keep = (c > 0) & (distance > 0)
        weight = spacing**2 * c[keep]
        if corrected:
            weight = weight * (4.0 / np.sum(weight * distance[keep] ** 2))
        per_kind.append((dx[keep], dy[keep], weight, distance[keep].max()))
    if len({len(k[0]) for k in per_kind}) != 1:
        raise AssertionError("the two kinds of a staggered row see as many neighbours")
    return Table(dx=np.array([k[0] for k in per_kind]), dy=np.array([k[1] for k in per_kind]),
                 weight=np.array([k[2] for k in per_kind]), distance=max(k[3] for k in per_kind))


def moments(kernel: str, smoothing_ratio: float, spacing: float, corrected: bool) -> tuple[float, float]:
    """(m2, m4) of the square lattice's weights: m2 = sum_j w_j x_j^2 (2 when corrected)
    and m4 the angular mean of sum_j w_j (e . r_j)^4 over directions e, m^2.

    They are L's Taylor series to fourth order, L = (m2 / 2) Delta + (m4 / 24) Delta^2
    (the lattice's small anisotropy in the fourth order averaged out), so they say how
    the operator smooths what it differentiates (``scenes.buried``'s source).
    """
    t = table(kernel, smoothing_ratio, spacing, staggered=False, corrected=corrected)
    x, y, w = spacing * t.dx[0], spacing * t.dy[0], t.weight[0]
    # mean over e = (cos a, sin a) of (x cos a + y sin a)^4: 3/8 (x^4 + y^4) + 3/4 x^2 y^2
    return float(w @ x**2), float(w @ (0.375 * (x**4 + y**4) + 0.75 * x**2 * y**2))


def _source_rows(lattice: Lattice, dys: np.ndarray):
    """For each row and row offset: the domain row read (-1: none, held), the sign it
    carries, and whether it is the lattice row itself rather than an image."""
    y = lattice.row_y[:, None] + dys[None, :]
    if lattice.mirror is None:
        lookup = np.full(int(lattice.row_y.max() - lattice.row_y.min()) + 1, -1, dtype=np.int64)
        lookup[lattice.row_y - lattice.row_y.min()] = np.arange(lattice.row_y.size)
        index = y - lattice.row_y.min()
        inside = (index >= 0) & (index < lookup.size)
        rows = np.where(inside, lookup[np.clip(index, 0, lookup.size - 1)], -1)
        return rows, np.ones(rows.shape), np.ones(rows.shape, dtype=bool)
    ny = lattice.row_y.size
    _, _, bottom, top = lattice.mirror
    rows = np.where(y < 0, -1 - y, np.where(y >= ny, 2 * ny - 1 - y, y))
    sign = np.where(y < 0, bottom, np.where(y >= ny, top, 1.0))
    return rows.astype(np.int64), sign.astype(float), (y >= 0) & (y < ny)


_NO_FIELD = np.empty(0)


@dataclass(frozen=True)
class Stencil(LinearOperator):
    """L on a lattice's domain particles, in their storage order (see the module doc)."""

    lattice: Lattice
    weights: Table
    cell: float  # every particle's volume, m^2
    direct: np.ndarray  # bool (rows, row offsets): the row read is the lattice row itself, not an image
    loop_args: tuple  # what the loops read (``_loop_args``), each row's source rows and signs among it

    @property
    def size(self) -> int:
        return int(self.lattice.row_length.sum())

    def apply(self, field, out):
        loops.stencil_apply(self.loop_args, field, out)

    def euler(self, lam, d_w, d_t, source, dt, n_steps, theta, w, work_theta, work_w):
        if w is None:  # heat alone: the loop's moisture arrays are empty
            w = work_w = _NO_FIELD
        loops.stencil_euler(self.loop_args, lam, d_w, d_t, source, dt, n_steps, theta, w, work_theta, work_w)

    def lanczos_step(self, v, v_prev, beta, u):
        return loops.stencil_lanczos_step(self.loop_args, v, v_prev, beta, u)

    @property
    def volume(self) -> np.ndarray:
        return np.full(self.size, self.cell)

    @cached_property
    def nnz(self) -> int:
        """The operator's non-zero entries off its diagonal (neighbour pairs, both ways, a
        particle and its image folded into one).  CSR on the same lattice stores more: it
        also keeps the pairs at exactly the kernel's reach, whose weight is 0."""
        return int(loops.stencil_entries(self.loop_args, self.direct))

    def particle_diagonal(self) -> np.ndarray:
        """The diagonal at every particle, 1/m^2 (without the images of itself)."""
        args = self.loop_args
        return np.repeat(self.weights.diagonal[args[3]], self.lattice.row_length)

    def matrix(self) -> sp.csr_matrix:
        row, col, val = loops.stencil_triplets(self.loop_args)
        n = self.size
        off = sp.csr_matrix((val, (row, col)), shape=(n, n))  # sums a column read twice, and own images
        return (off + sp.diags(self.particle_diagonal())).tocsr()

    def gershgorin_bound(self) -> float:
        # The full stencil's |diagonal| + sum |weights| bounds every row's (held terms
        # drop out, images fold in with signs); it is the CSR rows' largest wherever one
        # row reads its whole stencil inside the domain.
        return float(np.max(np.abs(self.weights.diagonal) + np.abs(self.weights.weight).sum(axis=1)))

    def stored_as(self, precision: str) -> Stencil:
        # float32 weights save the CSR path a quarter of the bytes it streams; the
        # stencil streams no weights (a table of a few dozen), so it keeps float64.
        return self


def _loop_args(lat: Lattice, tab: Table, source_row: np.ndarray, source_sign: np.ndarray) -> tuple:
    """The stencil as the loops read it: the lattice's rows, the table, and each row's
    segments (``loops.stencil_segments``), worked out here, with the rest of the set-up."""
    start = np.concatenate([[0], np.cumsum(lat.row_length)[:-1]]).astype(np.uint64)
    kind = lat.row_y % 2 if lat.staggered else np.zeros_like(lat.row_y)
    most = (source_row.shape[1] - 1) // 2
    edge = np.array(lat.mirror[:2] if lat.mirror is not None else (0.0, 0.0), dtype=float)
    rows = (start, lat.row_length.astype(np.uint64), lat.row_x0.astype(np.int64), kind.astype(np.int64),
            source_row, source_sign, tab.dx.astype(np.int64), (tab.dy + most).astype(np.int64),
            tab.weight, tab.diagonal, edge)
    return rows + loops.stencil_segments(rows)


def build(particles: Particles, kernel: str, smoothing_ratio: float, corrected: bool = False) -> Stencil | None:
    """L for ``particles`` as a stencil, or None where they are not a complete lattice:
    no ``Lattice``, unequal volumes, a padding thinner than the kernel's reach, or a
    mirrored rectangle narrower than the stencil (whose images would need images)."""
    lattice = particles.lattice
    if lattice is None or particles.dim != 2:
        return None
    cell = particles.spacing**2
    if int(lattice.row_length.sum()) != particles.n_inner or np.any(particles.volume != cell):
        return None
    tab = table(kernel, smoothing_ratio, particles.spacing, lattice.staggered, corrected)
    if tab.distance > lattice.padding:
        return None
    if lattice.mirror is not None:
        if lattice.staggered or np.abs(tab.dx).max() > lattice.row_length.min() or np.abs(tab.dy).max() > lattice.row_y.size:
            return None
    most = int(np.abs(tab.dy).max())
    rows, sign, direct = _source_rows(lattice, np.arange(-most, most + 1))
    return Stencil(lattice=lattice, weights=tab, cell=cell, direct=direct,
                   loop_args=_loop_args(lattice, tab, rows, sign))
