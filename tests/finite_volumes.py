"""An independent reference for the buried-source exact solutions: cell-centred finite
volumes on the rectangle (5-point stencil; a held edge's ghost cell carries minus its
neighbour, an insulated edge passes no flux), advanced exactly in time piece by piece
with scipy's expm_multiply.  Nothing here comes from soilsph but the Schedule type."""

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import expm_multiply


def _axis(n, h, lo, hi):
    main = -2.0 * np.ones(n)
    main[0] += -1.0 if lo == "held" else 1.0
    main[-1] += -1.0 if hi == "held" else 1.0
    return sp.diags([np.ones(n - 1), main, np.ones(n - 1)], [-1, 0, 1]) / h**2


def _disk_share(X, Y, h, x0, y0, radius, sub=16):
    """Share of each cell inside the disk, by sub x sub midpoint sampling of the cell."""
    o = ((np.arange(sub) + 0.5) / sub - 0.5) * h
    dx, dy = np.meshgrid(o, o)
    inside = (X[..., None, None] + dx - x0) ** 2 + (Y[..., None, None] + dy - y0) ** 2 <= radius**2
    return inside.mean(axis=(-1, -2)).ravel()


def solve(*, half_width, depth, surface, sides, sources, times, h, thermal, moisture=None, cross=None):
    """theta (and w) at ``times`` on cell centres; ``sources`` are (x, y, radius, Schedule).

    Returns (x, y, {t: theta}, {t: w} or None)."""
    nx, ny = round(2 * half_width / h), round(depth / h)
    x = -half_width + (np.arange(nx) + 0.5) * h
    y = -depth + (np.arange(ny) + 0.5) * h
    X, Y = np.meshgrid(x, y)
    n = nx * ny
    lap = (sp.kron(sp.identity(ny), _axis(nx, h, sides, sides))
           + sp.kron(_axis(ny, h, sides, surface), sp.identity(nx))).tocsr()
    coupled = moisture is not None
    A = sp.bmat([[thermal * lap, None], [cross * lap, moisture * lap]]) if coupled else thermal * lap
    size = A.shape[0]
    shares = [_disk_share(X, Y, h, sx, sy, r) for sx, sy, r, _ in sources]
    cuts = sorted({0.0, *times, *(c for *_, s in sources for c in s.change_points(0.0, max(times)))})
    u = np.zeros(size)
    theta, w = {}, {}
    for a, b in zip(cuts[:-1], cuts[1:]):
        f = np.zeros(size)
        f[:n] = sum(s.at(a) * share for (*_, s), share in zip(sources, shares))
        aug = sp.bmat([[A, sp.csr_matrix(f[:, None])], [None, sp.csr_matrix((1, 1))]]).tocsr()
        u = expm_multiply(aug * (b - a), np.concatenate([u, [1.0]]))[:size]
        if b in times:
            theta[b] = u[:n].copy()
            if coupled:
                w[b] = u[n:].copy()
    return X.ravel(), Y.ravel(), theta, (w if coupled else None)


# -- the buried scene's rectangle: Cartesian finite volumes, steady --------------------------
# div(k grad theta) + q = 0 on square cells; k per cell, harmonic means at the faces; a held
# edge's face is half a cell from the centre, an insulated one passes nothing.  Only the
# cells' exact area shares of the disks come from soilsph (engine.geometry).


