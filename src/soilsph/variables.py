"""Every quantity a result file holds, declared once: dims, units and meaning.

The variables' NetCDF attributes are taken from here (never retyped elsewhere), and so
are the global attributes' units and meanings (``ATTRIBUTES``): each lives in exactly one
place.  A file lists its global attributes' units in ``attribute_units``.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Variable:
    dims: tuple[str, ...]
    units: str | None  # None: a label, which has no units (CF)
    long_name: str
    standard_name: str | None = None
    comment: str | None = None  # may name {region}: the error region, filled in per scene

    def attrs(self, **context: str) -> dict[str, str]:
        out = {"long_name": self.long_name} if self.units is None else {"units": self.units, "long_name": self.long_name}
        if self.standard_name:
            out["standard_name"] = self.standard_name
        if self.comment:
            out["comment"] = self.comment.format(**context)
        return out


#: The norms every field's error is reported in, per output time.
ERROR_NORMS = ("l2", "max")
#: The fields a scene may carry, each with its exact counterpart and errors.
FIELDS = ("temperature", "moisture")


def error_name(field: str, norm: str) -> str:
    return f"{field}_error_{norm}"


#: Every error variable, temperature's first.
ERRORS = tuple(error_name(field, norm) for field in FIELDS for norm in ERROR_NORMS)


def _error(field: str, symbol: str, norm: str) -> Variable:
    """A relative error of ``field``'s change against the exact solution, per output time."""
    change = {"theta": "theta = temperature - T0 and theta* = temperature_exact - T0",
              "w": "w = moisture - initial and w* = moisture_exact - initial"}[symbol]
    if norm == "l2":
        name = "relative L2 (volume-weighted)"
        formula = (f"sqrt(sum_i V_i ({symbol}_i - {symbol}*_i)^2) / sqrt(sum_i V_i {symbol}*_i^2), "
                   "V_i the particle volume,")
    else:
        name = "relative max"
        formula = f"max_i |{symbol}_i - {symbol}*_i| / max_i |{symbol}*_i|"
    return Variable(("time",), "1", f"{name} error of the {field} change against the exact solution",
                    comment=f"{formula} over the particles i with {{region}} (attribute error_region); "
                            f"{change}; the numerator alone where {symbol}* is "
                            "zero on every particle")


def _source_mean(words: str, units: str, exact: bool) -> Variable:
    """A field averaged over each source's disk, by the particles or by the exact solution."""
    if exact:
        return Variable(("time", "source"), units, f"{words} averaged over the source's disk by the exact solution",
                        comment="soilsph.images: the image sums averaged over the disk by Gauss-Legendre in r and "
                                "the trapezoid rule in angle")
    return Variable(("time", "source"), units, f"{words} averaged over the source's disk",
                    comment="a bicubic spline through the particles' values (continued beyond each edge by its "
                            "mirror images) averaged over the disk by the exact means' rule")


VARIABLES: dict[str, Variable] = {
    "time": Variable(("time",), "s", "time since the source was switched on", "time",
                     comment="the steady state (integrator steady) is the one time inf"),
    "x": Variable(("particle",), "m", "particle x position", "projection_x_coordinate"),
    "y": Variable(("particle",), "m", "particle y position", "projection_y_coordinate"),
    "r": Variable(("particle",), "m", "distance from the source centre"),
    "volume": Variable(("particle",), "m2", "particle volume: its share of the plane (area per unit depth)"),
    "volume_line": Variable(("particle",), "m", "particle volume: its share of the line (length)"),
    "source": Variable(("source",), None, "source name"),
    "source_fraction": Variable(("particle",), "1", "fraction of the particle's source term that is switched on",
                                comment="with several sources (buried), one row per source: dims (source, particle); "
                                        "the buried scene's engine spreads each row once (attribute source_spread)"),
    "material": Variable(("particle",), None, "the material each particle holds",
                         comment="by the particle's centre; flag_meanings names them: 'material' (the scenario's "
                                 "ground), then each of 'materials' in order"),
    "temperature": Variable(("time", "particle"), "degC", "soil temperature, T0 + theta", "soil_temperature"),
    "moisture": Variable(("time", "particle"), "1", "volumetric water content, initial + w"),
    "moisture_inadmissible": Variable(
        ("time", "particle"), "1", "1 where the volumetric water content lies outside [0, 1]"
    ),
    "temperature_exact": Variable(
        ("time", "particle"), "degC", "soil temperature by the exact solution at the particle, T0 + theta*",
        comment="soilsph.exact: the rod's unbounded line; the cylinder's disk held at its initial state "
                "from the radius in attribute exact_boundary_radius; soilsph.images: the buried sources' image "
                "sums in their rectangle, Duhamel over each load's steps"),
    "moisture_exact": Variable(
        ("time", "particle"), "1", "volumetric water content by the exact solution at the particle, initial + w*",
        comment="soilsph.exact: the disk held at its initial state from the radius in attribute "
                "exact_boundary_radius; soilsph.images: the buried sources' image sums"),
    **{f"source_{field}{suffix}": _source_mean(words, units, exact)
       for field, words, units in (("temperature", "soil temperature", "degC"),
                                   ("moisture", "volumetric water content", "1"))
       for suffix, exact in (("", False), ("_exact", True))},
    "source_temperature_error": Variable(
        ("time", "source"), "1", "relative error of the source's mean temperature rise against the exact one",
        comment="|Tbar - Tbar*| / |Tbar* - T0| from source_temperature (Tbar) and source_temperature_exact (Tbar*); "
                "the numerator alone where Tbar* = T0"),
    "hottest_source_temperature": Variable(("time",), "degC", "the hottest source's mean temperature",
                                           comment="the largest of source_temperature over the sources (sweeps)"),
    "source_temperature_error_max": Variable(("time",), "1", "the largest relative error of any source's mean "
                                                             "temperature rise",
                                             comment="the largest of source_temperature_error over the sources "
                                                     "(sweeps)"),
    **{error_name(field, norm): _error(field, symbol, norm)
       for field, symbol in (("temperature", "theta"), ("moisture", "w")) for norm in ERROR_NORMS},
}


