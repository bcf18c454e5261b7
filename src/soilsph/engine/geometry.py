"""Particle arrangements: positions, volumes and the share of each particle in the source.

Geometry knows nothing of kernels or time.  Every arrangement returns the domain's
particles first and then a held far-field layer (``n_inner`` splits them): the layer
is at least ``far_depth`` deep outside the domain and stands for soil that keeps its
initial state.  The lattice arrangements also say where their particles sit on the
lattice (``Lattice``), which lets the engine apply the operator as a stencil.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Relative slack when deciding whether a centre lies on a boundary (round-off in i * spacing).
_EDGE_TOL = 1e-9


@dataclass(frozen=True)
class Lattice:
    """The domain particles as rows of a square lattice, in their storage order.

    Row k holds the ``row_length[k]`` particles that follow those of rows 0 .. k-1, at
    lattice columns ``row_x0[k]`` onwards of lattice row ``row_y[k]``; rows increase in y,
    columns in x.  A particle at column i of row j sits at x = (i + shift_j) spacing plus
    a constant, y = j spacing plus a constant, with shift_j = 1/2 on odd j when
    ``staggered`` and 0 otherwise.  Every lattice point within ``padding`` of a domain
    particle is a particle too: held at zero beyond the domain when ``mirror`` is None;
    otherwise the rows fill a rectangle and each such point is the image of a domain
    particle across the edges it lies beyond, carrying its value times the product of
    those edges' signs ``mirror`` = (left, right, bottom, top).
    """

    row_y: np.ndarray  # int64 (rows,)
    row_x0: np.ndarray  # int64 (rows,)
    row_length: np.ndarray  # int64 (rows,)
    staggered: bool
    padding: float  # m
    mirror: tuple[float, float, float, float] | None = None


@dataclass(frozen=True)
class Particles:
    position: np.ndarray  # (n, dim), m
    volume: np.ndarray  # (n,), m^dim
    source_fraction: np.ndarray  # (n_inner,) or (sources, n_inner): share of each source's strength
    n_inner: int  # particles [0, n_inner) are the domain; the rest are held or images
    spacing: float  # the spacing actually used, m (annular rounds it, see annular())
    # Beyond the domain, particle n_inner + m carries sign[m] times the value of domain
    # particle carrier[m] (a mirror image), or is held at zero where carrier[m] < 0.
    # None: all held.
    carrier: np.ndarray | None = None  # int64 (n - n_inner,)
    sign: np.ndarray | None = None  # float64 (n - n_inner,)
    lattice: Lattice | None = None  # set by the lattice arrangements (see Lattice)

    @property
    def dim(self) -> int:
        return self.position.shape[1]

    @property
    def n_beyond(self) -> int:
        return self.position.shape[0] - self.n_inner

    def carriers(self) -> tuple[np.ndarray, np.ndarray]:
        """(carrier, sign) of every particle beyond the domain (see the fields)."""
        if self.carrier is None:
            return np.full(self.n_beyond, -1, dtype=np.int64), np.ones(self.n_beyond)
        return self.carrier, self.sign

    @property
    def radius(self) -> np.ndarray:
        """Distance of every particle from the source centre, m."""
        return np.sqrt(np.sum(self.position**2, axis=1))


# -- the exact share of a cell inside the source ------------------------------------------


def _interval_overlap(lo: np.ndarray, hi: np.ndarray, a: float) -> np.ndarray:
    return np.clip(np.minimum(hi, a) - np.maximum(lo, -a), 0.0, None)


def _quadrant_disk_area(x: np.ndarray, y: np.ndarray, radius: float) -> np.ndarray:
    """Signed area of the disk inside the rectangle spanned by the origin and (x, y)."""
    sign = np.sign(x) * np.sign(y)
    x = np.minimum(np.abs(x), radius)
    y = np.minimum(np.abs(y), radius)
    # The circle leaves the top edge y at u_star; beyond it the disk's boundary bounds the area.
    u_star = np.minimum(np.sqrt(np.maximum(radius**2 - y**2, 0.0)), x)

    def primitive(u):  # integral of sqrt(R^2 - u^2) du
        return 0.5 * (u * np.sqrt(np.maximum(radius**2 - u**2, 0.0)) + radius**2 * np.arcsin(u / radius))

    return sign * (u_star * y + primitive(x) - primitive(u_star))


def _square_disk_fraction(centre: np.ndarray, side: float, radius: float) -> np.ndarray:
    # Only cells whose columns meet the disk's are summed: for any other, both x edges
    # clip to the same radius and the four areas cancel to exactly 0, so leaving it 0 is
    # the same number, without the transcendental functions over the whole domain.
    out = np.zeros(len(centre))
    strip = np.abs(centre[:, 0]) - side / 2 < radius
    cx, cy = centre[strip, 0], centre[strip, 1]
    x0, x1 = cx - side / 2, cx + side / 2
    y0, y1 = cy - side / 2, cy + side / 2
    q = lambda x, y: _quadrant_disk_area(x, y, radius)  # noqa: E731
    out[strip] = (q(x1, y1) - q(x0, y1) - q(x1, y0) + q(x0, y0)) / side**2
    return out


def _centre_rule(distance: np.ndarray, limit: float) -> np.ndarray:
    return (distance <= limit * (1 + _EDGE_TOL)).astype(float)


# -- arrangements -------------------------------------------------------------------------


def line(spacing: float, half_length: float, far_depth: float, half_width: float, rule: str) -> Particles:
    """A uniform line with a particle at the source centre (the paper's rod)."""
    n_far = int(np.ceil((half_length + far_depth) / spacing * (1 + _EDGE_TOL)))
    x = np.arange(-n_far, n_far + 1) * spacing
    inner = np.abs(x) <= half_length * (1 + _EDGE_TOL)
    x = np.concatenate([x[inner], x[~inner]])
    n_inner = int(inner.sum())
    xi = x[:n_inner]
    if rule == "centre":
        frac = _centre_rule(np.abs(xi), half_width)
    else:
        frac = _interval_overlap(xi - spacing / 2, xi + spacing / 2, half_width) / spacing
    return Particles(x[:, None], np.full(x.size, spacing), frac, n_inner, spacing)


def _lattice(points: np.ndarray, iy: np.ndarray, spacing: float, radius: float, far_depth: float,
             source_radius: float, rule: str, staggered: bool) -> Particles:
    """The disk's particles from the square of lattice points ``points`` (rows ``iy``, a
    (side, side) grid raveled by rows)."""
    dist = np.hypot(points[:, 0], points[:, 1])
    inner = dist <= radius * (1 + _EDGE_TOL)
    keep = dist <= radius + far_depth + spacing
    pos = np.concatenate([points[inner], points[keep & ~inner]])
    n_inner = int(inner.sum())
    if rule == "centre":
        frac = _centre_rule(dist[inner], source_radius)
    else:
        frac = _square_disk_fraction(pos[:n_inner], spacing, source_radius)
    # The disk cuts every lattice row in one run of columns, so each row's domain
    # particles are consecutive in storage (the grid is raveled by rows).
    grid = inner.reshape(iy.shape)
    length = grid.sum(axis=1)
    filled = length > 0
    half = (iy.shape[1] - 1) // 2
    # Every lattice point within far_depth + spacing of the disk is kept, less the slack
    # the domain's own test allows.
    padding = far_depth + spacing - 2 * _EDGE_TOL * radius
    lattice = Lattice(row_y=iy[filled, 0].astype(np.int64),
                      row_x0=(np.argmax(grid[filled], axis=1) - half).astype(np.int64),
                      row_length=length[filled].astype(np.int64), staggered=staggered, padding=padding)
    return Particles(pos, np.full(len(pos), spacing**2), frac, n_inner, spacing, lattice=lattice)


def _lattice_rows(spacing: float, extent: float) -> tuple[np.ndarray, np.ndarray]:
    n = int(np.ceil(extent / spacing)) + 1
    idx = np.arange(-n, n + 1)
    ix, iy = np.meshgrid(idx, idx, indexing="xy")
    return ix.astype(float), iy


def rectangular(spacing, radius, far_depth, source_radius, rule) -> Particles:
    """Square lattice with a particle at the source centre; cells are spacing x spacing squares."""
    ix, iy = _lattice_rows(spacing, radius + far_depth + spacing)
    pts = np.column_stack([ix.ravel() * spacing, iy.ravel() * spacing])
    return _lattice(pts, iy, spacing, radius, far_depth, source_radius, rule, staggered=False)


def staggered(spacing, radius, far_depth, source_radius, rule) -> Particles:
    """Square lattice with every other row shifted by half a spacing (bricks of one cell each)."""
    ix, iy = _lattice_rows(spacing, radius + far_depth + spacing)
    ix = ix + 0.5 * (iy % 2)
    pts = np.column_stack([ix.ravel() * spacing, iy.ravel() * spacing])
    return _lattice(pts, iy, spacing, radius, far_depth, source_radius, rule, staggered=True)


def annular(spacing, radius, far_depth, source_radius, rule) -> Particles:
    """Concentric rings with exactly equal radial spacing (the paper's figure 4).

    The ring spacing is the requested spacing rounded so that the source radius is a
    whole number of rings: each ring's annulus then lies wholly inside or outside the
    source.  Ring k (k = 1, 2, ...) sits mid-annulus at (k - 1/2) * spacing and holds
    round(2 pi r_k / spacing) particles, which share the annulus's area.  The last
    domain annulus is stretched or shrunk (by under half a spacing) to end exactly at
    the domain radius, so the volumes sum to the domain's area.
    """
    spacing = source_radius / max(1, round(source_radius / spacing))
    n_inner_rings = max(1, round(radius / spacing))
    edges = np.arange(n_inner_rings + 1) * spacing
    edges[-1] = radius
    n_far_rings = int(np.ceil(far_depth / spacing)) + 1
    edges = np.concatenate([edges, radius + np.arange(1, n_far_rings + 1) * spacing])
    inner_edge, outer_edge = edges[:-1], edges[1:]
    ring_r = 0.5 * (inner_edge + outer_edge)
    counts = np.maximum(1, np.rint(2 * np.pi * ring_r / spacing)).astype(int)
    ring_area = np.pi * (outer_edge**2 - inner_edge**2)
    ring_of = np.repeat(np.arange(len(ring_r)), counts)
    start = np.repeat(np.cumsum(counts) - counts, counts)
    angle = 2 * np.pi * (np.arange(ring_of.size) - start) / counts[ring_of]
    pos = np.column_stack([ring_r[ring_of] * np.cos(angle), ring_r[ring_of] * np.sin(angle)])
    volume = (ring_area / counts)[ring_of]
    n_inner = int(counts[:n_inner_rings].sum())
    if rule == "centre":
        frac = _centre_rule(ring_r[ring_of[:n_inner]], source_radius)
    else:
        r0, r1 = inner_edge[ring_of[:n_inner]], outer_edge[ring_of[:n_inner]]
        frac = np.clip((source_radius**2 - r0**2) / (r1**2 - r0**2), 0.0, 1.0)
    return Particles(pos, volume, frac, n_inner, spacing)


PLANE_ARRANGEMENTS = {"rectangular": rectangular, "staggered": staggered, "annular": annular}


# -- a rectangle whose edges are mirrors ----------------------------------------------------


def mirrored_rectangle(spacing: float, half_width: float, depth: float, reach: float,
                       edge_signs: dict[str, float], sources, rule: str) -> Particles:
    """A square lattice filling -half_width <= x <= half_width, -depth <= y <= 0 by whole cells.

    Each edge is a mirror: a particle within ``reach`` of it has an image beyond it that
    carries its value times the edge's sign (-1: the edge is held at the initial state;
    +1: no flux), and one in each corner it is near.  The images continue the lattice,
    so the edge lies exactly on the declared line.  ``edge_signs`` has keys top, bottom,
    left, right; ``sources`` is a sequence of (x, y, radius); ``source_fraction`` then
    has one row per source.
    """
    nx, ny = round(2 * half_width / spacing), round(depth / spacing)
    x = -half_width + (np.arange(nx) + 0.5) * spacing
    y = -depth + (np.arange(ny) + 0.5) * spacing
    gx, gy = np.meshgrid(x, y, indexing="xy")
    pos = np.column_stack([gx.ravel(), gy.ravel()])
    n = len(pos)
    # Mirrors per axis: (edge coordinate, sign, which side the soil is on).
    axes = [[(-half_width, edge_signs["left"]), (half_width, edge_signs["right"])],
            [(-depth, edge_signs["bottom"]), (0.0, edge_signs["top"])]]
    images, carrier, sign = [], [], []
    index = np.arange(n)
    for ax in (0, 1):
        for edge, s in axes[ax]:
            near = np.abs(pos[:, ax] - edge) < reach
            img = pos[near].copy()
            img[:, ax] = 2 * edge - img[:, ax]
            images.append(img)
            carrier.append(index[near])
            sign.append(np.full(near.sum(), s))
    for edge_x, sx in axes[0]:  # corners: both reflections
        for edge_y, sy in axes[1]:
            near = (np.abs(pos[:, 0] - edge_x) < reach) & (np.abs(pos[:, 1] - edge_y) < reach)
            img = np.column_stack([2 * edge_x - pos[near, 0], 2 * edge_y - pos[near, 1]])
            images.append(img)
            carrier.append(index[near])
            sign.append(np.full(near.sum(), sx * sy))
    all_pos = np.concatenate([pos] + images)
    volume = np.full(len(all_pos), spacing**2)
    frac = np.array([
        _centre_rule(np.hypot(pos[:, 0] - sx, pos[:, 1] - sy), sr) if rule == "centre"
        else _square_disk_fraction(pos - np.array([sx, sy]), spacing, sr)
        for sx, sy, sr in sources]).reshape(len(sources), n)
    lattice = Lattice(row_y=np.arange(ny, dtype=np.int64), row_x0=np.zeros(ny, dtype=np.int64),
                      row_length=np.full(ny, nx, dtype=np.int64), staggered=False,
                      padding=reach * (1 - _EDGE_TOL),  # an image exists strictly within reach
                      mirror=(edge_signs["left"], edge_signs["right"], edge_signs["bottom"], edge_signs["top"]))
    return Particles(all_pos, volume, frac, n, spacing, np.concatenate(carrier).astype(np.int64),
                     np.concatenate(sign), lattice=lattice)