def steady_rectangle(*, half_width, depth, surface, sides, h, conductivity, sources, heat=None):
    """theta on cell centres; ``conductivity`` a number or k(X, Y) of the centres (W/(m K));
    ``sources`` (x, y, radius, power in W/m) disks; ``heat`` an optional q(X, Y) (W/m^3).
    Returns (X, Y, theta), raveled by rows (y outer)."""
    from scipy.sparse.linalg import spsolve

    from soilsph.engine.geometry import _square_disk_fraction

    nx, ny = round(2 * half_width / h), round(depth / h)
    x = -half_width + (np.arange(nx) + 0.5) * h
    y = -depth + (np.arange(ny) + 0.5) * h
    X, Y = np.meshgrid(x, y)
    k = np.broadcast_to(conductivity(X, Y) if callable(conductivity) else np.asarray(float(conductivity)), X.shape)
    index = np.arange(nx * ny).reshape(ny, nx)
    rows, cols, vals = [], [], []
    diagonal = np.zeros((ny, nx))

    def link(a, b, ka, kb):  # the faces between cells a and b (index arrays), both ways
        c = 2.0 * ka * kb / (ka + kb) / h**2
        rows.extend([a.ravel(), b.ravel()])
        cols.extend([b.ravel(), a.ravel()])
        vals.extend([c.ravel(), c.ravel()])
        return c

    c = link(index[:, :-1], index[:, 1:], k[:, :-1], k[:, 1:])
    diagonal[:, :-1] -= c
    diagonal[:, 1:] -= c
    c = link(index[:-1, :], index[1:, :], k[:-1, :], k[1:, :])
    diagonal[:-1, :] -= c
    diagonal[1:, :] -= c
    for kind, where in ((sides, (slice(None), 0)), (sides, (slice(None), -1)), (sides, (0, slice(None))),
                        (surface, (-1, slice(None)))):
        if kind == "held":
            diagonal[where] -= 2.0 * k[where] / h**2
    rows.append(index.ravel())
    cols.append(index.ravel())
    vals.append(diagonal.ravel())
    A = sp.csc_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(nx * ny,) * 2)
    centres = np.column_stack([X.ravel(), Y.ravel()])
    q = np.zeros(nx * ny) if heat is None else np.broadcast_to(heat(X, Y), X.shape).ravel().astype(float)
    for sx, sy, radius, power in sources:
        q = q + power / (np.pi * radius**2) * _square_disk_fraction(centres - np.array([sx, sy]), h, radius)
    return X.ravel(), Y.ravel(), spsolve(A, -q)


# -- the composite cylinder: radial finite volumes, transient and coupled ---------------------
# Independent of soilsph.  Cell-centred in r, each ring (the source disk first) cut into equal
# cells so that every interface is a face; the outer face of the last ring is held.

from scipy.sparse.linalg import splu  # noqa: E402  (appended section)


def _radial_faces(radii, spacing):
    edges = np.concatenate([[0.0], np.asarray(radii, dtype=float)])
    counts = [max(1, round((b - a) / spacing)) for a, b in zip(edges[:-1], edges[1:])]
    faces = np.concatenate([np.linspace(a, b, n + 1)[:-1] for a, b, n in zip(edges[:-1], edges[1:], counts)]
                           + [edges[-1:]])
    ring = np.repeat(np.arange(len(counts)), counts)
    return faces, ring


def _half_cells(faces, centres, heated):
    """The half-cells each side of every inner face, and the last cell's at the held face,
    each as the slab of equal resistance (``_radial_operator``): the plain distance in the
    ``heated`` cells, face * |ln(face / centre)| elsewhere."""
    def half(face, centre, cells):
        return np.where(heated[cells], np.abs(face - centre), face * np.abs(np.log(face / centre)))

    inner = faces[1:-1]
    return (half(inner, centres[:-1], slice(0, -1)), half(inner, centres[1:], slice(1, None)),
            half(faces[-1:], centres[-1:], slice(-1, None)))


def _radial_operator(faces, centres, heated, coefficient):
    """Per-radian face fluxes as a matrix: sum over faces of c_f (u_nb - u_P).

    coefficient(i, j, h_i, h_j) gives the face's c_f / face radius from the two cells'
    half-cells, each as the slab of equal resistance (j = None: the held outer face, h_j =
    0).  A shell's resistance is ln(r2/r1)/k per radian, which makes c_f exact for the log
    profile of a ring without heat; in the ``heated`` cells the profile is quadratic, for
    which the plain distance is exact."""
    n = centres.size
    inner = faces[1:-1]
    h_lo, h_hi, outer = _half_cells(faces, centres, heated)
    c = inner * coefficient(np.arange(n - 1), np.arange(1, n), h_lo, h_hi)
    held = faces[-1] * coefficient(np.array([n - 1]), None, outer, np.zeros(1))
    main = np.zeros(n)
    main[:-1] -= c
    main[1:] -= c
    main[-1] -= held[0]
    return sp.diags([c, main, c], [-1, 0, 1], format="csr")


