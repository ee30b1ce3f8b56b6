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
from typing import NamedTuple

import numpy as np

from .equilibrium import Equilibrium, cumulative_integral
from .parameters import AnalysisSettings, SystemParameters

__all__ = [
    "SheddingAssessment",
    "SheddingSource",
    "shedding_excitations",
    "required_frequency",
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


class SheddingSource(NamedTuple):
    """A body that sheds vortices: its diameter, the velocity that sheds and f_s."""

    source: str
    diameter: float
    flow_speed: float
    shedding_hz: float


def shedding_excitations(system: SystemParameters, equilibrium: Equilibrium,
                         settings: AnalysisSettings) -> tuple[SheddingSource, SheddingSource]:
    """The cable's and the buoy's shedding at one equilibrium."""
    speed = float(equilibrium.speed)
    angle = equilibrium.angle
    normal_speed = speed * float(cumulative_integral(
        np.sin(angle), equilibrium.arc_length, np.cos(angle) * equilibrium.curvature)[-1]) \
        / equilibrium.arc_length[-1]
    return (
        SheddingSource("cable", system.cable.diameter, normal_speed,
                       settings.strouhal_cable * normal_speed / system.cable.diameter),
        SheddingSource("buoy", system.buoy.diameter, speed,
                       settings.strouhal_buoy * speed / system.buoy.diameter),
    )


def required_frequency(sources, band: float) -> float:
    """Highest frequency the screen needs: (1 + band) x the highest (in-line) excitation [Hz]."""
    return (1.0 + band) * 2.0 * max(item.shedding_hz for item in sources)


def screen_vortex_shedding(sources, in_plane_hz, out_of_plane_hz,
                           band: float) -> tuple[SheddingAssessment, ...]:
    """Screen every source of ``shedding_excitations`` and direction against all given modes.

    ``in_plane_hz`` and ``out_of_plane_hz`` must hold every mode from the
    first up to at least :func:`required_frequency`, so mode numbers are
    positions in these arrays.
    """
    results = []
    for source, diameter, flow_speed, shedding_hz in sources:
        for direction, family, frequencies, multiple in (
                ("cross_flow", "out_of_plane", np.asarray(out_of_plane_hz), 1.0),
                ("in_line", "in_plane", np.asarray(in_plane_hz), 2.0)):
            excitation = multiple * shedding_hz
            distance = np.abs(frequencies - excitation)
            in_band = np.flatnonzero(distance <= band * excitation) if excitation > 0.0 \
                else np.empty(0, int)
            nearest = int(np.argmin(distance))
            nearest_hz = float(frequencies[nearest])
            classification = CLASSIFICATIONS[min(len(in_band), 2)]
            results.append(SheddingAssessment(
                source=source, direction=direction, mode_family=family,
                shedding_hz=shedding_hz, excitation_hz=excitation, flow_speed=flow_speed,
                band_modes=tuple(int(i) + 1 for i in in_band), nearest_mode=nearest + 1,
                nearest_hz=nearest_hz, frequency_ratio=excitation / nearest_hz,
                reduced_velocity=flow_speed / (nearest_hz * diameter),
                classification=classification))
    return tuple(results)
