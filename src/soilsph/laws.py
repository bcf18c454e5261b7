"""Property laws: a soil's conductivity, heat capacity and moisture diffusivities as functions
of its state, in the forms a scenario gives them (a number, a table, a named law with its
literature parameters), each reduced to the one thing the engine evaluates, a ``Curve``.

A ``Curve`` is piecewise linear in one variable (the volumetric water content, or the
temperature rise over the initial state) and constant beyond its ends.  A table is one as
given; a named law is sampled at ``SAMPLES`` points across the range where it changes, which
is how HYDRUS-1D evaluates its hydraulic functions too: a step then costs one lookup per
particle and coefficient whatever the law, and the sampling error (relative, of order
(range / SAMPLES)^2 times the law's curvature) lies far below the discretisation's
(docs/measurements.md).  ``exact(x)`` evaluates a law as written, for the exact solutions.

Numba-free and scipy-free: validation reads it.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from typing import Annotated, ClassVar, Literal, Union

import numpy as np
from pydantic import Discriminator, Field, Tag, model_validator

from .labels import shown
from .parameters import CONDUCTIVITY, DIFFUSIVITY, HEAT_CAPACITY, THERMAL_MOISTURE_DIFFUSIVITY, FieldProblem, Model, \
    quantity

#: Points a named law is sampled at across its range.
SAMPLES = 8193
#: The volumetric heat capacity of liquid water, J/(m^3 K).
WATER_CAPACITY = 4.18e6
#: The conductivity of liquid water, W/(m K) (Johansen 1975).
WATER_CONDUCTIVITY = 0.57
#: Quartz's conductivity, W/(m K), and the other minerals' (Johansen 1975).
QUARTZ_CONDUCTIVITY = 7.7


@dataclass(frozen=True)
class Curve:
    """values at nodes (increasing), linear between them and constant beyond, in
    ``variable``: "water_content" (volumetric, absolute) or "temperature_rise" (K over
    the initial temperature)."""

    variable: str
    nodes: np.ndarray
    values: np.ndarray

    @property
    def constant(self) -> bool:
        return bool(np.all(self.values == self.values[0]))

    def __call__(self, x):
        return np.interp(x, self.nodes, self.values)

    def slope(self, x):
        """d value / d variable: each segment's slope, 0 beyond the ends."""
        x = np.asarray(x, dtype=float)
        seg = np.clip(np.searchsorted(self.nodes, x, side="right") - 1, 0, len(self.nodes) - 2)
        slopes = np.diff(self.values) / np.diff(self.nodes)
        inside = (x >= self.nodes[0]) & (x < self.nodes[-1])
        return np.where(inside, slopes[seg], 0.0)


def number_curve(value: float) -> Curve:
    return Curve("water_content", np.array([0.0, 1.0]), np.array([float(value), float(value)]))


def _sampled(variable: str, low: float, high: float, function) -> Curve:
    nodes = np.linspace(low, high, SAMPLES)
    return Curve(variable, nodes, np.asarray(function(nodes), dtype=float))


# -- a table -------------------------------------------------------------------------------

WaterContent = Annotated[float, Field(strict=True, ge=0.0, le=1.0)]


class Table(Model):
    """A property against volumetric water content: piecewise linear, constant beyond the ends."""

    tag: ClassVar[str] = "table"

    water_content: list[WaterContent] = Field(min_length=2, max_length=10_000,
                                              description="volumetric water contents, increasing")
    value: list[Annotated[float, Field(strict=True, ge=0.0, le=1e10)]] = Field(
        min_length=2, max_length=10_000, description="the property at each, in the property's units")

    @model_validator(mode="after")
    def _monotone(self):
        if len(self.value) != len(self.water_content):
            raise FieldProblem("value", f"one value per water content: {len(self.value)} values for "
                                        f"{len(self.water_content)} water contents")
        if any(b <= a for a, b in zip(self.water_content, self.water_content[1:])):
            raise FieldProblem("water_content", "the water contents must increase")
        return self

    def curve(self) -> Curve:
        return Curve("water_content", np.array(self.water_content, dtype=float), np.array(self.value, dtype=float))

    def exact(self, w):
        return self.curve()(w)


# -- conductivity ----------------------------------------------------------------------------

Porosity = Annotated[float, Field(strict=True, gt=0.0, lt=1.0)]
Share = Annotated[float, Field(strict=True, ge=0.0, le=1.0)]