def _face_mean(values):
    """The harmonic mean at a face, weighted by the half-distances (a held face: the cell's own)."""
    def coefficient(i, j, h_i, h_j):
        if j is None:
            return values[i] / h_i
        with np.errstate(divide="ignore"):  # a zero coefficient on one side: a face that passes nothing
            return 1.0 / (h_i / values[i] + h_j / values[j])
    return coefficient


def _cross_face(k, d_w, d_t, mean):
    """The face coefficient of D_T's flux.  ``consistent``: the one exact for fields linear
    in each half-cell with the heat flux k theta' and the water flux D_w w' + D_T theta'
    continuous at the face (it is the harmonic mean of D_T where D_T/D_w is the same on
    both sides); ``harmonic``: the harmonic mean of D_T alone, which is not consistent
    where D_T/D_w jumps."""
    if mean == "harmonic":
        return _face_mean(d_t)

    def coefficient(i, j, h_i, h_j):
        if j is None:
            return d_t[i] / h_i
        s_w = h_i / d_w[i] + h_j / d_w[j]
        s_k = h_i / k[i] + h_j / k[j]
        return (h_i * d_t[i] / (k[i] * d_w[i]) + h_j * d_t[j] / (k[j] * d_w[j])) / (s_k * s_w)
    return coefficient


def radial_composite(*, radii, spacing, power, conductivities, heat_capacities=None, times=None, steps=200,
                     moisture_diffusivities=None, thermal_moisture_diffusivities=None, cross_mean="consistent"):
    """theta (and w) on cell centres of C dtheta/dt = (1/r)(r k theta')' + q and dw/dt =
    (1/r)(r (D_w w' + D_T theta'))', from zero at t = 0, q = power / (pi R^2) in r < R =
    radii[0], held at r = radii[-1]; one value per ring of every coefficient.

    TR-BDF2 (Bank et al. 1985; L-stable, second order) with ``steps`` equal steps between
    consecutive output ``times``: outputs spaced geometrically from a small first time
    grade the steps through the switch-on, where a cable's metal equilibrates in seconds.
    ``times=None`` solves for the steady state (key inf).  Second order in the spacing and
    the step; tests/test_composite_cylinder.py measures both.
    Returns (centres, {t: theta}, {t: w} or None)."""
    faces, ring = _radial_faces(radii, spacing)
    centres = 0.5 * (faces[:-1] + faces[1:])
    volume = 0.5 * (faces[1:] ** 2 - faces[:-1] ** 2)
    k = np.asarray(conductivities, dtype=float)[ring]
    n = centres.size
    heat = _radial_operator(faces, centres, ring == 0, _face_mean(k))
    q = np.where(ring == 0, power / (np.pi * radii[0] ** 2), 0.0) * volume
    coupled = moisture_diffusivities is not None
    if coupled:
        d_w = np.asarray(moisture_diffusivities, dtype=float)[ring]
        d_t = np.asarray(thermal_moisture_diffusivities, dtype=float)[ring]
        water = _radial_operator(faces, centres, ring == 0, _face_mean(d_w))
        cross = _radial_operator(faces, centres, ring == 0, _cross_face(k, d_w, d_t, cross_mean))
        A = sp.bmat([[heat, None], [cross, water]], format="csc")
        f = np.concatenate([q, np.zeros(n)])
    else:
        A, f = heat.tocsc(), q
    if times is None:
        u = splu(A).solve(-f)
        return centres, {np.inf: u[:n]}, ({np.inf: u[n:]} if coupled else None)
    if heat_capacities is None:
        raise ValueError("a transient needs heat_capacities, one per ring")
    capacity = np.asarray(heat_capacities, dtype=float)[ring] * volume
    M = sp.diags(np.concatenate([capacity, volume]) if coupled else capacity, format="csc")
    g = 2.0 - np.sqrt(2.0)
    u = np.zeros(A.shape[0])
    theta, w = {}, {}
    last = 0.0
    for t in times:
        dt = (t - last) / steps
        first = splu((M - 0.5 * g * dt * A).tocsc())
        second = splu((M - (1 - g) / (2 - g) * dt * A).tocsc())
        explicit = (M + 0.5 * g * dt * A).tocsr()
        for _ in range(steps):
            mid = first.solve(explicit @ u + g * dt * f)
            u = second.solve(M @ (mid / (g * (2 - g)) - (1 - g) ** 2 / (g * (2 - g)) * u) + (1 - g) / (2 - g) * dt * f)
        theta[t] = u[:n].copy()
        if coupled:
            w[t] = u[n:].copy()
        last = t
    return centres, theta, (w if coupled else None)


