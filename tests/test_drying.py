"""Soil whose properties depend on its state (soilsph.laws, engine.nonlinear, engine.newton):
the laws against their literature values, the nonlinear loops against linear ground's with
constant laws and against finite differences, conservation, the exact nonlinear steady
state by the Kirchhoff transform (soilsph.kirchhoff), and the refusals."""

import numpy as np
import pytest

from conftest import uniform_dict
from soilsph import parse_scenario, simulate
from soilsph.laws import CoteKonradLaw, JohansenLaw, TwoZoneLaw, VanGenuchtenLaw
from soilsph.materials import Material
from soilsph.run import Engine
from soilsph.scenario import ScenarioError

TWO_ZONE = {"conductivity": {"two_zone": {"moist": 1.0, "dry": 0.4, "critical_rise": 15.0, "transition": 20.0}},
            "heat_capacity": 2.0e6}
#: A soil that dries as it heats: k, C, D_w and D_T all tables over water content, D_T
#: vanishing where the soil is dry.
DRYING = {"conductivity": {"water_content": [0.0, 0.05, 0.1, 0.2, 0.35], "value": [0.3, 0.8, 1.1, 1.4, 1.7]},
          "heat_capacity": {"dry": 1.2e6},
          "moisture_diffusivity": {"water_content": [0.0, 0.1, 0.2, 0.35], "value": [2e-8, 2e-7, 1e-6, 3e-6]},
          "thermal_moisture_diffusivity": {"water_content": [0.0, 0.05, 0.35], "value": [0.0, 2e-9, 2e-9]}}


def orders(errors):
    errors = np.asarray(errors)
    return np.log2(errors[:-1] / errors[1:])


def trench(spacing, material, initial, integrator="steady", strength=4e-3, **changes):
    """The buried scene's three cables in a 1 m x 1 m trench, constant load."""
    d = uniform_dict("buried")
    d["domain"] = {"half_width": 0.5, "depth": 1.0}
    for s in d["sources"]:
        s["strength"] = strength
    d["particles"]["spacing"] = spacing
    d["time"] = {"integrator": integrator} if integrator == "steady" else {"integrator": integrator, **changes.pop("time")}
    d["material"], d["initial"] = material, initial
    d.update(changes)
    return parse_scenario(d)


# -- the laws ------------------------------------------------------------------------------------


def test_the_laws_give_their_literature_values():
    # Carsel & Parrish sand: D_w about 3e-8 m^2/s at Se 0.1 and 1.5e-5 at Se 0.9 (GROUND.md).
    sand = VanGenuchtenLaw(soil="sand")
    r, s = sand.parameters()[:2]
    assert sand.exact(r + 0.1 * (s - r)) == pytest.approx(2.85e-8, rel=0.01)
    assert sand.exact(r + 0.9 * (s - r)) == pytest.approx(1.51e-5, rel=0.01)
    # Cote & Konrad: a quartz sand of porosity 0.4, dry 0.75 10^-0.48, saturated k_s^0.6 k_w^0.4.
    ck = CoteKonradLaw(porosity=0.4, quartz=1.0, soil="medium_fine_sand")
    assert ck.exact(0.0) == pytest.approx(0.75 * 10 ** -0.48)
    assert ck.exact(0.4) == pytest.approx(7.7 ** 0.6 * 0.57 ** 0.4)
    # Johansen, coarse: Ke = 0.7 log10(Sr) + 1, so Ke(Sr = 0.1) = 0.3.
    j = JohansenLaw(porosity=0.4, quartz=0.6, soil="coarse")
    assert j.exact(0.04) == pytest.approx(j.dry() + 0.3 * (j.saturated() - j.dry()))
    z = TwoZoneLaw(moist=1.0, dry=0.4, critical_rise=15.0, transition=4.0)
    assert z.exact(12.9) == 1.0 and z.exact(17.1) == 0.4 and z.exact(15.0) == pytest.approx(0.7)