def _solid_conductivity(quartz: float) -> float:
    """The solids' conductivity from the quartz fraction q (Johansen 1975): 7.7^q k_o^(1-q)."""
    other = 2.0 if quartz > 0.2 else 3.0
    return QUARTZ_CONDUCTIVITY ** quartz * other ** (1.0 - quartz)


class _Saturation(Model):
    porosity: Porosity = Field(description="n, the pore volume fraction; water content n is saturation")
    quartz: Share = Field(description="quartz fraction of the solids")

    def saturated(self) -> float:
        """k_sat = k_s^(1-n) k_w^n, W/(m K)."""
        n = self.porosity
        return _solid_conductivity(self.quartz) ** (1.0 - n) * WATER_CONDUCTIVITY ** n

    def saturation(self, w):
        return np.clip(np.asarray(w, dtype=float) / self.porosity, 0.0, 1.0)

    def curve(self) -> Curve:
        return _sampled("water_content", 0.0, self.porosity, self.exact)


class JohansenLaw(_Saturation):
    """Johansen (1975): k = k_dry + Ke (k_sat - k_dry), Ke = log10(Sr) + 1 (fine) or
    0.7 log10(Sr) + 1 (coarse), k_dry from the dry density."""

    soil: Literal["coarse", "fine"] = Field(description="coarse (sands, gravels) or fine (silts, clays)")
    dry_density: Annotated[float, Field(strict=True, ge=100.0, le=3000.0)] | None = Field(
        None, description="kg/m^3; absent: 2700 (1 - porosity)")

    omitted = frozenset({"dry_density"})

    def dry(self) -> float:
        rho = self.dry_density if self.dry_density is not None else 2700.0 * (1.0 - self.porosity)
        return (0.135 * rho + 64.7) / (2700.0 - 0.947 * rho)

    def exact(self, w):
        sr = self.saturation(w)
        with np.errstate(divide="ignore"):
            log = np.log10(np.where(sr > 0, sr, 1.0))
        ke = np.where(sr > 0, (0.7 if self.soil == "coarse" else 1.0) * log + 1.0, 0.0)
        ke = np.clip(ke, 0.0, 1.0)
        return self.dry() + ke * (self.saturated() - self.dry())


#: Côté & Konrad (2005): kappa by soil class.
COTE_KONRAD_KAPPA = {"gravel_coarse_sand": 4.6, "medium_fine_sand": 3.55, "silt_clay": 1.9}


class CoteKonradLaw(_Saturation):
    """Côté & Konrad (2005): Ke = kappa Sr / (1 + (kappa - 1) Sr), k_dry = 0.75 10^(-1.2 n)."""

    soil: Literal[tuple(COTE_KONRAD_KAPPA)] = Field(description="the soil class, for kappa")  # type: ignore[valid-type]

    def dry(self) -> float:
        return 0.75 * 10.0 ** (-1.2 * self.porosity)

    def exact(self, w):
        sr = self.saturation(w)
        kappa = COTE_KONRAD_KAPPA[self.soil]
        ke = kappa * sr / (1.0 + (kappa - 1.0) * sr)
        return self.dry() + ke * (self.saturated() - self.dry())


class TwoZoneLaw(Model):
    """IEC 60287-1-1's two-zone soil in the temperature form: ``moist`` below the critical
    rise, ``dry`` above, joined by a smooth step (C^1, 3s^2 - 2s^3) of width ``transition``
    centred on it."""

    moist: quantity(CONDUCTIVITY) = Field(description="W/(m K), below the critical rise")
    dry: quantity(CONDUCTIVITY) = Field(description="W/(m K), above it")
    critical_rise: Annotated[float, Field(strict=True, gt=0.0, le=1e3)] = Field(
        description="K over the initial temperature (DIN VDE 0276-1000: about 15 at unity load factor)")
    transition: Annotated[float, Field(strict=True, gt=0.0, le=1e3)] = Field(description="K, the step's width")

    @model_validator(mode="after")
    def _step_above_zero(self):
        if self.transition / 2 >= self.critical_rise:
            raise FieldProblem("transition", f"the step must lie above the initial temperature: transition / 2 = "
                                             f"{shown(self.transition / 2)} K reaches below zero from critical_rise "
                                             f"= {shown(self.critical_rise)} K")
        return self

    def step(self, theta):
        s = np.clip((np.asarray(theta, dtype=float) - self.critical_rise) / self.transition + 0.5, 0.0, 1.0)
        return s * s * (3.0 - 2.0 * s)

    def exact(self, theta):
        return self.moist + (self.dry - self.moist) * self.step(theta)

    def curve(self) -> Curve:
        half = self.transition / 2
        return _sampled("temperature_rise", self.critical_rise - half, self.critical_rise + half, self.exact)


