"""Every figure draws from tiny result files and writes its PNG and PDF; the checks a
reader would make by eye, where they can be made in code (legends beside the data, the
inadmissible band where water content goes below 0, one radial unit, the time unit)."""

import os
import subprocess
import sys
import warnings

import matplotlib.style
import numpy as np
import pytest
import xarray as xr
import yaml

from soilsph import parse_scenario, simulate, write
from soilsph.workflow import figures
from soilsph.workflow import sweeps as atlas
from soilsph.results import InadmissibleMoistureWarning, particle_dataset
from soilsph.workflow.config import Sweep

from conftest import cylinder, rod, scene_dict

DAY = 86400.0


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    """Run, arrangement and gathered-sweep files, each as small as its figure allows."""
    tmp = tmp_path_factory.mktemp("figures")
    out = {}
    out["rod"] = write(simulate(rod(particles={"spacing": 0.02}, time={"end": 0.5, "outputs": [0.1, 0.5],
                                                                        "step": None})), tmp / "rod.nc")
    # A small held disk over 300 days: the water content near the source goes below 0.
    long_cylinder = cylinder(domain={"radius": 2.5}, particles={"spacing": 0.1},
                             time={"end": 300 * DAY, "outputs": [DAY, 10 * DAY, 100 * DAY, 300 * DAY]})
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", InadmissibleMoistureWarning)
        out["cylinder"] = write(simulate(long_cylinder), tmp / "cylinder.nc")
    out["particles"] = write(particle_dataset(cylinder(particles={"spacing": 0.1}, domain={"radius": 1.0})),
                             tmp / "annular.nc")
    # The shipped drying sand and its linear counterpart in a small disk, at twice the load,
    # over 30 days: a dry zone forms.
    for name in ("drying", "drying_linear"):
        d = scene_dict(name)
        d["domain"], d["particles"]["spacing"], d["source"]["strength"] = {"radius": 1.5}, 0.1, 1e-4
        d["time"].update(end=30 * DAY, outputs=[DAY, 10 * DAY, 30 * DAY])
        out[name] = write(simulate(parse_scenario(d), exact=False), tmp / f"{name}.nc")
    sweeps = {
        "cylinder": Sweep(base="cylinder", fixed={"domain.radius": 1.0, "time.end": DAY, "time.outputs": [DAY]},
                          vary={"spacing_ratio": [3, 4], "arrangement": ["rectangular", "annular"],
                                "rule": ["volume_fraction", "centre"]}),
        "rod": Sweep(base="rod", fixed={"time.step": None, "time.end": 0.5, "time.outputs": [0.5]},
                     vary={"spacing_ratio": [10, 25], "operator": ["brookshaw", "corrected"]}),
    }
    for name, sweep in sweeps.items():
        scene = tmp / f"{name}.yaml"
        scene.write_text(yaml.safe_dump(scene_dict(name)))
        points = atlas.sweep_points(name, sweep, scene)
        runs = []
        for k, point in enumerate(points):
            runs.append(tmp / name / f"{k}.nc")
            atlas.run_point(point, runs[-1])
        out[f"{name}_sweep"] = write(atlas.gather(name, sweep, points, runs), tmp / f"{name}_sweep.nc")
        out[f"{name}_runs"] = runs
    return out


def keeping(kept, save=figures._save):
    """A stand-in for ``figures._save`` that saves and keeps each figure in ``kept``."""

    def keep(fig, output):
        kept.append(fig)
        fig.canvas.draw()  # legends and text get their final positions
        save(fig, output)

    return keep


@pytest.fixture
def drawn(monkeypatch):
    """The figures each call draws, kept for inspection after they are saved."""
    kept = []
    monkeypatch.setattr(figures, "_save", keeping(kept))
    return kept