@pytest.mark.parametrize("law", [
    {"johansen": {"porosity": 0.4, "quartz": 0.6, "soil": "coarse"}},
    {"cote_konrad": {"porosity": 0.35, "quartz": 0.5, "soil": "silt_clay"}},
    {"water_content": [0.0, 0.1, 0.4], "value": [0.3, 1.0, 2.0]},
])
def test_a_sampled_law_is_its_formula_within_the_sampling(law):
    m = Material.model_validate({"conductivity": law, "heat_capacity": 2e6, "moisture_diffusivity": 1e-6,
                                 "thermal_moisture_diffusivity": 0.0})
    curve = m.curves()["conductivity"]
    w = np.linspace(0.0, 0.45, 3001)
    assert np.max(np.abs(curve(w) / m.conductivity.exact(w) - 1)) < 2e-4


@pytest.mark.parametrize("change, message", [
    ({"conductivity": {"water_content": [0.1, 0.05], "value": [1.0, 2.0]}}, "must increase"),
    ({"conductivity": {"water_content": [0.0, 0.1, 0.2], "value": [1.0, 2.0]}}, "one value per water content"),
    ({"conductivity": {"water_content": [0.0, 0.1], "value": [0.0, 1.0]}}, "outside"),
    ({"moisture_diffusivity": {"van_genuchten": {"soil": "sand", "n": 2.0}}}, "not both"),
    ({"moisture_diffusivity": {"van_genuchten": {"theta_r": 0.05}}}, "all of theta_r"),
    ({"thermal_diffusivity": 1e-6}, "follows from its state"),
])
def test_a_law_that_cannot_serve_is_refused_in_one_line(change, message):
    d = uniform_dict("buried")
    d["material"] = {**DRYING, **change}
    d["initial"] = {"temperature": 15.0, "moisture": 0.2}
    d["time"] = {"integrator": "steady"}
    with pytest.raises(ScenarioError, match=message) as err:
        parse_scenario(d)
    assert "\n" not in str(err.value) and "(" not in str(err.value).split(":")[0]


def test_heat_alone_refuses_a_law_over_water_content_and_krylov_refuses_any_law():
    d = uniform_dict("buried")
    d["material"] = {"conductivity": DRYING["conductivity"], "heat_capacity": 2e6}
    d["initial"] = {"temperature": 15.0}
    d["time"] = {"integrator": "steady"}
    with pytest.raises(ScenarioError, match="needs the moisture keys"):
        parse_scenario(d)
    d["material"] = TWO_ZONE
    d["time"] = {"end": 1e5, "outputs": [1e5], "integrator": "krylov"}
    with pytest.raises(ScenarioError, match=r"^time\.integrator: krylov integrates linear ground only.*euler"):
        parse_scenario(d)


def test_the_file_records_the_law_as_given():
    sc = trench(0.05, DRYING, {"temperature": 15.0, "moisture": 0.2})
    assert sc.model_dump()["material"]["conductivity"] == DRYING["conductivity"]
    assert sc.model_dump()["material"]["heat_capacity"] == {"dry": 1.2e6, "water": 4.18e6}
    assert "thermal_diffusivity" not in sc.model_dump()["material"]


# -- the loops -------------------------------------------------------------------------------------


def _state(ph, seed=1):
    rng = np.random.default_rng(seed)
    n = ph.size
    return 14 + 3 * rng.random(n), ((-0.1 + 0.15 * rng.random(n)) if ph.has_moisture else None)


@pytest.mark.parametrize("material, initial", [(TWO_ZONE, {"temperature": 15.0}),
                                               (DRYING, {"temperature": 15.0, "moisture": 0.2})])
def test_the_jacobian_is_the_balances_derivative(material, initial):
    ph = Engine.build(trench(0.05, material, initial)).physics
    n = ph.size
    theta, w = _state(ph)
    u = theta if w is None else np.concatenate([theta, w])

    def balances(v):
        th, ww = (v, None) if w is None else (v[:n], v[n:])
        out_t, out_w = np.empty(n), (None if w is None else np.empty(n))
        ph.residual(th, ww, ph.coefficients(th, ww), out_t, out_w)
        return out_t if w is None else np.concatenate([out_t, out_w])

    jac = ph.jacobian(theta, w, ph.coefficients(theta, w)).toarray()
    for k in np.random.default_rng(2).choice(len(u), 40, replace=False):
        e = np.zeros_like(u)
        e[k] = 1e-6 * max(1.0, abs(u[k]))
        column = (balances(u + e) - balances(u - e)) / (2 * e[k])
        assert np.allclose(jac[:, k], column, rtol=1e-5, atol=1e-9 * np.abs(jac).max())


