"""One complete update of the monitor: equilibrium, frequencies and shedding screen.

:func:`analyze` is the single computation behind the ROS node, the bag
replay and the CLI.  Frames follow REP 103: the current is given east and
north in m/s and positions and forces come back in the anchor's ENU frame.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .equilibrium import (ClosedFormComparison, Equilibrium, compare_closed_form,
                          solve_equilibrium, MAX_CURRENT_SPEED)
from .modes import (ModalParameters, in_plane_eigenvalues, modal_parameters,
                    out_of_plane_eigenvalues)
from .parameters import AnalysisSettings, ParameterError, SystemParameters
from .variable_tension import variable_tension_eigenvalues
from .viv import (SheddingAssessment, required_frequency, screen_vortex_shedding,
                  shedding_excitations)

__all__ = ["Analysis", "Sweep", "analyze", "check_current", "sweep_currents"]


@dataclass(frozen=True)
class Analysis:
    """Everything the monitor publishes for one current and parameter set."""

    system: SystemParameters
    settings: AnalysisSettings
    current_east: float
    current_north: float
    equilibrium: Equilibrium
    closed_form: ClosedFormComparison
    modal: ModalParameters
    in_plane_hz: np.ndarray
    out_of_plane_hz: np.ndarray
    shedding: tuple[SheddingAssessment, ...]

    @property
    def speed(self) -> float:
        """Current speed [m/s]."""
        return math.hypot(self.current_east, self.current_north)

    @property
    def heading(self) -> float:
        """Direction the current flows to, ENU, counter-clockwise from east [rad]."""
        return math.atan2(self.current_north, self.current_east)

    @property
    def weight_ratio(self) -> float:
        """R_w, eq (21)."""
        return self.system.weight_ratio

    @property
    def shape_enu(self) -> np.ndarray:
        """Cable points (N x 3, anchor first) in the anchor's ENU frame [m]."""
        east, north = math.cos(self.heading), math.sin(self.heading)
        horizontal = self.equilibrium.horizontal
        return np.column_stack([horizontal * east, horizontal * north, self.equilibrium.vertical])

    @property
    def buoy_position_enu(self) -> np.ndarray:
        """Buoy position relative to the anchor, ENU [m]."""
        return self.shape_enu[-1]

    @property
    def anchor_load_enu(self) -> np.ndarray:
        """Force the cable exerts on the anchor, ENU [N]: P(0) along the tangent."""
        tension = float(self.equilibrium.tension_at_anchor)
        angle = float(self.equilibrium.angle_at_anchor)
        horizontal = tension * math.cos(angle)
        return np.array([horizontal * math.cos(self.heading),
                         horizontal * math.sin(self.heading), tension * math.sin(angle)])

    @property
    def lock_in(self) -> tuple[SheddingAssessment, ...]:
        """The shedding sources and directions classified lock_in."""
        return tuple(item for item in self.shedding if item.classification == "lock_in")

    def to_dict(self) -> dict:
        """JSON-ready summary (the CLI's ``--json`` output)."""
        equilibrium = self.equilibrium
        return {
            "model": self.settings.model,
            "current": [self.current_east, self.current_north],
            "equilibrium": {
                "tension_buoy": float(equilibrium.tension_at_buoy),
                "tension_anchor": float(equilibrium.tension_at_anchor),
                "angle_buoy_deg": math.degrees(equilibrium.angle_at_buoy),
                "angle_anchor_deg": math.degrees(equilibrium.angle_at_anchor),
                "buoy_position": self.buoy_position_enu.tolist(),
                "anchor_load": self.anchor_load_enu.tolist(),
                "weight_ratio": self.weight_ratio,
                "closed_form_angle_deviation": self.closed_form.angle_deviation,
                "closed_form_tension_deviation": self.closed_form.tension_deviation,
                "closed_form_valid": self.closed_form.valid,
            },
            "in_plane_hz": self.in_plane_hz.tolist(),
            "out_of_plane_hz": self.out_of_plane_hz.tolist(),
            "nondimensional": {
                "lambda_over_pi": float(self.modal.lambda_over_pi),
                "z1": float(self.modal.mass_ratio),
                "eps": float(self.modal.strain),
            },
            "viv": [{
                "source": item.source,
                "direction": item.direction,
                "mode_family": item.mode_family,
                "shedding_hz": item.shedding_hz,
                "excitation_hz": item.excitation_hz,
                "band_modes": list(item.band_modes),
                "nearest_mode": item.nearest_mode,
                "nearest_hz": item.nearest_hz,
                "frequency_ratio": item.frequency_ratio,
                "reduced_velocity": item.reduced_velocity,
                "classification": item.classification,
            } for item in self.shedding],
        }


