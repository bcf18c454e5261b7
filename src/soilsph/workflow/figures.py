"""The paper's figures (2-5, 7-10), each drawn from NetCDF files; never calls the engine.

Each function takes the NetCDF paths it reads and ``output`` (a .png path; a .pdf is
written beside it).  The exact solution at the particles is read from the file
(``temperature_exact``, ``moisture_exact``); dense exact curves come from ``soilsph.exact``
through the scene (``soilsph.scenes``).  Legends sit outside the axes, so they never cover data.
"""

from __future__ import annotations

import inspect
import json
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import Callable

import matplotlib
import matplotlib.colors
import matplotlib.style
import matplotlib.ticker
import numpy as np
from matplotlib.collections import PatchCollection
from matplotlib.figure import Figure
from matplotlib.patches import Circle, Rectangle, Wedge

from ..errors import InputError
from ..files import replacing
from ..io import read, read_attributes
from ..labels import format_time, time_unit
from ..scenario import scenario_from_json

# Figures are drawn on matplotlib.figure.Figure, not through pyplot: files need no
# backend, so importing this module leaves the importer's backend and pyplot alone.
STYLE = Path(__file__).with_name("soilsph.mplstyle")


def _save(fig, output) -> None:
    output = Path(output)
    for path in dict.fromkeys([output, output.with_suffix(".pdf")]):
        with replacing(path) as tmp:  # the temporary's name does not end in the format
            fig.savefig(tmp, format=path.suffix.lstrip(".") or matplotlib.rcParams["savefig.format"])


def _open(path):
    ds = read(path)
    return ds, scenario_from_json(ds.attrs["scenario"])


def _legend_right(ax, **kw):
    """The legend beside the axes, top-aligned (the saved figure's tight box includes it)."""
    return ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0, **kw)


# -- figures 2-4: the arrangements ----------------------------------------------------------

_ARRANGEMENT_FIGURE = {"rectangular": 2, "staggered": 3, "annular": 4}


def arrangement(particles_nc, output) -> None:
    """Particles near the source; the cells of those inside it by centre show the staircase."""
    ds, sc = _open(particles_nc)
    radius, spacing = sc.source.radius, float(ds.attrs["spacing_used"])
    kind = sc.particles.arrangement
    x, y, r = ds.x.values, ds.y.values, ds.r.values
    window = 1.6 * radius
    near = (np.abs(x) <= window + spacing) & (np.abs(y) <= window + spacing)
    inside = r <= radius * (1 + 1e-9)
    cells = []
    if kind == "annular":
        counts = {}
        for ring in np.round(r, 9):
            counts[ring] = counts.get(ring, 0) + 1
        for xi, yi, ri in zip(x[inside], y[inside], r[inside]):
            half = 180.0 / counts[np.round(ri, 9)]
            mid = np.degrees(np.arctan2(yi, xi))
            cells.append(Wedge((0, 0), ri + spacing / 2, mid - half, mid + half, width=spacing))
    else:
        for xi, yi in zip(x[inside], y[inside]):
            cells.append(Rectangle((xi - spacing / 2, yi - spacing / 2), spacing, spacing))
    covered = float(np.sum(ds.volume.values[inside]))
    with matplotlib.style.context(STYLE):
        fig = Figure(figsize=(6.2, 6.2))
        ax = fig.subplots()
        ax.add_collection(PatchCollection(cells, facecolor="#f4a582", edgecolor="#b2182b", linewidth=0.4,
                                          label="cells of particles inside (centre rule)"))
        ax.add_patch(Circle((0, 0), radius, fill=False, color="black", linestyle="--", linewidth=1.4,
                            label=f"circular source, R = {radius:g} m"))
        ax.plot(x[near & ~inside], y[near & ~inside], "o", mfc="none", mec="#4d4d4d", ms=3.5, mew=0.6,
                label="soil particles")
        ax.plot(x[near & inside], y[near & inside], "o", color="#b2182b", ms=3.5, label="source particles")
        ax.set_xlim(-window, window)
        ax.set_ylim(-window, window)
        ax.set_aspect("equal")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.grid(False)
        n = _ARRANGEMENT_FIGURE.get(kind, 0)
        ax.set_title(f"Fig. {n}: {kind} arrangement, spacing {spacing:g} m (R/{radius / spacing:.0f})\n"
                     f"source by particle centres covers {covered / (np.pi * radius**2):.2%} of the circle's area")
        ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.1), ncol=2, fontsize=8)
        _save(fig, output)


# -- figure 5: the rod ----------------------------------------------------------------------