def _constant(material):
    return {k: {"water_content": [0.0, 0.5], "value": [v, v]} for k, v in material.items()}


def test_constant_laws_on_the_nonlinear_loops_are_linear_ground(monkeypatch):
    soil = {"conductivity": 1.0, "heat_capacity": 2e6, "moisture_diffusivity": 1.5e-6,
            "thermal_moisture_diffusivity": 1e-8}
    initial = {"temperature": 15.0, "moisture": 0.2}
    time = {"end": 4e4, "outputs": [2e4, 4e4], "step": 100.0}
    linear = simulate(trench(0.025, soil, initial, "euler", time=time), exact=False)
    # A constant table is its number (today's bits) ...
    same = simulate(trench(0.025, _constant(soil), initial, "euler", time=time), exact=False)
    assert np.array_equal(same.temperature.values, linear.temperature.values)
    # ... and the nonlinear loops, made to take it, agree to round-off.
    monkeypatch.setattr(Material, "is_linear", property(lambda self: False))
    forced = simulate(trench(0.025, _constant(soil), initial, "euler", time=time), exact=False)
    for name in ("temperature", "moisture"):
        scale = float(np.abs(linear[name].values - linear[name].values[0, 0]).max())
        assert np.abs(forced[name].values - linear[name].values).max() < 1e-11 * scale


def test_heat_and_water_are_conserved_with_insulated_edges():
    """Insulated edges: total water sum V w constant, and the heat gained, sum over steps of
    V C(w) dtheta, the heat put in, to round-off (C(w) included)."""
    sc = trench(0.05, DRYING, {"temperature": 15.0, "moisture": 0.2}, "euler", surface="insulated",
                sides="insulated", time={"end": 2e4, "outputs": [2e4], "step": 100.0})
    ph = Engine.build(sc).physics
    n = ph.size
    volume = ph.operator.volume
    theta, w = np.zeros(n), np.zeros(n)
    f_t, f_w = np.empty(n), np.empty(n)
    heat = 0.0
    for _ in range(200):
        state = ph.rate(theta, w, f_t, f_w)
        capacity = state.values["heat_capacity"][:n]
        heat += float(np.sum(volume * capacity * 100.0 * f_t))
        theta += 100.0 * f_t
        w += 100.0 * f_w
    put_in = float(np.sum(volume * ph.power())) * 2e4
    assert heat == pytest.approx(put_in, rel=1e-12)
    assert abs(float(np.sum(volume * w))) < 1e-12 * float(np.sum(volume * np.abs(w)))
    assert w.min() < -0.01  # the soil did dry near the sources


# -- the exact nonlinear steady state ----------------------------------------------------------------


@pytest.mark.parametrize("material, initial, bound", [
    (TWO_ZONE, {"temperature": 15.0}, 6e-4),
    (DRYING, {"temperature": 15.0, "moisture": 0.2}, 2e-3),
])
def test_the_nonlinear_steady_state_converges_to_the_kirchhoff_transform(material, initial, bound):
    errors, moisture = [], []
    for spacing in (0.025, 0.0125, 0.00625):
        ds = simulate(trench(spacing, material, initial))
        assert ds.attrs["steady_residual"] < 1e-9
        errors.append(float(ds.temperature_error_l2[0]))
        if "moisture_error_l2" in ds:
            moisture.append(float(ds.moisture_error_l2[0]))
            assert float(ds.moisture.min()) > 0.0  # absolute water content: the soil never holds less than none
    assert np.all(orders(errors) >= 1.5), errors
    assert errors[-1] < bound, errors
    if moisture:
        assert np.all(orders(moisture) >= 1.5), moisture