def check_current(current_east, current_north) -> float:
    """Speed of a current (ENU, m/s), or ParameterError if not finite or above 10 m/s."""
    for name, value in (("current east", current_east), ("current north", current_north)):
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ParameterError(f"{name} component {value!r} is not a number")
        if not math.isfinite(value):
            raise ParameterError(f"{name} component {value!r} is not finite")
    speed = math.hypot(current_east, current_north)
    if speed > MAX_CURRENT_SPEED:
        raise ParameterError(
            f"current speed {speed:.6g} m/s is out of range: must be <= {MAX_CURRENT_SPEED:g} m/s")
    return speed


def analyze(system: SystemParameters, current_east: float, current_north: float = 0.0,
            settings: AnalysisSettings = AnalysisSettings()) -> Analysis:
    """Equilibrium, natural frequencies and shedding screen for one current.

    Parameters
    ----------
    system : SystemParameters
    current_east, current_north : float
        Horizontal water velocity, ENU [m/s]; its vertical plane is the
        equilibrium plane.  Zero is allowed (a vertical cable).
    settings : AnalysisSettings
        Mode count, frequency model ('taut' or 'variable_tension') and
        shedding parameters.

    Raises
    ------
    ParameterError
        A current component that is not finite, or a speed above 10 m/s.
    InfeasibleSystemError
        No taut equilibrium: B - W <= m_e g L, or the current lays the cable
        on the seabed.
    """
    speed = check_current(current_east, current_north)
    equilibrium = solve_equilibrium(system, speed)
    modal = modal_parameters(system, equilibrium)
    sources = shedding_excitations(system, equilibrium, settings)
    limit_eta = required_frequency(sources, settings.band) / modal.frequency_scale
    if settings.model == "taut":
        count = max(settings.mode_count, int(limit_eta / math.pi) + 3)
        out_of_plane = out_of_plane_eigenvalues(modal.mass_ratio, count=count)
        in_plane = in_plane_eigenvalues(modal.lambda_squared, modal.mass_ratio, modal.strain,
                                        count=count, out_of_plane=out_of_plane)
    else:
        # Lower tension along the cable packs more modes below the limit than at the buoy.
        packing = math.sqrt(equilibrium.tension_at_buoy / equilibrium.tension_at_anchor)
        count = max(settings.mode_count, int(limit_eta * packing / math.pi) + 3)
        in_plane, out_of_plane = variable_tension_eigenvalues(system, equilibrium, count)
    in_plane_hz = in_plane * modal.frequency_scale
    out_of_plane_hz = out_of_plane * modal.frequency_scale
    return Analysis(
        system=system, settings=settings,
        current_east=float(current_east), current_north=float(current_north),
        equilibrium=equilibrium, closed_form=compare_closed_form(system, equilibrium),
        modal=modal,
        in_plane_hz=in_plane_hz[:settings.mode_count],
        out_of_plane_hz=out_of_plane_hz[:settings.mode_count],
        shedding=screen_vortex_shedding(sources, in_plane_hz, out_of_plane_hz, settings.band))


@dataclass(frozen=True)
class Sweep:
    """Taut-model results over many current speeds (arrays over the speeds)."""

    speeds: np.ndarray
    equilibrium: Equilibrium
    closed_form: ClosedFormComparison
    modal: ModalParameters
    in_plane_hz: np.ndarray
    out_of_plane_hz: np.ndarray


def sweep_currents(system: SystemParameters, speeds, mode_count: int = 10) -> Sweep:
    """Vectorised equilibrium and taut frequencies for an array of current speeds.

    One RK4 integration and one root solve for all speeds at once; the
    lowest ``mode_count`` frequencies of each family (no shedding screen).
    """
    speeds = np.asarray(speeds, dtype=float)
    equilibrium = solve_equilibrium(system, speeds)
    modal = modal_parameters(system, equilibrium)
    out_of_plane = out_of_plane_eigenvalues(modal.mass_ratio, count=mode_count)
    in_plane = in_plane_eigenvalues(modal.lambda_squared, modal.mass_ratio, modal.strain,
                                    count=mode_count, out_of_plane=out_of_plane)
    scale = np.asarray(modal.frequency_scale)[..., None]
    return Sweep(speeds, equilibrium, compare_closed_form(system, equilibrium), modal,
                 in_plane * scale, out_of_plane * scale)
