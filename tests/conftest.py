"""Shared scenario builders and the reduced pipeline: the repository's scene files and
config, shrunk where a test needs speed."""

from __future__ import annotations

import os

# Dense LAPACK in the tests (the operators' eigenvalues) on one BLAS thread: OpenBLAS's
# threads spin while they wait, so where other work holds the cores a dense eigenvalue
# problem takes many times as long.  The engine's threads are numba's, so no result of
# the package depends on this.  Set before NumPy loads; a value already set is kept.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import copy  # noqa: E402  (after the BLAS setting, like every import below)
import functools
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from soilsph import parse_scenario
from soilsph.scenario import read_yaml
from soilsph.workflow.config import SCENE_FOLDER, scene_file

# The stop-signal tests play a user pressing Ctrl-C at a terminal.  A test run started in
# the background by a script (`pytest &`, as a CI runner may start it) inherits SIGINT
# ignored, which Python, and soilsph after it, rightly keep ignored in every child; put
# the terminal's disposition back so these tests see what that user sees.  (nohup ignores
# SIGHUP instead: the test that sends it resets it in its child alone, so that a run
# under nohup still outlives its terminal.)
if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)

ROOT = Path(__file__).resolve().parents[1]
SCENES = ROOT / SCENE_FOLDER


@functools.cache
def _scene_file(name: str) -> dict:
    return read_yaml(SCENES / f"{name}.yaml")


def scene_dict(name: str) -> dict:
    """The repository's scene file ``name`` as a mapping, a fresh copy to change.  Each file
    is read once: the strict reader is pure Python, and hundreds of tests start from these."""
    return copy.deepcopy(_scene_file(name))


#: The buried scene's soil before it had backfill: one material, given by its diffusivity.
UNIFORM_SOIL = {"thermal_diffusivity": 1.0e-6, "moisture_diffusivity": 1.5e-6, "thermal_moisture_diffusivity": 1.0e-8}


def uniform_dict(name: str) -> dict:
    """The repository's scene file ``name`` with its ground made one material, in the
    diffusivity's form (the buried scene's cables in the soil it had before its backfill,
    by Krylov); the other scenes as they are."""
    d = scene_dict(name)
    if d.get("regions"):
        d["material"] = dict(UNIFORM_SOIL)
        del d["materials"], d["regions"]
        d["time"]["integrator"] = "krylov"
    return d


def scene(name: str, **changes) -> object:
    """The repository's scene ``name`` with nested overrides, e.g. particles={"arrangement": ...}."""
    d = scene_dict(name)
    for key, value in changes.items():
        if isinstance(value, dict) and isinstance(d.get(key), dict):
            d[key].update(value)
        else:
            d[key] = value
    return parse_scenario(d)


def cylinder(**changes) -> object:
    return scene("cylinder", **changes)


def rod(**changes) -> object:
    return scene("rod", **changes)


#: Mirrored rectangles by their edges' signs (left, right, bottom, top): held, insulated, both.
EDGES = {"held edges": (-1, -1, -1, -1), "insulated edges": (1, 1, 1, 1), "mixed edges": (1, -1, 1, -1)}


def lattice_particles(arrangement: str, kernel: str = "gaussian", ratio: float = 1.0, spacing: float = 0.1):
    """Particles of a plane arrangement on a 1 m disk with a 0.3 m source, or (an ``EDGES``
    key) a mirrored 1.6 m x 0.9 m rectangle: every kind of row the operator sees."""
    from soilsph.engine import geometry
    from soilsph.engine.kernels import reach

    depth = reach(kernel, ratio, spacing)
    if arrangement in EDGES:
        signs = dict(zip(("left", "right", "bottom", "top"), EDGES[arrangement]))
        return geometry.mirrored_rectangle(spacing, 0.8, 0.9, depth, signs, [(0.1, -0.4, 0.25)], "volume_fraction")
    return geometry.PLANE_ARRANGEMENTS[arrangement](spacing, 1.0, depth, 0.3, "volume_fraction")


