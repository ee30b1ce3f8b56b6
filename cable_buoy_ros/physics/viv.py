"""Vortex-shedding screening of the natural frequencies.

The paper's Morison forces leave out the fluctuating lift and drag of
vortex shedding (section 2); this screen says which modes they can excite.
Shedding at ``f_s = St U / D`` drives the cross-flow direction at ``f_s``,
which is out of the equilibrium plane (the binormal), and the in-line
direction at ``2 f_s``, in the plane.  Sources:

* the cable, with the normal velocity ``U_n = V sin(theta)`` averaged over
  the arc length and the cable diameter;
* the buoy, with the current speed and the buoy diameter.

A mode is in the band of an excitation when ``|f_n - f_e| <= band * f_e``.
One mode in the band is ``lock_in`` (an isolated mode takes the energy:
the large-amplitude case, e.g. the buoy's shedding meeting the pendulum or
second mode); several are ``multi_mode`` (the dense high modes of a long
cable: response is expected but shared); none is ``clear``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .equilibrium import Equilibrium, cumulative_integral
from .parameters import AnalysisSettings, SystemParameters

__all__ = [
    "SheddingAssessment",
    "shedding_excitations",
    "screen_vortex_shedding",
    "CLASSIFICATIONS",
]

CLASSIFICATIONS = ("clear", "lock_in", "multi_mode")


@dataclass(frozen=True)
class SheddingAssessment:
    """One source and direction of vortex shedding against one mode family.

    Attributes
    ----------
    source : 'cable' or 'buoy'
    direction : 'cross_flow' (excites out-of-plane modes at f_s) or
        'in_line' (excites in-plane modes at 2 f_s)
    mode_family : 'out_of_plane' or 'in_plane'
    shedding_hz : f_s [Hz]
    excitation_hz : f_s or 2 f_s [Hz]
    flow_speed : the velocity that sheds, U_n or V [m/s]
    band_modes : 1-based numbers of the modes inside the band
    nearest_mode : 1-based number of the mode nearest the excitation
    nearest_hz : its frequency [Hz]
    frequency_ratio : excitation_hz / nearest_hz
    reduced_velocity : flow_speed / (nearest_hz * diameter)
    classification : 'lock_in', 'multi_mode' or 'clear'
    """

    source: str
    direction: str
    mode_family: str
    shedding_hz: float
    excitation_hz: float
    flow_speed: float
    band_modes: tuple[int, ...]
    nearest_mode: int
    nearest_hz: float
    frequency_ratio: float
    reduced_velocity: float
    classification: str


def shedding_excitations(system: SystemParameters, equilibrium: Equilibrium,
                         settings: AnalysisSettings):
    """``(source, diameter, flow_speed, shedding_hz)`` for the cable and the buoy."""
    speed = float(equilibrium.speed)
    angle = equilibrium.angle
    normal_speed = speed * float(cumulative_integral(
        np.sin(angle), equilibrium.arc_length, np.cos(angle) * equilibrium.curvature)[-1]) \
        / equilibrium.arc_length[-1]
    return (
        ("cable", system.cable.diameter, normal_speed,
         settings.strouhal_cable * normal_speed / system.cable.diameter),
        ("buoy", system.buoy.diameter, speed,
         settings.strouhal_buoy * speed / system.buoy.diameter),
    )


def screen_vortex_shedding(system: SystemParameters, equilibrium: Equilibrium,
                           in_plane_hz, out_of_plane_hz,
                           settings: AnalysisSettings) -> tuple[SheddingAssessment, ...]:
    """Screen every source and direction against all given modes.

    ``in_plane_hz`` and ``out_of_plane_hz`` must hold every mode from the
    first up to at least ``(1 + band)`` times the highest excitation
    (``analysis.required_frequency`` gives that limit), so mode numbers are
    positions in these arrays.
    """
    results = []
    for source, diameter, flow_speed, shedding_hz in shedding_excitations(
            system, equilibrium, settings):
        for direction, family, frequencies, multiple in (
                ("cross_flow", "out_of_plane", np.asarray(out_of_plane_hz), 1.0),
                ("in_line", "in_plane", np.asarray(in_plane_hz), 2.0)):
            excitation = multiple * shedding_hz
            band = np.flatnonzero(np.abs(frequencies - excitation) <= settings.band * excitation)
            nearest = int(np.argmin(np.abs(frequencies - excitation)))
            nearest_hz = float(frequencies[nearest])
            if excitation == 0.0:
                band = band[:0]
            classification = CLASSIFICATIONS[min(len(band), 2)]
            results.append(SheddingAssessment(
                source=source, direction=direction, mode_family=family,
                shedding_hz=shedding_hz, excitation_hz=excitation, flow_speed=flow_speed,
                band_modes=tuple(int(i) + 1 for i in band), nearest_mode=nearest + 1,
                nearest_hz=nearest_hz, frequency_ratio=excitation / nearest_hz,
                reduced_velocity=flow_speed / (nearest_hz * diameter),
                classification=classification))
    return tuple(results)