def test_a_steady_state_newton_cannot_reach_is_refused_in_one_line(monkeypatch):
    """Where Newton fails at every load step the continuation tries, the run stops with the
    load fraction it reached, in one line."""
    from soilsph.engine import newton
    from soilsph.errors import StabilityError

    monkeypatch.setattr(newton, "NEWTON_MOST", 1)
    with pytest.raises(StabilityError, match=r"did not converge beyond [0-9.]+ of the load") as err:
        simulate(trench(0.05, TWO_ZONE, {"temperature": 15.0}), exact=False)
    assert "\n" not in str(err.value)


def test_every_integrator_reaches_the_same_drying_soil():
    """euler, rkl2 and trbdf2 on a soil that dries, over two days: rkl2 and trbdf2 converge
    in their step at second order (successive differences at halved steps), and explicit
    Euler at a small step agrees with them."""
    initial = {"temperature": 15.0, "moisture": 0.2}
    time = {"end": 1.728e5, "outputs": [8.64e4, 1.728e5]}
    finest = {}
    for integrator in ("trbdf2", "rkl2"):
        runs = [simulate(trench(0.05, DRYING, initial, integrator, time={**time, "step": step}), exact=False)
                for step in (8000.0, 4000.0, 2000.0)]
        diffs = [float(np.abs(a.temperature.values - b.temperature.values).max()) for a, b in zip(runs, runs[1:])]
        assert np.log2(diffs[0] / diffs[1]) > 1.5, (integrator, diffs)
        finest[integrator] = runs[-1]
    euler = simulate(trench(0.05, DRYING, initial, "euler", time={**time, "step": 25.0}), exact=False)
    scale = float(np.abs(euler.temperature.values - 15.0).max())
    for ds in finest.values():
        assert float(np.abs(ds.temperature.values - euler.temperature.values).max()) < 1e-4 * scale
        assert float(np.abs(ds.moisture.values - euler.moisture.values).max()) < 1e-3 * float(
            np.abs(euler.moisture.values - 0.2).max())
    assert float(euler.moisture.min()) < 0.2  # it dried


def test_the_nonlinear_rate_is_the_general_definition_across_interfaces(monkeypatch):
    """Layered ground of two materials given as numbers, through the nonlinear loops: their
    rate is the term-by-term definition (``interface.weighted_matrices``) to round-off, the
    same pair means across the interface (harmonic for k and D_w, the series rule for D_T)."""
    from soilsph.engine.interface import weighted_matrices

    soil = {"conductivity": 1.0, "heat_capacity": 2e6, "moisture_diffusivity": 1.5e-6,
            "thermal_moisture_diffusivity": 1e-8}
    clay = {"conductivity": 0.6, "heat_capacity": 2.6e6, "moisture_diffusivity": 4e-7,
            "thermal_moisture_diffusivity": 3e-9}
    sc = trench(0.05, soil, {"temperature": 15.0, "moisture": 0.2}, materials={"clay": clay},
                regions=[{"material": "clay", "layer": {"top": 0.5}}])
    monkeypatch.setattr(Material, "is_linear", property(lambda self: False))
    engine = Engine.build(sc)
    ph = engine.physics
    assert not ph.is_linear
    heat, moisture, coupling = weighted_matrices(engine.operator, engine.particles, sc.properties(engine.particles))
    theta, w = _state(ph, seed=3)
    out_t, out_w = np.empty(ph.size), np.empty(ph.size)
    ph.rate(theta, w, out_t, out_w)
    want_t, want_w = heat @ theta + ph.source, moisture @ w + coupling @ theta
    assert np.max(np.abs(out_t - want_t)) < 1e-12 * np.max(np.abs(want_t))
    assert np.max(np.abs(out_w - want_w)) < 1e-12 * np.max(np.abs(want_w))