def rod(run_nc, output) -> None:
    """SPH against the exact solution at each output time, and their difference."""
    ds, sc = _with_exact(run_nc, "fig05")
    x = ds.x.values
    order = np.argsort(x)
    x = x[order]
    extent = sc.figure_half_width
    show = np.abs(x) <= extent
    m, s = sc.material, sc.source
    dense = np.linspace(-extent, extent, 601)
    unit = time_unit(ds.time.values)
    with matplotlib.style.context(STYLE):
        fig = Figure(figsize=(7.0, 6.4))
        top, bottom = fig.subplots(2, 1, sharex=True, height_ratios=[2, 1])
        step = max(1, int(0.05 / float(ds.attrs["spacing_used"])))
        for k, t in enumerate(ds.time.values):
            sph = ds.temperature.values[k, order]
            err = float(ds.temperature_error_l2.values[k])
            line, = top.plot(dense, sc.exact_solution(dense, t) + sc.initial.temperature, "-")
            top.plot(x[show][::step], sph[show][::step], "o", mfc="none", color=line.get_color(),
                     label=f"t = {format_time(t, unit)}  (relative L2 error {err:.1e})")
            bottom.plot(x[show], (sph - ds.temperature_exact.values[k, order])[show], "-", color=line.get_color())
        top.plot([], [], "k-", label="exact (lines)")
        top.plot([], [], "ko", mfc="none", label="SPH (markers)")
        top.axvspan(-s.half_width, s.half_width, color="0.9", zorder=0, label=f"source, {s.strength:g} K/s")
        top.set_ylabel("temperature (°C)")
        top.set_title(f"Fig. 5: heated rod, SPH against the exact solution\n"
                      f"λ = {m.thermal_diffusivity:g} m²/s, spacing {ds.attrs['spacing_used']:g} m, "
                      f"step {ds.attrs['time_step']:g} s, {sc.particles.kernel} kernel")
        _legend_right(top)
        bottom.set_xlabel("x (m)")
        bottom.set_ylabel("SPH − exact (K)")
        bottom.axvspan(-s.half_width, s.half_width, color="0.9", zorder=0)
        _save(fig, output)


# -- figures 7-10: the cylinder -------------------------------------------------------------


def radial_means(ds, name) -> tuple[np.ndarray, np.ndarray]:
    """Volume-weighted means of ``name`` over bins one spacing wide in r (exactly the rings
    on the annular arrangement); returns (bin-centre radius, values[time, bin])."""
    spacing = float(ds.attrs["spacing_used"])
    r = ds.r.values
    edges = np.arange(0.0, r.max() + 1.5 * spacing, spacing)
    which = np.clip(np.digitize(r, edges) - 1, 0, len(edges) - 2)
    vol = ds.volume.values
    weight = np.bincount(which, vol, minlength=len(edges) - 1)
    used = weight > 0
    centre = np.bincount(which, vol * r, minlength=len(edges) - 1)[used] / weight[used]
    values = np.array([np.bincount(which, vol * row, minlength=len(edges) - 1)[used] / weight[used]
                       for row in ds[name].values])
    return centre, values


def _exact_cylinder(sc, ds, r, t):
    """Exact temperature (°C) and water content at radii ``r`` (m): the dense curves."""
    theta, w = sc.exact_solution(r, t, float(ds.attrs["exact_boundary_radius"]))
    return theta + sc.initial.temperature, w + sc.initial.moisture


def _pick_times(times, most=6):
    if len(times) <= most:
        return list(range(len(times)))
    wanted = np.geomspace(times[0], times[-1], most)
    return sorted({int(np.argmin(np.abs(np.log(times / w)))) for w in wanted})


INADMISSIBLE = "water content < 0: outside the model's validity"


def _shade_inadmissible(ax):
    """Water content below 0 is outside the physics: the paper's linear model allows it."""
    low = ax.get_ylim()[0]
    if low < 0:
        ax.axhspan(low, 0, color="#fddbc7", zorder=0, label=INADMISSIBLE)
        ax.set_ylim(bottom=low)


def _key(ax, name, sph_label):
    """Legend entries for exact lines and SPH markers, then the inadmissible band for w."""
    ax.plot([], [], "k-", label="exact (lines)")
    ax.plot([], [], "ko", mfc="none", label=sph_label)
    if name == "moisture":
        _shade_inadmissible(ax)


# field: (axis label, index in _exact_cylinder's result, error variable, title word)
_FIELD = {
    "temperature": ("temperature (°C)", 0, "temperature_error_l2", "Temperature"),
    "moisture": ("volumetric water content (–)", 1, "moisture_error_l2", "Volumetric water content"),
}
R_OVER_R = "r / R  (distance from the source centre / source radius)"


def _caption(sc, ds):
    m = sc.material
    return (f"λ = {m.thermal_diffusivity:g} m²/s, D_w = {m.moisture_diffusivity:g} m²/s, "
            f"D_T = {m.thermal_moisture_diffusivity:g} m²/(s·K), φ = {sc.source.strength:g} K/s, "
            f"R = {sc.source.radius:g} m; {sc.particles.arrangement}, spacing {ds.attrs['spacing_used']:g} m, "
            f"{ds.attrs['integrator']}")


def _with_exact(run_nc, figure):
    """The run and its scenario, refused in one line where it has no exact solution to draw."""
    ds, sc = _open(run_nc)
    if "temperature_exact" not in ds:
        raise InputError(f"figure {figure}: {run_nc} has no exact solution (ground whose properties follow "
                         "its state, or a run without one), which this figure draws; drying_maps and "
                         "drying_sources draw a drying cylinder")
    return ds, sc


