"""Every quantity the engine writes, declared once: dims, units and meaning.

The NetCDF attributes are taken from here (never retyped elsewhere), so a
variable's unit and description live in exactly one place.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Variable:
    dims: tuple[str, ...]
    units: str
    long_name: str
    standard_name: str | None = None
    comment: str | None = None  # may name {region}: the error region, filled in per scene

    def attrs(self, **context: str) -> dict[str, str]:
        out = {"units": self.units, "long_name": self.long_name}
        if self.standard_name:
            out["standard_name"] = self.standard_name
        if self.comment:
            out["comment"] = self.comment.format(**context)
        return out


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


VARIABLES: dict[str, Variable] = {
    "time": Variable(("time",), "s", "time since the source was switched on", "time"),
    "x": Variable(("particle",), "m", "particle x position", "projection_x_coordinate"),
    "y": Variable(("particle",), "m", "particle y position", "projection_y_coordinate"),
    "r": Variable(("particle",), "m", "distance from the source centre"),
    "volume": Variable(("particle",), "m2", "particle volume: its share of the plane (area per unit depth)"),
    "volume_line": Variable(("particle",), "m", "particle volume: its share of the line (length)"),
    "source_fraction": Variable(("particle",), "1", "fraction of the particle's source term that is switched on"),
    "temperature": Variable(("time", "particle"), "degC", "soil temperature, T0 + theta", "soil_temperature"),
    "moisture": Variable(("time", "particle"), "1", "volumetric water content, initial + w"),
    "moisture_inadmissible": Variable(
        ("time", "particle"), "1", "1 where the volumetric water content lies outside [0, 1]"
    ),
    "temperature_exact": Variable(
        ("time", "particle"), "degC", "soil temperature by the exact solution at the particle, T0 + theta*",
        comment="soilsph.exact: the rod's unbounded line; the cylinder's disk held at its initial state "
                "from the radius in attribute exact_boundary_radius"),
    "moisture_exact": Variable(
        ("time", "particle"), "1", "volumetric water content by the exact solution at the particle, initial + w*",
        comment="soilsph.exact: the disk held at its initial state from the radius in attribute "
                "exact_boundary_radius"),
    **{f"{field}_error_{norm}": _error(field, symbol, norm)
       for field, symbol in (("temperature", "theta"), ("moisture", "w")) for norm in ("l2", "max")},
}


def attrs(name: str, **context: str) -> dict[str, str]:
    return VARIABLES[name].attrs(**context)


def dims(name: str) -> tuple[str, ...]:
    return VARIABLES[name].dims