def test_a_bad_law_beside_a_source_given_by_power_is_named_as_the_law():
    """A power converts by the heat capacity at the source; where the material is not yet
    valid (here its conductivity table), the material's own field is named, not the power."""
    d = uniform_dict("buried")
    d["material"] = {**DRYING, "conductivity": {"water_content": [0.0, 0.1, 0.2], "value": [1.0, 2.0]}}
    d["initial"] = {"temperature": 15.0, "moisture": 0.2}
    d["time"] = {"integrator": "steady"}
    for s in d["sources"]:
        s.pop("strength")
        s["power"] = 30.0
    with pytest.raises(ScenarioError, match=r"^material\.conductivity\.value: one value per water content"):
        parse_scenario(d)


def test_a_two_zone_soil_that_does_not_dry_is_linear_ground():
    """dry = moist: the law is a constant, the run linear ground's to the bit, with its
    exact solution (the linear exact solutions read the law's number)."""
    law = {"conductivity": {"two_zone": {"moist": 1.0, "dry": 1.0, "critical_rise": 15.0, "transition": 10.0}},
           "heat_capacity": 2.0e6}
    number = {"conductivity": 1.0, "heat_capacity": 2.0e6}
    runs = [simulate(trench(0.05, m, {"temperature": 15.0})) for m in (law, number)]
    assert np.array_equal(runs[0].temperature.values, runs[1].temperature.values)
    assert np.array_equal(runs[0].temperature_exact.values, runs[1].temperature_exact.values)
    assert float(runs[0].temperature_error_l2[0]) < 1e-2


# -- a manufactured steady state ---------------------------------------------------------------

#: Smooth laws that vary strongly over the manufactured state's range of water content
#: (0.15 to 0.25): Johansen's coarse conductivity, D_w of van Genuchten's sand (2.6e-7 to
#: 1.4e-6 m^2/s), C = C_dry + C_water w, D_T in proportion to the water above theta_r.
SMOOTH = {"conductivity": {"johansen": {"porosity": 0.43, "quartz": 0.9, "soil": "coarse"}},
          "heat_capacity": {"dry": 1.14e6},
          "moisture_diffusivity": {"van_genuchten": {"soil": "sand"}},
          "thermal_moisture_diffusivity": {"water_content": [0.0, 0.045, 0.43], "value": [0.0, 0.0, 2e-8]}}
BUMP = 0.4  # m, the manufactured fields' support, centred in the trench


def _manufactured(x, y):
    """theta* = 30 b, w* = w0 - 0.1 b, b = (1 - (r/rho)^2)^4 inside r < rho (C^3, zero with
    its derivatives well inside the held edges): values, gradients and Laplacians of b."""
    dx, dy = x, y + 0.5
    s = (dx**2 + dy**2) / BUMP**2
    inside = s < 1
    u = np.where(inside, 1 - s, 0.0)
    b = u**4
    # db/dx = 4 u^3 (-2 dx / rho^2); laplacian b = -16 u^3 / rho^2 + 48 u^2 s / rho^2 ... in 2-D
    g = -8 * u**3 / BUMP**2
    lap = (-16 * u**3 + 48 * u**2 * s) / BUMP**2
    return b, g * dx, g * dy, lap