def _profiles(run_nc, output, name, number) -> None:
    ds, sc = _with_exact(run_nc, f"fig{number:02d}")
    label, which, err_name, what = _FIELD[name]
    radius = sc.source.radius
    centre, values = radial_means(ds, name)
    dense = np.linspace(0, sc.domain.radius, 400)
    unit = time_unit(ds.time.values)
    with matplotlib.style.context(STYLE):
        fig = Figure()
        ax = fig.subplots()
        for k in _pick_times(ds.time.values):
            t = float(ds.time.values[k])
            line, = ax.plot(dense / radius, _exact_cylinder(sc, ds, dense, t)[which], "-")
            ax.plot(centre[::2] / radius, values[k, ::2], "o", mfc="none", color=line.get_color(),
                    label=f"t = {format_time(t, unit)}  (relative L2 error {float(ds[err_name][k]):.1e})")
        if name == "moisture":
            ax.axhline(sc.initial.moisture, color="0.5", linewidth=0.8, linestyle=":")
        _key(ax, name, "SPH ring means (markers)")
        ax.axvline(1.0, color="0.6", linewidth=0.8, linestyle="--")
        ax.text(1.0, ax.get_ylim()[1], " source edge", va="top", fontsize=8, color="0.4")
        ax.set_xlabel(R_OVER_R)
        ax.set_ylabel(label)
        ax.set_title(f"Fig. {number}: {what} against distance at several times\n{_caption(sc, ds)}", fontsize=9)
        _legend_right(ax)
        _save(fig, output)


HISTORY_RADII = (0.5, 1.0, 1.5, 2.0, 4.0, 6.0)  # r / R


def _histories(run_nc, output, name, number) -> None:
    ds, sc = _with_exact(run_nc, f"fig{number:02d}")
    label, which, _, what = _FIELD[name]
    radius = sc.source.radius
    # SPH and the exact solution at the particles go through the same ring means and
    # interpolation in r, so their difference is the SPH error alone.
    centre, values = radial_means(ds, name)
    _, exact_values = radial_means(ds, f"{name}_exact")
    times = ds.time.values
    dense_t = np.geomspace(times[0], times[-1], 120)
    seconds, _, unit_name = time_unit(times)
    base = sc.initial.temperature if name == "temperature" else sc.initial.moisture
    ratios = [ratio for ratio in HISTORY_RADII if ratio * radius <= sc.domain.radius]
    ex_dense = np.array([_exact_cylinder(sc, ds, radius * np.array(ratios), t)[which] for t in dense_t])
    with matplotlib.style.context(STYLE):
        fig = Figure()
        ax = fig.subplots()
        for j, ratio in enumerate(ratios):
            r = ratio * radius
            sph = np.array([np.interp(r, centre, row) for row in values])
            ex = np.array([np.interp(r, centre, row) for row in exact_values])
            err = np.abs(sph - ex).max() / max(np.abs(ex - base).max(), 1e-300)
            line, = ax.plot(dense_t / seconds, ex_dense[:, j], "-")
            ax.plot(times / seconds, sph, "o", mfc="none", color=line.get_color(),
                    label=f"r/R = {ratio:g}  (max error {err:.1e} of the change)")
        _key(ax, name, "SPH, interpolated in r (markers)")
        ax.set_xscale("log")
        ax.set_xlabel(f"time since the source was switched on ({unit_name})")
        ax.set_ylabel(label)
        ax.set_title(f"Fig. {number}: {what} against time at several distances\n{_caption(sc, ds)}", fontsize=9)
        _legend_right(ax)
        _save(fig, output)


# -- the accuracy atlas ---------------------------------------------------------------------

_MARKERS = ["o", "s", "^", "D", "v", "P", "X", "*"]
_LINESTYLES = ["-", "--", ":", "-."]
_STYLED_BY_LINE = "rule"  # the paper's centre rule dashed, the volume fraction solid