# -- the drying cylinder: radial finite volumes, nonlinear ---------------------------------
# The same cells and faces, each coefficient a function of the state; TR-BDF2 on the
# method-of-lines system, Newton at each implicit stage.


def radial_nonlinear(*, source_radius, outer_radius, spacing, power_density, conductivity, heat_capacity,
                     moisture_diffusivity, thermal_moisture_diffusivity, initial_water, times, steps,
                     tolerance=1e-12):
    """theta and w on cell centres of C(w) dtheta/dt = (1/r)(r k theta')' + q and dw/dt =
    (1/r)(r (D_w w' + D_T theta'))', q = ``power_density`` (W/m^3) in r < R =
    ``source_radius``, from theta = 0 and w = ``initial_water`` at t = 0, both held there at
    r = ``outer_radius``: ground whose properties follow its state, which has no exact
    transient, so that soilsph's nonlinear loops have a reference made another way.

    Each property is a callable of (w, theta) arrays, w the absolute water content and theta
    the rise (K), returning an array (or a number).  The cells are radial_composite's (equal
    ones in the source and outside it, a face at R), and so are the faces: a coefficient
    there is the harmonic mean of its two cells' values weighted by their half-cells (shells
    of equal resistance outside the source), D_T's that of D_T alone (radial_composite's
    cross_mean="harmonic", consistent where the coefficients are continuous in r, as laws
    of a continuous state are); a held face takes the last cell's value.  A zero on either
    side (D_T in dry soil) makes the face pass nothing.

    Time: TR-BDF2 (as radial_composite) on u' = f(u), f = ((1/r)(r k theta')' + q) / C(w)
    and the water's balance, with ``steps`` equal steps between consecutive output
    ``times``; each implicit stage u = a + c f(u) is solved by Newton with the
    finite-difference Jacobian of f, which is exact in pattern: a cell's f depends on its
    own and its two neighbours' theta and w alone, so perturbing every third cell of one
    field at once (three colours per field, six evaluations of f) gives every column.
    splu solves each Newton step; a stage is done when each field's step is below
    ``tolerance`` of its largest value (Newton with no damping: where the state sits on a
    law's kink, soil dried to where D_T vanishes, it may cycle, and then it raises).  The
    unknowns are theta and w - w0, so that a small change of water keeps its digits.  With
    constant callables this is radial_composite (cross_mean="harmonic") to round-off;
    tests/test_drying_cylinder.py measures that and its second order in the spacing and
    the step together.
    Returns (centres, {t: theta}, {t: w}), w absolute."""
    faces, ring = _radial_faces([source_radius, outer_radius], spacing)
    centres = 0.5 * (faces[:-1] + faces[1:])
    volume = 0.5 * (faces[1:] ** 2 - faces[:-1] ** 2)  # per radian, as the faces' coefficients
    n = centres.size
    h_lo, h_hi, h_out = _half_cells(faces, centres, ring == 0)
    inner, edge = faces[1:-1], faces[-1]
    q = np.where(ring == 0, float(power_density), 0.0) * volume
    w0 = float(initial_water)
    laws = (conductivity, heat_capacity, moisture_diffusivity, thermal_moisture_diffusivity)

    def balance(values, u):
        """Per radian: the sum over a cell's faces of c_f (u_nb - u_P), the held value 0."""
        with np.errstate(divide="ignore"):  # a zero coefficient: a face that passes nothing
            c = inner / (h_lo / values[:-1] + h_hi / values[1:])
        flux = c * np.diff(u)
        out = np.zeros(n)
        out[:-1] += flux
        out[1:] -= flux
        out[-1] -= edge * values[-1] / h_out[0] * u[-1]
        return out

    def rate(u):
        theta, change = u[:n], u[n:]
        k, c, d_w, d_t = (np.broadcast_to(np.asarray(law(w0 + change, theta), dtype=float), (n,)) for law in laws)
        return np.concatenate([(balance(k, theta) + q) / (c * volume),
                               (balance(d_w, change) + balance(d_t, theta)) / volume])

    cells = np.arange(n)

    def jacobian(u, f0):
        """df/du by forward differences, six evaluations (the colours above)."""
        rows, cols, vals = [], [], []
        size = np.concatenate([np.full(n, max(np.abs(u[:n]).max(), 1.0)),  # theta by its largest, 1 K at least
                               np.maximum(np.abs(w0 + u[n:]), 1e-3)])  # w by the absolute water content
        step = np.sqrt(np.finfo(float).eps) * size
        for field in (0, n):
            for colour in range(3):
                j = cells[colour::3]
                e = np.zeros(2 * n)
                e[field + j] = step[field + j]
                df = rate(u + e) - f0
                for offset in (-1, 0, 1):
                    nb = j + offset
                    keep = (nb >= 0) & (nb < n)
                    for out in (0, n):
                        rows.append(out + nb[keep])
                        cols.append(field + j[keep])
                        vals.append(df[out + nb[keep]] / step[field + j[keep]])
        return sp.csc_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(2 * n,) * 2)

    identity = sp.identity(2 * n, format="csc")

    def implicit(a, c, u):
        """u = a + c f(u) by Newton from the guess u."""
        for _ in range(50):
            f0 = rate(u)
            du = splu((identity - c * jacobian(u, f0)).tocsc()).solve(a + c * f0 - u)
            u = u + du
            if all(np.abs(du[s]).max() <= tolerance * np.abs(u[s]).max() for s in (slice(0, n), slice(n, None))):
                return u
        raise RuntimeError("Newton did not converge in 50 iterations")

    g = 2.0 - np.sqrt(2.0)
    u = np.zeros(2 * n)
    theta, w = {}, {}
    last = 0.0
    for t in times:
        dt = (t - last) / steps
        for _ in range(steps):
            f_n = rate(u)
            mid = implicit(u + 0.5 * g * dt * f_n, 0.5 * g * dt, u + g * dt * f_n)
            u = implicit((mid - (1 - g) ** 2 * u) / (g * (2 - g)), (1 - g) / (2 - g) * dt, u + (mid - u) / g)
        theta[t] = u[:n].copy()
        w[t] = w0 + u[n:]
        last = t
    return centres, theta, w