def test_a_manufactured_steady_state_converges_at_second_order_with_strongly_varying_laws(monkeypatch):
    """A steady state with water flowing (not the Kirchhoff one): theta* and w* chosen, their
    sources q = -div(k grad theta*) and s = -div(D_w grad w* + D_T grad theta*) from the laws'
    formulas and slopes, put into the balances; Newton's steady state against theta* and w*,
    relative L2 over the soil.  Measured at spacings 0.05, 0.025, 0.0125 m: theta 3.0e-2,
    7.4e-3, 1.8e-3 (orders 2.03, 2.01); w 3.4e-2, 8.5e-3, 2.1e-3 (2.01, 2.00)."""
    from soilsph.engine.nonlinear import NonlinearPhysics
    from soilsph.laws import curve_of
    from soilsph.materials import Material

    w0, rise, dry = 0.25, 30.0, 0.1
    laws = {k: curve_of(v, k) for k, v in Material(**SMOOTH)._given().items()}

    def law(key, w):
        c = laws[key]
        return c(w), c.slope(w)

    def sources(x, y):
        b, bx, by, lap = _manufactured(x, y)
        w = w0 - dry * b
        k, dk = law("conductivity", w)
        d_w, dd_w = law("moisture_diffusivity", w)
        d_t, dd_t = law("thermal_moisture_diffusivity", w)
        grad_b2 = bx**2 + by**2
        # grad theta* = rise grad b, grad w* = -dry grad b
        q = -(k * rise * lap + dk * (-dry) * rise * grad_b2)
        s = -(d_w * (-dry) * lap + dd_w * dry**2 * grad_b2 + d_t * rise * lap + dd_t * (-dry) * rise * grad_b2)
        return q, s

    original = NonlinearPhysics.residual

    def residual(self, theta, w, state, out_t, out_w, load=1.0):
        original(self, theta, w, state, out_t, out_w, 0.0)
        if not hasattr(self, "_made"):
            pos = self.particles.position[: self.size]
            self._made = sources(pos[:, 0], pos[:, 1])
        out_t += load * self._made[0]
        out_w += load * self._made[1]

    monkeypatch.setattr(NonlinearPhysics, "residual", residual)
    errors = {"theta": [], "w": []}
    for spacing in (0.05, 0.025, 0.0125):
        ds = simulate(trench(spacing, SMOOTH, {"temperature": 15.0, "moisture": w0}, strength=1e-12), exact=False)
        b = _manufactured(ds.x.values, ds.y.values)[0]
        volume = ds.volume.values
        for name, numeric, exact in (("theta", ds.temperature.values[0] - 15.0, rise * b),
                                     ("w", ds.moisture.values[0] - w0, -dry * b)):
            errors[name].append(float(np.sqrt(np.sum(volume * (numeric - exact) ** 2) / np.sum(volume * exact**2))))
    for name, e in errors.items():
        assert np.all(orders(e) >= 1.5) and e[-1] < 3e-3, (name, errors)


@pytest.mark.parametrize("layered", [False, True])
def test_a_dry_particle_loses_no_water_through_its_wet_neighbours_d_t(layered):
    """A particle whose D_T is 0 (dry), its neighbours wet, a temperature gradient across it:
    its water rate has no thermal part, within one material and across two (the series rule
    would draw water out of it through the wet end's D_T)."""
    changes = {}
    if layered:  # the left half another material with the same laws but a different conductivity
        other = dict(DRYING, conductivity={"water_content": [0.0, 0.35], "value": [0.5, 2.0]})
        changes = {"materials": {"other": other}, "regions": [{"material": "other",
                                                              "rectangle": {"x": [-0.5, 0.0], "depth": [0.0, 1.0]}}]}
    ph = Engine.build(trench(0.05, DRYING, {"temperature": 15.0, "moisture": 0.2}, **changes)).physics
    n = ph.size
    pos = ph.particles.position[:n]
    dry = int(np.argmin(np.abs(pos[:, 0] - 0.025) + np.abs(pos[:, 1] + 0.475)))  # beside x = 0 when layered
    w = np.zeros(n)
    w[dry] = -0.2  # absolute water content 0: D_T = 0 there
    rates = []
    for theta in (np.zeros(n), 40.0 * (pos[:, 0] + 0.5)):  # no gradient, then 40 K/m across it
        f_t, f_w = np.empty(n), np.empty(n)
        ph.rate(theta, w, f_t, f_w)
        rates.append(f_w[dry])
    assert rates[1] == rates[0]


def test_the_linear_counterpart_holds_the_drying_sands_properties_at_its_start():
    """drying_linear.yaml's numbers are drying.yaml's laws at the initial water content, and
    the two files pose the same cylinder otherwise."""
    from conftest import scene_dict

    drying, linear = scene_dict("drying"), scene_dict("drying_linear")
    sand = Material(**drying["material"])
    w0 = drying["initial"]["moisture"]
    for key, value in linear["material"].items():
        assert value == pytest.approx(sand.value_at(key, w0), rel=1e-5), key
    for block in ("initial", "source", "domain", "particles"):
        assert drying[block] == linear[block], block
    assert drying["time"]["outputs"] == linear["time"]["outputs"] and drying["time"]["end"] == linear["time"]["end"]