def _methods(ds):
    """(label, selection, colour, linestyle) for every combination of the swept
    parameters other than spacing, no two drawn alike: the source rule sets the line
    style, the other parameters the colour (20 colours once 10 do not suffice; past 20,
    further line styles)."""
    import itertools

    others = [d for d in ds.dims if d not in ("time", "spacing_ratio")]
    by_colour = [d for d in others if d != _STYLED_BY_LINE]
    colour_combos = list(itertools.product(*(range(ds.sizes[d]) for d in by_colour)))
    palette = matplotlib.rcParams["axes.prop_cycle"].by_key()["color"]
    if len(colour_combos) > len(palette):
        palette = [matplotlib.colors.to_hex(c) for c in matplotlib.colormaps["tab20"].colors]
    rounds = -(-len(colour_combos) // len(palette))  # colour rounds, each in its own line styles
    for combo in itertools.product(*(range(ds.sizes[d]) for d in others)):
        index = dict(zip(others, combo))
        c = colour_combos.index(tuple(index[d] for d in by_colour))
        style = index.get(_STYLED_BY_LINE, 0) * rounds + c // len(palette)
        sel = {d: ds[d].values[i] for d, i in index.items()}
        label = ", ".join(f"{v}".replace("_", " ") for v in sel.values()) or "engine"
        yield label, sel, palette[c % len(palette)], _LINESTYLES[style % len(_LINESTYLES)]


def _atlas_fields(ds):
    return [f for f in ("temperature_error_l2", "moisture_error_l2") if f in ds and np.isfinite(ds[f]).any()]


def _error_axes(ax, ds, field, xlabel):
    """Log-log axes of one field's relative L2 error at the sweep's last output time."""
    quantity = field.split("_")[0]
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel(xlabel)
    ax.set_ylabel(f"relative L2 error of the {quantity} change (–)")
    ax.set_title(f"{quantity} at t = {format_time(float(ds.time[-1]))}, {ds.attrs['error_region']}", fontsize=10)


def _sparse_log_labels(ax):
    """On an x axis spanning about a decade, minor ticks and labels at 2 and 5 times a
    power of ten only: the default labels 2, 3, 4 and 6 times it, and they collide."""
    low, high = ax.get_xlim()
    if np.log10(high / low) <= 1.5:
        ax.xaxis.set_minor_locator(matplotlib.ticker.LogLocator(subs=(2.0, 5.0)))
        ax.xaxis.set_minor_formatter(matplotlib.ticker.LogFormatterSciNotation(
            labelOnlyBase=False, minor_thresholds=(np.inf, np.inf)))


def _shared_legend(fig, handles, labels, panels):
    """The panels share their series: one legend, below them."""
    fig.legend(handles, labels, loc="outside lower center", ncol=panels + 1, fontsize=7)


def work_precision(gathered_nc, output) -> None:
    """Error against solve wall time, one curve per method, one marker shape per spacing."""
    ds = read(gathered_nc)
    sc = scenario_from_json(ds.attrs["base_scenario"])
    fields = _atlas_fields(ds)
    with matplotlib.style.context(STYLE):
        fig = Figure(figsize=(5.2 * len(fields), 4.6), layout="constrained")
        axes = fig.subplots(1, len(fields), squeeze=False)
        for ax, field in zip(axes[0], fields):
            for label, sel, colour, linestyle in _methods(ds):
                sub = ds.sel(sel).isel(time=-1)
                wall, err = sub.solve_wall_time.values, sub[field].values
                ok = np.isfinite(wall) & np.isfinite(err)
                if not ok.any():
                    continue
                ax.plot(wall[ok], err[ok], linestyle=linestyle, color=colour, linewidth=1.2, label=label)
                for k in np.flatnonzero(ok):
                    ax.plot(wall[k], err[k], _MARKERS[k % len(_MARKERS)], color=colour, mfc="none")
            _error_axes(ax, ds, field, "solve wall time (s, this machine, 1 thread per run)")
            _sparse_log_labels(ax)
        for k, ratio in enumerate(ds.spacing_ratio.values):
            axes[0][0].plot([], [], _MARKERS[k % len(_MARKERS)], color="k", mfc="none",
                            label=f"spacing {sc.source_symbol}/{ratio}")
        _shared_legend(fig, *axes[0][0].get_legend_handles_labels(), len(fields))
        fig.suptitle(f"Error against run time: {sc.scene} sweep", fontsize=11)
        _save(fig, output)


def convergence(gathered_nc, output) -> None:
    """Error against spacing, with each method's observed order in the legend."""
    from .sweeps import observed_order

    ds = read(gathered_nc)
    sc = scenario_from_json(ds.attrs["base_scenario"])
    width = sc.source_width
    ratios = ds.spacing_ratio.values
    spacing = width / ratios.astype(float)
    fields = _atlas_fields(ds)
    with matplotlib.style.context(STYLE):
        methods = list(_methods(ds))  # inside the style: its colours
        orders = {label: [] for label, *_ in methods}
        fig = Figure(figsize=(5.2 * len(fields), 4.6), layout="constrained")
        axes = fig.subplots(1, len(fields), squeeze=False)
        for ax, field in zip(axes[0], fields):
            symbol = "θ" if field.startswith("temperature") else "w"
            for label, sel, colour, linestyle in methods:
                err = ds.sel(sel).isel(time=-1)[field].values
                ok = np.isfinite(err)
                if ok.sum() < 2:
                    continue
                orders[label].append(f"{observed_order(spacing[ok][-3:], err[ok][-3:]):.2f} ({symbol})")
                ax.plot(spacing[ok], err[ok], marker="o", mfc="none", linestyle=linestyle, color=colour,
                        linewidth=1.2, label=label)
            _error_axes(ax, ds, field, "particle spacing (m)")
            # Ticks at the swept spacings only: log axes spanning less than a decade
            # otherwise label minor ticks, and the labels collide.
            ax.set_xticks(spacing, [f"{h:.3g}\n{sc.source_symbol}/{ratio}" for h, ratio in zip(spacing, ratios)])
            ax.xaxis.set_minor_locator(matplotlib.ticker.NullLocator())
            ax.invert_xaxis()
        handles, labels = axes[0][0].get_legend_handles_labels()
        _shared_legend(fig, handles, [f"{label}: order {', '.join(orders[label])}" for label in labels],
                       len(fields))
        fig.suptitle(f"Convergence with spacing: {sc.scene} sweep\n(observed order fitted over the finest three)",
                     fontsize=11)
        _save(fig, output)


def response(gathered_nc, output) -> None:
    """The hottest source's temperature against the swept value (the sweep's first
    parameter; one curve per combination of the others), at the sweep's last output."""
    ds = read(gathered_nc)
    sc = scenario_from_json(ds.attrs["base_scenario"])
    sweep = json.loads(ds.attrs["sweep"])
    first = next(iter(sweep["vary"]))
    others = [d for d in ds.dims if d not in ("time", first)]
    label = sweep.get("label") or first
    with matplotlib.style.context(STYLE):
        fig = Figure(figsize=(6.4, 4.4), layout="constrained")
        ax = fig.subplots()
        import itertools

        for combo in itertools.product(*(range(ds.sizes[d]) for d in others)):
            sel = {d: ds[d].values[i] for d, i in zip(others, combo)}
            sub = ds.sel(sel).isel(time=-1)
            x = np.asarray(ds[first].values, dtype=float)
            y = sub.hottest_source_temperature.values
            ok = np.isfinite(y)
            ax.plot(x[ok], y[ok], "o-", mfc="none", label=", ".join(f"{v}" for v in sel.values()) or None)
            for xi, yi in zip(x[ok], y[ok]):
                ax.annotate(f"{yi:.1f} °C", (xi, yi), textcoords="offset points", xytext=(0, 6), fontsize=7,
                            ha="center")
        ax.set_xlabel(label)
        ax.set_ylabel("hottest source's mean temperature (°C)")
        when = format_time(float(ds.time[-1]))
        ax.set_title(f"{sc.scene} sweep {ds.attrs['title'].split()[-1]}: the hottest of {len(sc.sources)} sources, "
                     f"{when}", fontsize=9)
        if others:
            _legend_right(ax, fontsize=7, title=", ".join(others), title_fontsize=7)
        _save(fig, output)


def error_profiles(*run_ncs, output) -> None:
    """Radial profile of the pointwise temperature error, one curve per run (arrangement/rule)."""
    with matplotlib.style.context(STYLE):
        fig = Figure()
        ax = fig.subplots()
        for path in run_ncs:
            ds, sc = _with_exact(path, "error_profiles")
            t = float(ds.time[-1])
            exact_last = ds.temperature_exact.values[-1]
            err = (ds.temperature.values[-1] - exact_last) / (exact_last.max() - sc.initial.temperature)
            ds = ds.assign(point_error=(("time", "particle"), np.broadcast_to(err, ds.temperature.shape)))
            centre, values = radial_means(ds, "point_error")
            p = sc.particles
            ax.plot(centre / sc.source.radius, values[-1], "-",
                    label=f"{p.arrangement}, {sc.source.rule.replace('_', ' ')} rule, {p.operator}")
        ax.axvline(1.0, color="0.6", linewidth=0.8, linestyle="--")
        ax.axhline(0, color="0.3", linewidth=0.6)
        ax.set_xlabel(R_OVER_R)
        ax.set_ylabel("(SPH − exact) / max temperature rise (–), ring means")
        ax.set_title(f"Pointwise temperature error at t = {format_time(t)}, spacing {ds.attrs['spacing_used']:.3g} m")
        _legend_right(ax)
        _save(fig, output)


# -- the buried scene -----------------------------------------------------------------------


def _buried_frame(ax, sc) -> None:
    """The soil's outline, the ground surface (thick, at y = 0) and every source's circle."""
    w, d = sc.domain.half_width, sc.domain.depth
    ax.add_patch(Rectangle((-w, -d), 2 * w, d, fill=False, edgecolor="0.4", linewidth=0.8))
    ax.plot([-w, w], [0.0, 0.0], color="#8c510a", linewidth=2.5, solid_capstyle="butt")
    for src in sc.sources:
        ax.add_patch(Circle((src.x, -src.depth), src.radius, fill=False, edgecolor="white", linewidth=1.0))
    ax.set_aspect("equal")
    ax.set_xlim(-w, w)
    ax.set_ylim(-d, 0.05 * d)
    ax.grid(False)


#: Colours of the materials on the material map, the scenario's ground first.
_MATERIAL_COLOURS = ["#d9c7a1", "#f4a582", "#92c5de", "#b8e186", "#c2a5cf", "#fdb863", "#bababa"]


def _material_map(ax, ds, sc) -> None:
    """Each particle's material (the ``material`` variable), one colour each, named."""
    names = str(ds.material.attrs["flag_meanings"]).split()
    colours = matplotlib.colors.ListedColormap([_MATERIAL_COLOURS[k % len(_MATERIAL_COLOURS)]
                                                for k in range(len(names))])
    spacing = float(ds.attrs["spacing_used"])
    ax.scatter(ds.x.values, ds.y.values, c=ds.material.values, cmap=colours, vmin=-0.5, vmax=len(names) - 0.5,
               marker="s", s=(72 * spacing / (2 * sc.domain.half_width) * 3.2) ** 2, linewidths=0)
    _buried_frame(ax, sc)
    for k, name in enumerate(names):
        m = sc.material if k == 0 else sc.materials[name]
        label = "soil" if k == 0 else name
        ax.plot([], [], "s", color=colours(k), label=f"{label}: k = {m.conductivity:g} W/(m K)")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.12), fontsize=7, ncol=1)
    ax.set_title("materials (by particle centre)", fontsize=9)


