"""Neutrally buoyant and buoyant cables, and a massless buoy: computed, not crashed.

Dyneema and polypropylene ropes (970 and 910 kg/m^3) float: eqs (15)-(16) hold for any
sign of the wet weight m_e g, the tension then grows towards the anchor.  What a floating
buoy can hold is any such cable; a buoy that does not float (B - W <= 0) holds none.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from cable_buoy_ros.physics import (AnalysisSettings, InfeasibleSystemError, analyze,
                                    solve_equilibrium, system_from_mapping)
from conftest import table1
from fe_reference import EquilibriumReference

WATER = 1025.0


@pytest.mark.parametrize("model", ["taut", "variable_tension"])
@pytest.mark.parametrize("speed", [0.0, 0.5, 1.0, 2.0])
def test_a_neutrally_buoyant_cable_is_the_limit_of_slightly_heavy_and_light_ones(model, speed):
    system, settings = table1(**{"cable.density": WATER, "modes.model": model})
    neutral = analyze(system, speed, 0.0, settings)
    for delta in (1e-7, -1e-7):
        near = analyze(table1(**{"cable.density": WATER + delta})[0], speed, 0.0, settings)
        for a, b in ((neutral.in_plane_hz, near.in_plane_hz),
                     (neutral.out_of_plane_hz, near.out_of_plane_hz),
                     (neutral.equilibrium.tension, near.equilibrium.tension),
                     (neutral.equilibrium.angle, near.equilibrium.angle)):
            np.testing.assert_allclose(a, b, rtol=1e-9)
    assert system.weight_ratio == math.inf and system.cable_weight_fraction == 0.0
    # no wet weight: the tension is the same all along the cable (eq 15, dP/dS = 0)
    np.testing.assert_allclose(neutral.equilibrium.tension,
                               neutral.equilibrium.tension_at_buoy, rtol=1e-12)


@pytest.mark.parametrize("density", [970.0, 910.0])
def test_a_buoyant_rope_pulls_harder_at_the_anchor(density):
    system, settings = table1(**{"cable.density": density})
    wet_weight = system.cable_wet_weight_per_length * system.cable.length
    assert wet_weight < 0 and system.weight_ratio < 0
    assert system.cable_weight_fraction == pytest.approx(wet_weight / system.net_buoyancy)
    still = solve_equilibrium(system, 0.0)
    # vertical cable: P(0) = (B - W) - m_e g L exactly (the rope's own lift adds to the buoy's)
    assert still.tension_at_anchor == pytest.approx(system.net_buoyancy - wet_weight,
                                                    rel=1e-12)
    analysis = analyze(system, 1.0, 0.0, settings)
    eq = analysis.equilibrium
    assert eq.tension_at_anchor > eq.tension_at_buoy
    # the whole profile is the independent DOP853 integration's (buoy to anchor)
    reference = EquilibriumReference(system, 1.0)
    np.testing.assert_allclose(eq.tension, reference.tension(eq.arc_length), rtol=1e-7)
    np.testing.assert_allclose(eq.angle, reference.angle(eq.arc_length), rtol=0, atol=1e-6)
    assert np.all(np.isfinite(analysis.in_plane_hz)) and analysis.closed_form.valid


def test_a_buoy_that_does_not_float_holds_no_rope():
    system, _ = table1()
    sinking_volume = 0.9 * system.buoy.mass / WATER
    with pytest.raises(InfeasibleSystemError, match="does not float"):
        system_from_mapping({"cable.density": 970.0, "buoy.volume": sinking_volume},
                            system).check_feasible()


@pytest.mark.parametrize("speed", [0.0, 1.0, 2.0])
def test_a_massless_buoy_is_the_limit_of_a_light_one(speed):
    """M' = 0: the buoy cannot resist the cable's axial motion, the stretching coupling
    vanishes and the in-plane modes are the string's (variable_tension), as in the taut
    model (eq 30 with z1 = 0)."""
    changes = {"buoy.mass": 0.0, "buoy.added_mass_coefficient": 0.0}
    settings = AnalysisSettings(model="variable_tension")
    massless = analyze(table1(**changes)[0], speed, 0.0, settings)
    np.testing.assert_array_equal(massless.in_plane_hz, massless.out_of_plane_hz)
    light = analyze(table1(**{**changes, "buoy.mass": 1e-6})[0], speed, 0.0, settings)
    np.testing.assert_allclose(light.in_plane_hz, massless.in_plane_hz, rtol=1e-5)
    taut = analyze(table1(**changes)[0], speed, 0.0, AnalysisSettings(model="taut"))
    np.testing.assert_allclose(taut.in_plane_hz, taut.out_of_plane_hz, rtol=1e-9)