def steady(*, half_width, depth, surface, sides, sources, h, thermal):
    """The steady theta on cell centres of constant sources (x, y, radius, strength): held
    somewhere, thermal lap(theta) = -f; insulated all round, where theta grows without
    end, the shape it keeps, thermal lap(psi) = mean(f) - f with psi of mean zero (a
    bordered system).  Returns (x, y, theta or psi)."""
    from scipy.sparse.linalg import spsolve

    nx, ny = round(2 * half_width / h), round(depth / h)
    X, Y = np.meshgrid(-half_width + (np.arange(nx) + 0.5) * h, -depth + (np.arange(ny) + 0.5) * h)
    lap = (sp.kron(sp.identity(ny), _axis(nx, h, sides, sides))
           + sp.kron(_axis(ny, h, sides, surface), sp.identity(nx))).tocsr()
    f = sum(q * _disk_share(X, Y, h, sx, sy, r) for sx, sy, r, q in sources)
    if surface == sides == "insulated":
        ones = sp.csr_matrix(np.ones((1, f.size)))
        bordered = sp.bmat([[thermal * lap, ones.T], [ones, None]]).tocsc()
        u = spsolve(bordered, np.concatenate([f.mean() - f, [0.0]]))[: f.size]
    else:
        u = spsolve((thermal * lap).tocsc(), -f)
    return X.ravel(), Y.ravel(), u