def buried_maps(run_nc, output) -> None:
    """Temperature and water content over the soil at up to three output times, with the
    surface, the sources and the zone where the water content left [0, 1]; beside them the
    materials of ground that is not uniform."""
    ds, sc = _open(run_nc)
    x, y = ds.x.values, ds.y.values
    picks = _pick_times(ds.time.values, most=3)
    fields = [("temperature", "temperature (°C)", "inferno")]
    if "moisture" in ds:
        fields.append(("moisture", "volumetric water content (–)", "BrBG"))
    ground = "material" in ds
    with matplotlib.style.context(STYLE):
        width = 3.4 * (len(picks) + ground) + 1.2
        fig = Figure(figsize=(width, 3.0 * len(fields) + 0.8 + 0.6 * ground), layout="constrained")
        grid = fig.add_gridspec(len(fields), len(picks) + ground)
        axes = np.array([[fig.add_subplot(grid[r, c + ground]) for c in range(len(picks))]
                         for r in range(len(fields))])
        if ground:
            _material_map(fig.add_subplot(grid[:, 0]), ds, sc)
        for row, (name, label, cmap) in zip(axes, fields):
            values = ds[name].values[picks]
            levels = matplotlib.ticker.MaxNLocator(20).tick_values(values.min(), values.max())
            for ax, k, v in zip(row, picks, values):
                filled = ax.tricontourf(x, y, v, levels=levels, cmap=cmap, extend="both")  # no blank at an end
                if name == "moisture" and ds.moisture_inadmissible.values[k].any():
                    ax.tricontourf(x, y, ds.moisture_inadmissible.values[k].astype(float), levels=[0.5, 1.5],
                                   colors="none", hatches=["////"])
                    ax.tricontour(x, y, ds.moisture_inadmissible.values[k].astype(float), levels=[0.5],
                                  colors="red", linewidths=0.8)
                if ground:  # where the materials meet
                    ax.tricontour(x, y, ds.material.values.astype(float),
                                  levels=np.arange(int(ds.material.values.max())) + 0.5, colors="0.75",
                                  linewidths=0.6)
                _buried_frame(ax, sc)
                ax.set_title(f"{name}, t = {format_time(float(ds.time.values[k]))}", fontsize=9)
            fig.colorbar(filled, ax=list(row), label=label, shrink=0.9)
            row[0].set_ylabel("y (m), ground surface at 0")
        for ax in axes[-1]:
            ax.set_xlabel("x (m)")
        note = (" Red outline, hatched: water content outside [0, 1] (moisture_inadmissible)."
                if "moisture" in ds and ds.moisture_inadmissible.values.any() else "")
        note += " Grey lines: where the materials meet." if ground else ""
        fig.suptitle(f"Buried sources: surface {sc.surface}, sides {sc.sides}; "
                     f"{len(sc.sources)} sources (white circles), spacing {ds.attrs['spacing_used']:g} m.{note}",
                     fontsize=9)
        _save(fig, output)


