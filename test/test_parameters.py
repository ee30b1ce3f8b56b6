"""Model inputs: validation messages and derived quantities against hand calculation."""

import math

import pytest

from cable_buoy_ros.physics import (PARAMETER_SPECS, AnalysisSettings, BuoyParameters,
                                    CableParameters, InfeasibleSystemError, ParameterError,
                                    SystemParameters, settings_from_mapping,
                                    system_from_mapping, to_mapping)


def test_table1_derived_quantities_by_hand():
    system = SystemParameters()
    area = math.pi * 0.0155**2 / 4                       # 1.8869e-4 m^2
    assert system.cable_area == pytest.approx(area, rel=1e-15)
    assert system.cable_mass_per_length == pytest.approx(4104.52 * area)
    assert system.cable_virtual_mass_per_length == pytest.approx((4104.52 + 1025.0) * area)
    assert system.cable_wet_weight_per_length == pytest.approx(3079.52 * area * 9.81)
    # Table 1 with R_w = 5: B - W = 5 m_e g L = 1140.08 N for the 40 m cable
    assert system.net_buoyancy == pytest.approx(5 * 3079.52 * area * 9.81 * 40, rel=1e-12)
    assert system.weight_ratio == pytest.approx(5.0, abs=1e-9)
    volume = system.buoy_displaced_volume
    assert system.buoy_virtual_mass == pytest.approx(50.0 + 0.5 * 1025.0 * volume)
    assert system.mass_ratio == pytest.approx(
        (50.0 + 0.5 * 1025.0 * volume) / ((4104.52 + 1025.0) * area * 40.0))
    # buoy drag at 1 m/s: 0.5 rho C_DB (pi d^2/4) V^2
    assert system.buoy_drag(1.0) == pytest.approx(0.5 * 1025 * 0.4 * math.pi * 0.09, rel=1e-14)


def test_zero_volume_means_sphere_of_the_diameter():
    system = SystemParameters(buoy=BuoyParameters(volume=0.0, mass=10.0))
    assert system.buoy_displaced_volume == pytest.approx(math.pi / 6 * 0.6**3)


@pytest.mark.parametrize("field, value, words", [
    ("length", -1.0, ["cable.length", "-1.0", ">= 0.1"]),
    ("length", float("nan"), ["cable.length", "not finite"]),
    ("diameter", "thick", ["cable.diameter", "str", "number"]),
    ("density", True, ["cable.density", "bool"]),
    ("axial_stiffness", float("inf"), ["cable.axial_stiffness", "not finite"]),
])
def test_cable_errors_name_field_value_and_range(field, value, words):
    with pytest.raises(ParameterError) as error:
        CableParameters(**{field: value})
    message = str(error.value)
    assert "\n" not in message
    for word in words:
        assert word in message


def test_ints_accepted_where_floats_are_meant():
    system = system_from_mapping({"buoy.mass": 80, "cable.length": 40})
    assert isinstance(system.buoy.mass, float) and system.buoy.mass == 80.0


def test_unknown_and_out_of_range_names_are_rejected():
    with pytest.raises(ParameterError, match="unknown parameter.*buoy.mas"):
        system_from_mapping({"buoy.mas": 80.0})
    with pytest.raises(ParameterError, match="water.density"):
        system_from_mapping({"water.density": 0.0})
    with pytest.raises(ParameterError, match="modes.model"):
        settings_from_mapping({"modes.model": "stiff"})
    with pytest.raises(ParameterError, match="modes.count.*integer"):
        settings_from_mapping({"modes.count": 2.5})


@pytest.mark.parametrize("value", [10**400, -10**400, 10**5000], ids=["1e400", "-1e400", "1e5000"])
def test_integers_beyond_every_float_are_out_of_range(value):
    """float() overflows on them (an OverflowError once escaped), and one of 5000 digits
    has no repr (Python refuses the conversion): the message gives its size."""
    for name in ("cable.length", "modes.count"):
        with pytest.raises(ParameterError, match=rf"{name} = an integer of about \d+ digits "
                                                 "is out of range"):
            PARAMETER_SPECS[name].validate(value)
    with pytest.raises(ParameterError, match="buoy.mass"):
        BuoyParameters(mass=value)


def test_mapping_round_trip_and_specs_cover_every_field():
    system = system_from_mapping({"buoy.mass": 70.0, "gravity": 9.8})
    settings = AnalysisSettings(mode_count=3, model="variable_tension")
    mapping = to_mapping(system, settings)
    assert set(mapping) == set(PARAMETER_SPECS)
    assert system_from_mapping(mapping) == system
    assert settings_from_mapping(mapping) == settings
    for spec in PARAMETER_SPECS.values():
        assert spec.description and spec.validate(spec.default) == spec.default


def test_infeasible_system_is_a_clear_error():
    heavy = SystemParameters(buoy=BuoyParameters(mass=200.0))   # B - W < m_e g L
    assert heavy.weight_ratio < 1
    with pytest.raises(InfeasibleSystemError, match="cannot stay taut"):
        heavy.check_feasible()