def attrs(name: str, **context: str) -> dict[str, str]:
    return VARIABLES[name].attrs(**context)


def dims(name: str) -> tuple[str, ...]:
    return VARIABLES[name].dims


@dataclass(frozen=True)
class Attribute:
    """A global attribute: its units (None for text) and meaning."""

    units: str | None
    meaning: str


ATTRIBUTES: dict[str, Attribute] = {
    # provenance
    "Conventions": Attribute(None, "the CF conventions the file follows"),
    "source": Attribute(None, "the software that wrote the file"),
    "software_version": Attribute(None, "soilsph's version"),
    "scenario": Attribute(None, "the validated scenario, JSON: soilsph.scenario.scenario_from_json rebuilds it"),
    "title": Attribute(None, "what the file holds"),
    "history": Attribute(None, "how the file was made"),
    # the run's method
    "integrator": Attribute(None, "the time integrator"),
    "time_step": Attribute("s", "the time step (inf: the integrator takes none)"),
    "explicit_step_limit": Attribute("s", "the largest stable explicit Euler step, 2 / spectral_radius"),
    "spectral_radius": Attribute("s-1", "spectral radius of the semi-discrete operator A"),
    "spacing_used": Attribute("m", "the particle spacing the arrangement used (annular rounds it)"),
    "particles": Attribute("1", "number of domain particles"),
    "held_particles": Attribute("1", "particles beyond the domain (held at the initial state, or mirror images)"),
    "neighbour_entries": Attribute("1", "entries of the SPH operator off its diagonal (neighbour pairs, both ways): "
                                        "those CSR stores, zero weights at the kernel's reach included; the "
                                        "stencil's non-zero ones"),
    # the run's cost
    "steps": Attribute("1", "time steps (Krylov: basis vectors)"),
    "operator_applications": Attribute("1", "passes of the SPH operator: an Euler step or an RKL2 stage (both "
                                            "fields in one pass) counts one, TR-BDF2 each product with one field, "
                                            "Krylov each basis vector twice (built, then summed)"),
    "linear_solves": Attribute("1", "sparse linear solves (TR-BDF2, steady)"),
    "steady_residual": Attribute("1", "the steady solve's largest relative residual ||A u + b|| / ||b|| over its fields"),
    "linear_solver": Attribute(None, "how the steady state was solved: direct (a sparse factorisation) or multigrid "
                                     "conjugate gradients"),
    "solver_iterations": Attribute("1", "conjugate-gradient iterations of the steady solve, every field (0: direct)"),
    "newton_iterations": Attribute("1", "Newton iterations of ground whose properties depend on its state, every "
                                        "stage or load step"),
    "load_steps": Attribute("1", "load fractions the nonlinear steady state's continuation solved for, the full "
                                 "load last (1: Newton from the linear solution reached it at once)"),
    "step_halvings": Attribute("1", "TR-BDF2 steps retaken at half the step because Newton did not converge"),
    "steps_shortened": Attribute("1", "explicit steps shortened to the stability bound of the state they started "
                                      "from"),
    "threads": Attribute("1", "threads the engine's loops ran on"),
    "setup_wall_time": Attribute("s", "wall time of arrangement, neighbour search, operator and spectral bound"),
    "solve_wall_time": Attribute("s", "wall time of the time stepping, numba compilation excluded"),
    "exact_wall_time": Attribute("s", "wall time of the exact solution at every particle and output, and of the "
                                      "scene's exact summaries (absent: the run asked for none)"),
    # verification
    "error_region": Attribute(None, "the particles the error variables are taken over"),
    "exact_boundary_radius": Attribute("m", "where the exact solution holds the initial state (cylinder)"),
    "source_spread": Attribute("m2", "c: the operator L is driven with each source's share of the cells, "
                                     "spread once by L, share + c L share (buried)"),
    # sweeps
    "sweep_point": Attribute(None, "the sweep point a run belongs to, as its results folder names it"),
    "base_scenario": Attribute(None, "a gathered sweep's first run's scenario, JSON (each point changes it)"),
    "sweep": Attribute(None, "the sweep's settings, JSON: base scene, fixed and swept values"),
}


def global_attrs(**values) -> dict:
    """``values`` as a file's global attributes, each declared in ``ATTRIBUTES``, with
    ``attribute_units`` listing the units of those that have one."""
    unknown = set(values) - set(ATTRIBUTES)
    if unknown:
        raise KeyError(f"undeclared global attributes: {sorted(unknown)} (declare them in soilsph.variables)")
    units = "; ".join(f"{name}: {ATTRIBUTES[name].units}" for name in values if ATTRIBUTES[name].units)
    return {**values, "attribute_units": units}