#: The source figure's right panel: the last day, exact every half hour.
_LAST_DAY, _DENSE_EVERY = 86400.0, 1800.0
_SOURCE_STYLES = [("o", "-"), ("s", "--"), ("^", ":"), ("D", "-.")]


def buried_sources(run_nc, output) -> None:
    """Each source's mean temperature against time, SPH markers and, where the ground has
    one, exact lines: over the whole run, and over its last day with the exact solution
    every half hour; below, SPH minus exact relative to the source's largest rise."""
    ds, sc = _open(run_nc)
    times = ds.time.values
    t0 = sc.initial.temperature
    known = "source_temperature_exact" in ds
    last = times >= times[-1] - _LAST_DAY * (1 + 1e-12)
    zoom = last.sum() >= 3
    with matplotlib.style.context(STYLE):
        fig = Figure(figsize=(10.0 if zoom else 7.0, 5.6 if known else 4.0), layout="constrained")
        axes = fig.subplots(2 if known else 1, 2 if zoom else 1, sharex="col", squeeze=False,
                            **({"height_ratios": [2, 1]} if known else {}))
        panels = [(axes[:, 0], np.ones_like(last), time_unit(times))]
        if zoom:
            if known:
                dense = np.arange(times[-1] - _LAST_DAY, times[-1] + 0.5 * _DENSE_EVERY, _DENSE_EVERY)
                exact_dense = sc.exact_source_means(dense)[:, 0] + t0
            panels.append((axes[:, 1], last, (3600.0, "h", "hours")))
        for column, pick, (seconds, _, unit_name) in panels:
            top = column[0]
            for j, name in enumerate(ds.source.values):
                marker, style = _SOURCE_STYLES[j % len(_SOURCE_STYLES)]
                sph = ds.source_temperature.values[:, j]
                colour = f"C{j}"
                top.plot(times[pick] / seconds, sph[pick], marker, mfc="none", color=colour, label=str(name))
                if not known:
                    continue
                exact = ds.source_temperature_exact.values[:, j]
                if zoom and pick is last:
                    top.plot(dense / seconds, exact_dense[:, j], style, color=colour)
                else:
                    top.plot(times / seconds, exact, style, color=colour)
                rise = max(np.abs(exact - t0).max(), 1e-300)
                column[1].plot(times[pick] / seconds, (sph - exact)[pick] / rise, marker + style, color=colour,
                               mfc="none")
            column[-1].set_xlabel(f"time since the sources were switched on ({unit_name})")
        axes[0, 0].set_ylabel("mean temperature over the source (°C)")
        if known:
            axes[1, 0].set_ylabel("(SPH − exact) / largest rise")
        axes[0, 0].set_title("the whole run (exact at the output times)" if known else "the whole run", fontsize=9)
        if zoom:
            axes[0, 1].set_title("the last day (exact every half hour)" if known else "the last day", fontsize=9)
        top = axes[0, -1]
        if known:
            top.plot([], [], "k-", label="exact (lines)")
        top.plot([], [], "ko", mfc="none", label="SPH (markers)")
        _legend_right(top)
        against = "SPH against the exact image solution" if known else \
            "SPH (ground of several materials: no exact solution)"
        fig.suptitle(f"Source temperatures, {against}: surface {sc.surface}, sides {sc.sides}, spacing "
                     f"{ds.attrs['spacing_used']:g} m, {ds.attrs['integrator']}", fontsize=9)
        _save(fig, output)