CALLS = {
    "fig02": lambda f: [f["particles"]],
    "fig05": lambda f: [f["rod"]],
    "fig07": lambda f: [f["cylinder"]],
    "fig08": lambda f: [f["cylinder"]],
    "fig09": lambda f: [f["cylinder"]],
    "fig10": lambda f: [f["cylinder"]],
    "work_precision": lambda f: [f["cylinder_sweep"]],
    "convergence": lambda f: [f["cylinder_sweep"]],
    "error_profiles": lambda f: f["cylinder_runs"][:4],
    "drying_sources": lambda f: [f["drying"], f["drying_linear"]],
}


@pytest.fixture(scope="module")
def drawings(files, tmp_path_factory):
    """Each figure of CALLS drawn once, for every test that looks at it: where it was
    written, and the figure."""
    out = tmp_path_factory.mktemp("drawn")
    kept = {}
    with pytest.MonkeyPatch.context() as patch:
        for name, inputs in CALLS.items():
            figs = []
            patch.setattr(figures, "_save", keeping(figs))
            figures.draw(name, *inputs(files), output=out / f"{name}.png")
            (kept[name],) = figs
    return out, kept


def _overlaps(a, b):
    return a.x0 < b.x1 and b.x0 < a.x1 and a.y0 < b.y1 and b.y0 < a.y1


@pytest.mark.parametrize("name", list(CALLS))
def test_figure_writes_png_and_pdf_with_legends_beside_the_data(drawings, name):
    out, kept = drawings
    output = out / f"{name}.png"
    assert output.stat().st_size > 1000 and output.with_suffix(".pdf").stat().st_size > 1000
    fig = kept[name]
    legends = [a.get_legend() for a in fig.axes if a.get_legend()] + fig.legends
    assert legends
    for legend in legends:
        box = legend.get_window_extent()
        for ax in fig.axes:
            assert not _overlaps(box, ax.get_window_extent()), f"{name}: legend over the axes"


def test_rod_sweep_figures_draw_without_moisture(files, tmp_path):
    for name in ("work_precision", "convergence"):
        figures.draw(name, files["rod_sweep"], output=tmp_path / f"{name}.png")
        assert (tmp_path / f"{name}.pdf").is_file()


@pytest.mark.parametrize("name", ["fig08", "fig10"])
def test_water_content_below_zero_is_shaded_and_in_the_legend(drawings, name):
    (ax,) = drawings[1][name].axes
    assert ax.get_ylim()[0] < 0
    band = [p for p in ax.patches if p.get_label() == figures.INADMISSIBLE]
    assert len(band) == 1 and band[0].get_visible()
    assert figures.INADMISSIBLE in [t.get_text() for t in ax.get_legend().get_texts()]


def test_no_band_when_the_water_content_stays_admissible(files, drawn, tmp_path):
    figures.draw("fig10", files["cylinder_runs"][0], output=tmp_path / "w.png")
    ax = drawn[0].axes[0]
    assert not [p for p in ax.patches if p.get_label() == figures.INADMISSIBLE]


@pytest.mark.parametrize("name", ["fig07", "fig08", "error_profiles"])
def test_distance_is_r_over_R_everywhere(drawings, name):
    assert drawings[1][name].axes[0].get_xlabel().startswith("r / R")


def test_cylinder_times_read_in_days_and_the_rods_in_seconds(drawings):
    profiles, histories, rod_fig = (drawings[1][name].axes[0] for name in ("fig07", "fig09", "fig05"))
    assert "t = 300 d" in [t.get_text().split("  ")[0] for t in profiles.get_legend().get_texts()]
    assert histories.get_xlabel().endswith("(days)")
    assert "t = 0.5 s" in [t.get_text().split("  ")[0] for t in rod_fig.get_legend().get_texts()]


def test_every_work_precision_series_looks_different(drawings):
    ax = drawings[1]["work_precision"].axes[0]
    looks = {line.get_label(): (line.get_color(), line.get_linestyle()) for line in ax.get_lines()
             if line.get_label()[0] != "_" and not line.get_label().startswith("spacing")}
    assert len(looks) == 4 and len(set(looks.values())) == 4  # 2 arrangements x 2 rules
    assert looks["annular, centre"][1] == "--" and looks["annular, volume fraction"][1] == "-"