# -- heat capacity -----------------------------------------------------------------------------


class CapacityLaw(Model):
    """C = dry + water w, J/(m^3 K): the solids' and the pore water's."""

    dry: quantity(HEAT_CAPACITY) = Field(description="J/(m^3 K), the dry soil's ((1 - n) 2.0e6 for most minerals)")
    water: quantity(HEAT_CAPACITY) = Field(WATER_CAPACITY, description="J/(m^3 K), liquid water's")

    def exact(self, w):
        return self.dry + self.water * np.clip(np.asarray(w, dtype=float), 0.0, 1.0)

    def curve(self) -> Curve:
        return Curve("water_content", np.array([0.0, 1.0]), np.array([self.dry, self.dry + self.water]))


# -- moisture diffusivity ------------------------------------------------------------------------

#: Carsel & Parrish (1988) classes: theta_r, theta_s, alpha (1/m), n, K_s (m/s).
CARSEL_PARRISH = {
    "sand": (0.045, 0.43, 14.5, 2.68, 712.8e-2 / 86400),
    "loamy_sand": (0.057, 0.41, 12.4, 2.28, 350.2e-2 / 86400),
    "sandy_loam": (0.065, 0.41, 7.5, 1.89, 106.1e-2 / 86400),
    "loam": (0.078, 0.43, 3.6, 1.56, 24.96e-2 / 86400),
    "silt_loam": (0.067, 0.45, 2.0, 1.41, 10.8e-2 / 86400),
    "clay_loam": (0.095, 0.41, 1.9, 1.31, 6.24e-2 / 86400),
}
#: D_w = K dpsi/dtheta is 0 at Se = 0 and unbounded at Se = 1 (dpsi/dSe diverges there):
#: the law is taken within these effective saturations and constant beyond, positive and
#: bounded, as a numerical model of it must be.
SATURATION_RANGE = (0.01, 0.99)


class VanGenuchtenLaw(Model):
    """van Genuchten (1980) - Mualem: Se = (w - theta_r)/(theta_s - theta_r),
    K = K_s Se^0.5 [1 - (1 - Se^(1/m))^m]^2, m = 1 - 1/n, D_w = K |dpsi/dtheta|; a
    Carsel & Parrish (1988) class, or its five parameters."""

    soil: Literal[tuple(CARSEL_PARRISH)] | None = Field(  # type: ignore[valid-type]
        None, description="a Carsel & Parrish (1988) class; or give all of theta_r, theta_s, alpha, n, ks")
    theta_r: Share | None = Field(None, description="residual water content")
    theta_s: Share | None = Field(None, description="saturated water content")
    alpha: Annotated[float, Field(strict=True, gt=0.0, le=1e3)] | None = Field(None, description="1/m")
    n: Annotated[float, Field(strict=True, gt=1.0, le=20.0)] | None = Field(None, description="the shape exponent")
    ks: Annotated[float, Field(strict=True, gt=0.0, le=1.0)] | None = Field(None, description="K_s, m/s")

    omitted = frozenset({"soil", "theta_r", "theta_s", "alpha", "n", "ks"})

    @model_validator(mode="after")
    def _one_form(self):
        own = [self.theta_r, self.theta_s, self.alpha, self.n, self.ks]
        if self.soil is None and any(v is None for v in own):
            raise FieldProblem("soil", "give a soil class, or all of theta_r, theta_s, alpha, n and ks")
        if self.soil is not None and any(v is not None for v in own):
            raise FieldProblem("soil", "give a soil class or its parameters, not both")
        r, s = self.parameters()[:2]
        if not r < s:
            raise FieldProblem("theta_s", f"theta_s = {shown(s)} must exceed theta_r = {shown(r)}")
        return self

    def parameters(self) -> tuple[float, float, float, float, float]:
        if self.soil is not None:
            return CARSEL_PARRISH[self.soil]
        return self.theta_r, self.theta_s, self.alpha, self.n, self.ks

    def exact(self, w):
        r, s, alpha, n, ks = self.parameters()
        m = 1.0 - 1.0 / n
        se = np.clip((np.asarray(w, dtype=float) - r) / (s - r), *SATURATION_RANGE)
        k = ks * np.sqrt(se) * (1.0 - (1.0 - se ** (1.0 / m)) ** m) ** 2
        # psi = (1/alpha) (Se^(-1/m) - 1)^(1/n); |dpsi/dSe| below
        dpsi = (1.0 / (alpha * n * m)) * (se ** (-1.0 / m) - 1.0) ** (1.0 / n - 1.0) * se ** (-1.0 / m - 1.0)
        return k * dpsi / (s - r)

    def curve(self) -> Curve:
        r, s = self.parameters()[:2]
        low, high = (r + f * (s - r) for f in SATURATION_RANGE)
        return _sampled("water_content", low, high, self.exact)