# -- soil that dries ---------------------------------------------------------------------------


def _dry_zone_limit(sc) -> float:
    """The water content below which the figures call the soil dry: half the initial."""
    return 0.5 * sc.initial.moisture


def _conductivity(sc, ds, k) -> np.ndarray:
    """Each particle's conductivity at output ``k``, W/(m K), from its material's law."""
    rise = ds.temperature.values[k] - sc.initial.temperature
    w = ds.moisture.values[k]
    which = ds.material.values if "material" in ds else np.zeros(w.shape, dtype=int)
    out = np.empty_like(w)
    for m, material in enumerate(sc.material_list()):
        curve, here = material.curves()["conductivity"], which == m
        out[here] = curve(rise[here] if curve.variable == "temperature_rise" else w[here])
    return out


def drying_maps(run_nc, output) -> None:
    """Water content and conductivity over the soil at up to three output times, the dry
    zone (water content below half the initial) outlined, and the source's edge."""
    ds, sc = _open(run_nc)
    if "moisture" not in ds:
        raise InputError(f"figure drying_maps: {run_nc} is a run of heat alone; this figure maps the water content")
    if any(getattr(m, "conductivity", None) is None for m in sc.material_list()):
        raise InputError(f"figure drying_maps: {run_nc}'s ground is given by its thermal diffusivity, with no "
                         "conductivity to map; this figure reads a soil given by conductivity and heat capacity")
    x, y = ds.x.values, ds.y.values
    near = ds.r.values <= 6 * sc.source.radius
    picks = _pick_times(ds.time.values, most=3)
    dry = _dry_zone_limit(sc)
    fields = [("volumetric water content (–)", "BrBG", lambda k: ds.moisture.values[k]),
              ("conductivity (W/(m·K))", "viridis", lambda k: _conductivity(sc, ds, k))]
    with matplotlib.style.context(STYLE):
        fig = Figure(figsize=(3.3 * len(picks) + 1.4, 6.6), layout="constrained")
        axes = fig.subplots(2, len(picks), squeeze=False, sharex=True, sharey=True)
        for row, (label, cmap, values_at) in zip(axes, fields):
            values = np.array([values_at(k)[near] for k in picks])
            levels = matplotlib.ticker.MaxNLocator(20).tick_values(values.min(), values.max())
            for ax, k, v in zip(row, picks, values):
                # extend: a value at the range's end by round-off is drawn, not left blank
                filled = ax.tricontourf(x[near], y[near], v, levels=levels, cmap=cmap, extend="both")
                w = ds.moisture.values[k][near]
                if w.min() < dry < w.max():
                    ax.tricontour(x[near], y[near], w, levels=[dry], colors="red", linewidths=1.0)
                ax.add_patch(Circle((0.0, 0.0), sc.source.radius, fill=False, color="white", linewidth=0.8,
                                    linestyle="--"))
                ax.set_aspect("equal")
                ax.set_title(f"t = {format_time(float(ds.time.values[k]))}", fontsize=9)
            fig.colorbar(filled, ax=list(row), label=label, shrink=0.9)
            row[0].set_ylabel("y (m)")
        for ax in axes[-1]:
            ax.set_xlabel("x (m)")
        fig.suptitle(f"Soil that dries around the source: red, the dry zone's edge (water content {dry:g}, half the "
                     f"initial {sc.initial.moisture:g}); white dashed, the source (R = {sc.source.radius:g} m); "
                     f"spacing {ds.attrs['spacing_used']:g} m, {ds.attrs['integrator']}", fontsize=9)
        _save(fig, output)


def _source_mean(ds, name) -> np.ndarray:
    """The mean of ``name`` over the source, weighted by each particle's share of it, per time."""
    weight = ds.volume.values * ds.source_fraction.values
    return ds[name].values @ weight / weight.sum()


def _dry_radius(ds, sc) -> np.ndarray:
    """The dry zone's outer radius (the farthest particle below half the initial water), m, per time."""
    below = ds.moisture.values < _dry_zone_limit(sc)
    return np.where(below.any(axis=1), np.max(np.where(below, ds.r.values, 0.0), axis=1), 0.0)