@pytest.mark.parametrize("vary", [
    {"arrangement": ["rectangular", "staggered", "annular"], "rule": ["volume_fraction", "centre"],
     "operator": ["brookshaw", "corrected"]},  # the small atlas: 12 series, more than 10 colours
    {"arrangement": ["rectangular", "staggered", "annular"], "rule": ["volume_fraction", "centre"],
     "operator": ["brookshaw", "corrected"], "kernel": ["gaussian", "wendland_c2", "cubic_spline"],
     "smoothing": [1.0, 1.3]},  # the full atlas: 72
])
def test_method_styles_are_distinct_however_many(vary):
    ds = xr.Dataset(coords={name: (name, values) for name, values in {"spacing_ratio": [5, 10], **vary}.items()})
    with matplotlib.style.context(figures.STYLE):
        looks = [(colour, style) for _, _, colour, style in figures._methods(ds)]
    assert len(looks) == np.prod([len(v) for v in vary.values()]) == len(set(looks))


def test_convergence_ticks_are_the_swept_spacings(drawings):
    ax = drawings[1]["convergence"].axes[0]
    assert np.allclose(sorted(ax.get_xticks()), sorted(0.5 / np.array([3, 4])))
    assert not ax.xaxis.get_minorticklocs().size


def test_importing_the_figures_leaves_the_backend_and_pyplot_alone(files, tmp_path):
    code = ("import sys, matplotlib; from soilsph.workflow import figures; "
            f"figures.draw('fig05', {str(files['rod'])!r}, output={str(tmp_path / 'rod.png')!r}); "
            "print(matplotlib.get_backend(), 'matplotlib.pyplot' in sys.modules)")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          env={**os.environ, "MPLBACKEND": "svg"})
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split() == ["svg", "False"]
    assert (tmp_path / "rod.png").read_bytes().startswith(b"\x89PNG")


def test_the_drying_maps_outline_the_dry_zone(files, drawn, tmp_path):
    """Water content and conductivity at each picked time; where the soil has dried below
    half its initial water, a red contour at that water content."""
    figures.draw("drying_maps", files["drying"], output=tmp_path / "maps.png")
    (fig,) = drawn
    assert (tmp_path / "maps.pdf").stat().st_size > 1000
    labels = [a.get_ylabel() for a in fig.axes]
    assert "conductivity (W/(m·K))" in labels and "volumetric water content (–)" in labels, labels
    ds = xr.open_dataset(files["drying"])
    assert float(ds.moisture.values[-1].min()) < 0.125  # it did dry ...
    last = [a for a in fig.axes if a.get_title() == "t = 30 d"]
    assert last and all(any(np.allclose(c.get_edgecolor()[0][:3], (1, 0, 0)) for c in a.collections if
                            hasattr(c, "get_edgecolor") and len(c.get_edgecolor())) for a in last)  # ... outlined


def test_the_drying_sources_read_as_hotter_than_the_linear_model(files, drawings):
    """The source's mean temperature is drawn for both soils, the drying one hotter at the
    end: the drawn lines are the runs' own source means."""
    _, kept = drawings
    fig = kept["drying_sources"]
    lines = {l.get_label(): l for l in fig.axes[0].get_lines()}
    drying, linear = lines["soil that dries"].get_ydata(), lines["linear model"].get_ydata()
    assert drying[-1] > linear[-1] and drying[0] == pytest.approx(linear[0], abs=0.05)


def test_the_drying_maps_refuse_a_soil_with_no_conductivity_in_one_line(files, tmp_path):
    """The paper's cylinder gives a thermal diffusivity alone: nothing to map, said in one line."""
    from soilsph.errors import InputError

    with pytest.raises(InputError, match="given by its thermal diffusivity, with no conductivity to map") as err:
        figures.draw("drying_maps", files["cylinder"], output=tmp_path / "maps.png")
    assert "\n" not in str(err.value) and not (tmp_path / "maps.png").exists()