# -- the forms a scenario gives --------------------------------------------------------------------

def _law_tag(value):
    """Which law a mapping gives, by its key; in parentheses, the mark of a branch that an
    error's location leaves out (``parameters.is_branch``)."""
    tag = "table"
    if isinstance(value, dict):
        tag = next((k for k in ("johansen", "cote_konrad", "two_zone", "van_genuchten") if k in value),
                   "capacity" if "dry" in value else "table")
    elif isinstance(value, Model):
        tag = value.tag
    return f"({tag})"


class _Named(Model):
    """A named law as one key, ``{johansen: {...}}``."""

    tag: ClassVar[str] = ""

    def curve(self) -> Curve:
        return getattr(self, self.tag).curve()

    def exact(self, x):
        return getattr(self, self.tag).exact(x)

    @property
    def variable(self) -> str:
        return self.curve().variable


class Johansen(_Named):
    tag: ClassVar[str] = "johansen"
    johansen: JohansenLaw


class CoteKonrad(_Named):
    tag: ClassVar[str] = "cote_konrad"
    cote_konrad: CoteKonradLaw


class TwoZone(_Named):
    tag: ClassVar[str] = "two_zone"
    two_zone: TwoZoneLaw


class VanGenuchten(_Named):
    tag: ClassVar[str] = "van_genuchten"
    van_genuchten: VanGenuchtenLaw


class Capacity(CapacityLaw):
    tag: ClassVar[str] = "capacity"


def _tagged(*choices):
    return Annotated[Union[tuple(Annotated[c, Tag(f"({c.tag})")] for c in choices)], Discriminator(_law_tag)]


#: What each property may be besides a number.
ConductivityLaw = _tagged(Table, Johansen, CoteKonrad, TwoZone)
CapacityForm = _tagged(Table, Capacity)
MoistureLaw = _tagged(Table, VanGenuchten)
ThermalMoistureLaw = Table

def number_or(number, law):
    """A property's type: a number, or a law (any mapping), told apart before either is
    checked, so that a bad law is reported as the law's problem, not as "not a number"."""
    return Annotated[Union[Annotated[number, Tag("(number)")], Annotated[law, Tag("(law)")]],
                     Discriminator(lambda v: "(law)" if isinstance(v, (dict, Model)) else "(number)")]


#: Each property's range (positive), for checking what a law yields; D_T may be 0.
RANGES = {"conductivity": CONDUCTIVITY, "heat_capacity": HEAT_CAPACITY, "moisture_diffusivity": DIFFUSIVITY,
          "thermal_moisture_diffusivity": THERMAL_MOISTURE_DIFFUSIVITY}


def curve_of(value, key: str) -> Curve:
    """The ``Curve`` a property's value (a number or a law) is evaluated by; refuses a law
    whose values leave the property's range."""
    if isinstance(value, (int, float)):
        return number_curve(value)
    return _sampled_law(type(value), value.model_dump_json(), key)


@lru_cache(maxsize=256)
def _sampled_law(kind, given: str, key: str) -> Curve:
    """A law's curve, sampled once per law and property: validation, the cost estimate and
    the engine each ask for it (a law, being a frozen model, is its JSON)."""
    curve = kind.model_validate_json(given).curve()
    low, high = RANGES[key]
    zero_allowed = key == "thermal_moisture_diffusivity"
    bad = (curve.values > high) | ((curve.values < low) & ~((curve.values == 0) & zero_allowed))
    if np.any(bad):
        at = float(curve.values[np.argmax(bad)])
        raise FieldProblem(key, f"the law gives {shown(at)}, outside {low:g} to {high:g} "
                                f"({'0 or ' if zero_allowed else ''}positive, in the property's units)")
    curve.nodes.flags.writeable = curve.values.flags.writeable = False  # shared by every caller
    return curve
