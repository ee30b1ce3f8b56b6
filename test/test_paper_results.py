"""Statements of the paper's section 5 about Fig. 9, checked against the model.

These are the paper's own numbers, not the code's: the equilibrium
curvature peaks near V = 3.75 m/s for d = 0.6 m and R_w = 5, where the
second in-plane frequency is lowest; the odd in-plane modes from the third
on barely move with the current for moderate buoy mass; and a heavy buoy
drives the first two in-plane and the first out-of-plane frequencies to
zero in a current (section 6).
"""

import math

import numpy as np
import pytest

from cable_buoy_ros.physics import (SystemParameters, in_plane_eigenvalues,
                                    out_of_plane_eigenvalues, sweep_currents)

SPEEDS = np.linspace(0.05, 6.0, 1191)          # 5 mm/s spacing


@pytest.fixture(scope="module")
def sweep():
    return sweep_currents(SystemParameters(), SPEEDS, mode_count=1)


def test_curvature_is_largest_near_3_75_m_per_s(sweep):
    peak = SPEEDS[np.argmax(sweep.equilibrium.curvature_at_buoy)]
    assert peak == pytest.approx(3.75, abs=0.05)


@pytest.mark.parametrize("mass_ratio", [0.1, 1.0, 10.0, 20.0, 50.0, 100.0])
def test_second_in_plane_frequency_is_lowest_where_curvature_peaks(sweep, mass_ratio):
    roots = in_plane_eigenvalues(sweep.modal.lambda_squared, mass_ratio, sweep.modal.strain,
                                 count=2)
    assert SPEEDS[np.argmin(roots[:, 1])] == pytest.approx(
        SPEEDS[np.argmax(sweep.equilibrium.curvature_at_buoy)], abs=0.01)


@pytest.mark.parametrize("mass_ratio", [0.1, 1.0, 10.0])
def test_odd_modes_from_the_third_are_nearly_independent_of_the_current(mass_ratio):
    speeds = np.linspace(0.0, 4.0, 81)
    modal = sweep_currents(SystemParameters(), speeds, mode_count=1).modal
    roots = in_plane_eigenvalues(modal.lambda_squared, mass_ratio, modal.strain, count=5)
    spread = (roots.max(axis=0) - roots.min(axis=0)) / roots.mean(axis=0)
    assert spread[2] < 2e-3 and spread[4] < 2e-3      # third and fifth: "nearly independent"
    assert spread[1] > 10 * spread[2]                  # the second "significantly depends"


def test_heavy_buoy_sends_the_lowest_frequencies_to_zero_in_a_current(sweep):
    at_one = np.argmin(np.abs(SPEEDS - 1.0))
    lambda_squared = sweep.modal.lambda_squared[at_one]
    strain = sweep.modal.strain[at_one]
    mass_ratios = np.array([1.0, 10.0, 100.0, 1e3, 1e4])
    in_plane = in_plane_eigenvalues(lambda_squared, mass_ratios, strain, count=3) / math.pi
    out_of_plane = out_of_plane_eigenvalues(mass_ratios, count=2) / math.pi
    for lowest in (in_plane[:, 0], in_plane[:, 1], out_of_plane[:, 0]):
        assert np.all(np.diff(lowest) < 0) and lowest[-1] < 0.05
    assert in_plane[-1, 2] > 0.5 and out_of_plane[-1, 1] > 0.9   # the next ones stay finite