def relative(a, b) -> float:
    """The largest difference of ``a`` from ``b``, relative to ``b``'s largest value."""
    import numpy as np

    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


FIVE_DAYS = 432000.0


@pytest.fixture
def short_cylinder():
    """R/5 on a 2.5 m disk to one day: about 2,000 particles, well under a second."""
    return cylinder(domain={"radius": 2.5}, particles={"spacing": 0.1},
                    time={"end": 86400.0, "outputs": [43200.0, 86400.0], "integrator": "euler", "step": None})


def snakemake(workdir: Path, *args: str, timeout: float = 900) -> subprocess.CompletedProcess:
    """The repository's Snakefile run in ``workdir`` (its own config/ and results/)."""
    cmd = [sys.executable, "-m", "snakemake", "-s", str(ROOT / "Snakefile"), "-d", str(workdir), *args]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)


def reduced_workflow(work: Path) -> Path:
    """Copy config/ into ``work``, shrunk so that every rule still runs but each job takes
    seconds: coarse scenes, two resolutions per sweep, one day, no catalogue."""
    shutil.copytree(ROOT / "config", work / "config")
    rod = read_yaml(scene_file(work, "rod"))
    rod["particles"]["spacing"] = 0.02
    rod["time"].pop("step")
    scene_file(work, "rod").write_text(yaml.safe_dump(rod))
    cyl = read_yaml(scene_file(work, "cylinder"))
    cyl["particles"]["spacing"] = 0.1
    cyl["domain"]["radius"] = 2.0
    scene_file(work, "cylinder").write_text(yaml.safe_dump(cyl))
    buried = read_yaml(scene_file(work, "buried"))
    buried["particles"]["spacing"] = 0.025
    buried["time"] = {**buried["time"], "end": 172800.0, "outputs": [43200.0, 86400.0, 129600.0, 172800.0]}
    scene_file(work, "buried").write_text(yaml.safe_dump(buried))
    for name in ("drying", "drying_linear"):
        drying = read_yaml(scene_file(work, name))
        drying["domain"]["radius"] = 1.5
        drying["time"] = {**drying["time"], "end": 864000.0, "outputs": [86400.0, 432000.0, 864000.0]}
        scene_file(work, name).write_text(yaml.safe_dump(drying))
    cfg = read_yaml(work / "config" / "config.yaml")
    small = cfg["sweep_sets"]["small"]
    small["cylinder"]["fixed"]["domain.radius"] = 1.5
    small["cylinder"]["fixed"]["time.outputs"] = [43200.0, 86400.0]
    small["cylinder"]["fixed"]["time.end"] = 86400.0
    small["cylinder"]["vary"] = {"spacing_ratio": [5, 10], "arrangement": ["rectangular", "staggered", "annular"],
                                 "rule": ["volume_fraction"]}
    small["rod"]["vary"] = {"spacing_ratio": [10, 25], "operator": ["brookshaw", "corrected"]}
    small["rod"]["fixed"] = {"time.step": None, "time.end": 0.5, "time.outputs": [0.5]}
    small["buried"]["vary"] = {"spacing_ratio": [2, 4], "operator": ["corrected"]}
    small["load"]["fixed"]["particles.spacing"] = 0.025
    small["load"]["vary"] = {"load": [0.5, 1.0], "material.conductivity.two_zone.dry": [1.0, 0.4]}
    cfg["stability_report"] = False
    (work / "config" / "config.yaml").write_text(yaml.safe_dump(cfg))
    return work


@pytest.fixture(scope="session")
def workflow(tmp_path_factory):
    """The reduced pipeline run once on this machine; shared by the pipeline and SLURM tests."""
    work = reduced_workflow(tmp_path_factory.mktemp("pipeline"))
    proc = snakemake(work, "--cores", "2")
    assert proc.returncode == 0, proc.stderr[-3000:]
    return work