def drying_sources(drying_nc, linear_nc, output) -> None:
    """The source's mean temperature against time in soil that dries and in the linear
    model's soil (the same soil's properties at its initial state, held), side by side with
    the dry zone's radius and the lowest water content."""
    runs = [("soil that dries", *_open(drying_nc)), ("linear model", *_open(linear_nc))]
    for label, ds, _ in runs:
        if "moisture" not in ds:
            raise InputError(f"figure drying_sources: the {label}'s run is of heat alone; this figure compares water")
    seconds, _, unit_name = time_unit(runs[0][1].time.values)
    with matplotlib.style.context(STYLE):
        fig = Figure(figsize=(12.5, 4.0), layout="constrained")
        axes = fig.subplots(1, 3)
        for (label, ds, sc), style in zip(runs, ("o-", "s--")):
            t = ds.time.values / seconds
            axes[0].plot(t, _source_mean(ds, "temperature"), style, mfc="none", label=label)
            axes[1].plot(t, _dry_radius(ds, sc) / sc.source.radius, style, mfc="none", label=label)
            axes[2].plot(t, ds.moisture.values.min(axis=1), style, mfc="none", label=label)
        axes[2].axhline(0.0, color="0.5", linewidth=0.8, linestyle=":")
        _shade_inadmissible(axes[2])
        for ax in axes:
            ax.set_xscale("log")
            ax.set_xlabel(f"time ({unit_name})")
        axes[0].set_ylabel("mean temperature over the source (°C)")
        axes[1].set_ylabel("dry zone's radius / R")
        axes[2].set_ylabel("lowest volumetric water content (–)")
        _legend_right(axes[2])
        sc = runs[0][2]
        fig.suptitle(f"The source in soil that dries and in the linear model, time since the source was switched "
                     f"on; the dry zone: water content below half the initial ({_dry_zone_limit(sc):g}). "
                     f"R = {sc.source.radius:g} m, φ = {sc.source.strength:g} K/s at the initial state, spacing "
                     f"{runs[0][1].attrs['spacing_used']:g} m", fontsize=9)
        _save(fig, output)


@dataclass(frozen=True)
class Drawing:
    """A figure: what draws it, and what it reads: a ``run`` result, a ``particles`` file
    (``soilsph particles``) or a gathered ``atlas``; a run or particles of ``scenes``."""

    draw: Callable
    reads: str
    scenes: tuple[str, ...] = ()


FIGURES = {
    "fig02": Drawing(arrangement, "particles", ("cylinder",)),
    "fig03": Drawing(arrangement, "particles", ("cylinder",)),
    "fig04": Drawing(arrangement, "particles", ("cylinder",)),
    "fig05": Drawing(rod, "run", ("rod",)),
    "fig07": Drawing(partial(_profiles, name="temperature", number=7), "run", ("cylinder",)),
    "fig08": Drawing(partial(_profiles, name="moisture", number=8), "run", ("cylinder",)),
    "fig09": Drawing(partial(_histories, name="temperature", number=9), "run", ("cylinder",)),
    "fig10": Drawing(partial(_histories, name="moisture", number=10), "run", ("cylinder",)),
    "work_precision": Drawing(work_precision, "atlas"),
    "convergence": Drawing(convergence, "atlas"),
    "response": Drawing(response, "atlas"),
    "error_profiles": Drawing(error_profiles, "run", ("cylinder",)),
    "buried_maps": Drawing(buried_maps, "run", ("buried",)),
    "buried_sources": Drawing(buried_sources, "run", ("buried",)),
    "drying_maps": Drawing(drying_maps, "run", ("cylinder",)),
    "drying_sources": Drawing(drying_sources, "run", ("cylinder",)),
}


def draw(name: str, *inputs, output) -> None:
    FIGURES[name].draw(*inputs, output=output)


def check_inputs(name: str, inputs: list[str]) -> None:
    """Refuse a figure this module does not draw, a count of files it does not take, and
    a file that is not what it reads, from the files' attributes, before any is read."""
    if name not in FIGURES:
        raise InputError(f"figure: no figure named {name!r}; the figures are {', '.join(FIGURES)}")
    drawing = FIGURES[name]
    parameters = inspect.signature(drawing.draw).parameters.values()
    wanted = [p.name for p in parameters if p.kind is p.POSITIONAL_OR_KEYWORD and p.name != "output"
              and p.default is p.empty]
    if not any(p.kind is p.VAR_POSITIONAL for p in parameters) and len(inputs) != len(wanted):
        raise InputError(f"figure {name}: takes {len(wanted)} file{'s' if len(wanted) > 1 else ''} "
                         f"({', '.join(wanted)}), got {len(inputs)}")
    for path in inputs:
        what, scene = _kind(path)
        if what != drawing.reads or (drawing.scenes and scene not in drawing.scenes):
            raise InputError(f"figure {name}: {path} is {_named(what, (scene,) if scene else ())}; "
                             f"this figure reads {_named(drawing.reads, drawing.scenes)}")


_KINDS = {"run": "run", "particles": "particle file", "atlas": "gathered atlas"}


def _named(what: str, scenes: tuple[str, ...]) -> str:
    if what not in _KINDS:
        return what
    words = f"{' or '.join(scenes)} {_KINDS[what]}" if scenes else _KINDS[what]
    return ("an " if words[0] in "aeiou" else "a ") + words


def _kind(path) -> tuple[str, str | None]:
    """("run" | "particles" | "atlas" | "no soilsph result", scene) of a NetCDF file,
    from its attributes."""
    ds = read_attributes(path)
    if "base_scenario" in ds:
        return "atlas", None
    if "scenario" not in ds:
        return "no soilsph result", None
    scene = json.loads(ds["scenario"]).get("scene")
    return ("run" if "steps" in ds else "particles"), scene
