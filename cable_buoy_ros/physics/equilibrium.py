"""Static equilibrium of the cable–buoy system in a uniform current (section 3).

The equilibrium plane is the vertical plane of the current; ``x`` runs
downstream from the anchor, ``z`` up.  ``S`` is the unstretched arc length
from the anchor (0) to the buoy (L) and ``theta`` the inclination of the
tangent from the horizontal.  Tangential drag is neglected as in the paper
(``C_DT`` is 1–3 % of ``C_DN``).

Every function accepts a scalar speed or an array of speeds (a vectorised
sweep); arrays of the solution then carry the speeds on their leading axes
and the arc length on the last one.
"""

from __future__ import annotations

import math
import operator
from dataclasses import dataclass

import numpy as np

from .parameters import (MAX_STRAIN, InfeasibleSystemError, ParameterError, SystemParameters,
                         check_strain)

__all__ = [
    "MAX_CURRENT_SPEED",
    "Equilibrium",
    "ClosedFormComparison",
    "solve_equilibrium",
    "closed_form_equilibrium",
    "compare_closed_form",
    "closed_form_deviations",
    "closed_form_comparison",
    "CLOSED_FORM_ANGLE_TOLERANCE",
    "CLOSED_FORM_TENSION_TOLERANCE",
]

MAX_CURRENT_SPEED = 10.0
"""Largest current speed accepted [m/s]; faster is a sensor fault, not an ocean."""

DEFAULT_STEPS = 32
"""RK4 steps from buoy to anchor: relative error below 1e-6 against DOP853 at rtol 1e-13
for Table 1 up to 6 m/s (1e-8 at 1 m/s), far inside the uncertainty of any drag coefficient."""

MAX_STEP_TURN = 0.1
"""Largest turn of the cable [rad] one RK4 step may take (bounded at the buoy): an interval
of the grid where it could turn more is integrated in as many substeps as keep it within."""

MAX_SUBSTEPS = 2048
"""Most RK4 steps per interval of the grid (the tests' buoyant cables take up to 1250).
The bound on the turn can be far above the turn itself: a buoyant cable under a buoy of
almost no net buoyancy stands straight up in slack water, where the bound asked 2.3
million steps an interval (minutes).  Where the cap holds the steps, the equilibrium is
accepted only if no interval turns the cable by more than MAX_STEP_TURN: then no step
does, as the uncapped rule ensures."""

MAX_INTERVAL_TURN = 0.6
"""Largest bend of the cable [rad] over one interval of the grid, as its turn between two
nodes and as the curvature at a node times the interval.  The shape between nodes, and the
tension and angle the variable_tension and full models take between them, are interpolated
from the nodes' angles and curvatures; where the cable bends more sharply than that (a buoy
whose tension is small against the load on the cable: the bend is confined to a fraction
of the interval next to it), they are wrong however well the nodes themselves are
integrated.  Measured against 512 intervals (test_physics_equilibrium): the lowest
frequencies of both models within 3e-4 up to 0.6 rad on every case tried but one (a cable
of 1 kg/m^3 and 1.5 m, 3e-3 at 0.25 rad), 1e-3 to 0.9 beyond, and buoy positions off by up
to 14 % of the cable's length."""


@dataclass(frozen=True)
class Equilibrium:
    """Equilibrium tension, angle, curvature and shape along the cable.

    Arrays run over arc length, anchor (index 0) to buoy (index -1).
    ``horizontal`` and ``vertical`` include the elastic stretch P/EA.
    """

    speed: float | np.ndarray
    arc_length: np.ndarray
    tension: np.ndarray
    angle: np.ndarray
    curvature: np.ndarray
    horizontal: np.ndarray
    vertical: np.ndarray
    buoy_drag: float | np.ndarray

    @property
    def tension_at_buoy(self):
        """P^L [N]."""
        return self.tension[..., -1]

    @property
    def tension_at_anchor(self):
        """P(0) [N]."""
        return self.tension[..., 0]

    @property
    def angle_at_buoy(self):
        """theta^L [rad]."""
        return self.angle[..., -1]

    @property
    def angle_at_anchor(self):
        """theta(0) [rad]."""
        return self.angle[..., 0]

    @property
    def curvature_at_buoy(self):
        """K^L [1/m]."""
        return self.curvature[..., -1]

    @property
    def buoy_offset(self):
        """(downstream, up) position of the buoy relative to the anchor [m]."""
        return self.horizontal[..., -1], self.vertical[..., -1]


@dataclass(frozen=True)
class ClosedFormComparison:
    """Deviation of the closed form (eqs 17–20) from the numerical solution.

    Deviations are the largest relative differences along the cable of the
    angle and of the tension.  ``valid`` requires the cable's wet weight to be a
    small share of the net buoyancy, ``|m_e g L / (B - W)| < 1/2`` (eq 21's
    R_w > 2 for a heavy cable), and both deviations within the tolerances
    (default: the paper's stated accuracy, 2 % angle and 0.4 % tension).
    """

    angle_deviation: float
    tension_deviation: float
    weight_ratio: float
    valid: bool


def _check_speed(speed) -> np.ndarray:
    speed_array = np.asarray(speed, dtype=float)
    if not np.all(np.isfinite(speed_array)):
        raise ParameterError(f"current speed {speed!r} is not finite")
    if np.any(speed_array < 0.0) or np.any(speed_array > MAX_CURRENT_SPEED):
        raise ParameterError(
            f"current speed {speed!r} m/s is out of range: must be >= 0 and <= "
            f"{MAX_CURRENT_SPEED:g} m/s")
    return speed_array


def _buoy_end(system: SystemParameters, speed):
    """Tension and angle at S = L from the buoy's force balance, P^L and theta^L."""
    drag = system.buoy_drag(speed)
    net_buoyancy = system.net_buoyancy
    return np.hypot(net_buoyancy, drag), np.arctan2(net_buoyancy, drag), drag


def solve_equilibrium(system: SystemParameters, speed, steps: int = DEFAULT_STEPS) -> Equilibrium:
    """Integrate eqs (15)–(16) from the buoy to the anchor.

    ``dP/dS = m_e g sin(theta)``, ``P dtheta/dS = m_e g cos(theta) + q sin^2(theta)``
    with ``q = rho_f C_D D V|V| / 2`` (eq 16 with ``V_n = -V sin(theta)``),
    started at the buoy where ``P^L = sqrt((B - W)^2 + H^2)`` and
    ``tan(theta^L) = (B - W)/H``; classical RK4 on a uniform grid.

    Parameters
    ----------
    system : SystemParameters
    speed : float or array_like
        Current speed(s) V >= 0 [m/s].
    steps : int
        Number of RK4 steps (arc-length intervals).

    Raises
    ------
    InfeasibleSystemError
        If B - W does not exceed the cable weight in water, if the current
        pulls the cable down to the seabed (theta <= 0 at the anchor), if the
        cable bends by more than :data:`MAX_INTERVAL_TURN` over one interval of
        the grid (a buoy too weak to hold it taut against the current), or if its
        strain exceeds :data:`~cable_buoy_ros.physics.parameters.MAX_STRAIN`.
    ParameterError
        If the speed is not finite or outside [0, 10] m/s.
    """
    system.check_feasible()
    speed_array = _check_speed(speed)
    scalar = speed_array.ndim == 0
    weight = system.cable_wet_weight_per_length
    drag_per_length = system.cable_drag_per_length(speed_array)
    tension_buoy, angle_buoy, buoy_drag = _buoy_end(system, speed_array)
    interval = system.cable.length / steps
    # A cable far more buoyant than the buoy's net buoyancy turns within centimetres of the
    # buoy, where its tension is smallest: |theta'| <= (|m_e g| + q) / P^L.  RK4 steps that
    # turn it by radians diverge, so each interval is integrated in as many substeps as keep
    # that bound within MAX_STEP_TURN (Table 1: one up to 3.4 m/s).  Per speed, so that a
    # sweep gives each speed what it gets alone.
    if scalar:      # through math: 8x faster than numpy on 0-d arrays
        drag_per_length, tension_buoy = float(drag_per_length), float(tension_buoy)
        substeps = min(MAX_SUBSTEPS, max(1, math.ceil((abs(weight) + drag_per_length)
                                                      / tension_buoy
                                                      * (interval / MAX_STEP_TURN))))
        tension_profile, angle_profile = _integrate(
            math.sin, math.cos, weight, drag_per_length, tension_buoy, float(angle_buoy),
            interval, steps, substeps)
    else:
        substeps = np.clip(np.ceil((abs(weight) + drag_per_length) / tension_buoy
                                   * (interval / MAX_STEP_TURN)), 1, MAX_SUBSTEPS).astype(int)
        tension_profile = np.empty(speed_array.shape + (steps + 1,))
        angle_profile = np.empty_like(tension_profile)
        for count in np.unique(substeps):
            chosen = substeps == count
            tension_profile[chosen], angle_profile[chosen] = _integrate(
                np.sin, np.cos, weight, drag_per_length[chosen], tension_buoy[chosen],
                angle_buoy[chosen], interval, steps, int(count))
    if scalar:      # through floats, as the integration: 5 us, not 30 through numpy
        angles = angle_profile.tolist()
        limit = MAX_STEP_TURN if substeps == MAX_SUBSTEPS else MAX_INTERVAL_TURN
        diverged = diverging = not max(map(abs, angles)) <= math.pi       # NaN too
    else:
        limit = np.where(substeps == MAX_SUBSTEPS, MAX_STEP_TURN, MAX_INTERVAL_TURN)
        diverging = ~(np.abs(angle_profile) <= math.pi).all(axis=-1)
        diverged = diverging.any()
    if diverged:           # a capped RK4 (its anchor angle read -5e3 deg: not the seabed)
        _refuse_bend(speed_array, limit, tension_buoy, steps, diverging)
    if np.any(angle_profile[..., 0] <= 0.0) or np.any(tension_profile[..., 0] <= 0.0):
        raise InfeasibleSystemError(
            f"at current speed {speed!r} m/s the cable reaches the seabed "
            f"(anchor angle {np.degrees(np.min(angle_profile[..., 0])):.3g} deg <= 0): "
            "the taut cable-buoy model does not apply")
    arc_length = np.linspace(0.0, system.cable.length, steps + 1)
    stiffness = system.cable.axial_stiffness
    equilibrium = _with_shape(system, speed if scalar else speed_array, arc_length,
                              tension_profile, angle_profile, np.asarray(drag_per_length),
                              buoy_drag)
    if scalar:
        bend = max(max(map(abs, map(operator.sub, angles[1:], angles[:-1]))),
                   max(map(abs, equilibrium.curvature.tolist())) * interval)
        largest = max(tension_profile.tolist())
        bent, strained = not bend <= limit, not largest <= MAX_STRAIN * stiffness
    else:
        bend = np.maximum(np.abs(np.diff(angle_profile, axis=-1)).max(axis=-1),
                          np.abs(equilibrium.curvature).max(axis=-1) * interval)
        largest = tension_profile.max(axis=-1)
        bent = not (bend <= limit).all()
        strained = not (largest <= MAX_STRAIN * stiffness).all()
    if bent:
        _refuse_bend(speed_array, limit, tension_buoy, steps, ~(bend <= limit))
    if strained:
        worst = np.unravel_index(np.argmax(largest), np.shape(largest))
        check_strain(system, float(np.asarray(largest)[worst]),
                     f"at current speed {float(speed_array[worst]):.6g} m/s")
    return equilibrium


def _refuse_bend(speed, limit, tension_buoy, steps, refused):
    """Raise the InfeasibleSystemError of a bend past ``limit``, naming the first speed
    ``refused`` marks."""
    worst = np.unravel_index(np.argmax(refused), np.shape(refused))
    raise InfeasibleSystemError(
        f"at current speed {float(speed[worst]):.6g} m/s the cable bends by more than "
        f"{float(np.asarray(limit)[worst]):g} rad over one interval of the equilibrium's grid "
        f"(L/{steps}): the buoy's tension, {float(np.asarray(tension_buoy)[worst]):.3g} N, is "
        "too small against the load on the cable for the linear models")


def _integrate(sin, cos, weight, drag_per_length, tension, angle, interval, steps, substeps):
    """Tension and angle profiles (anchor first) of eqs (15)-(16) by classical RK4 from the
    buoy: ``steps`` intervals of the grid, each in ``substeps`` steps."""

    def slope(tension, angle):
        sin_angle = sin(angle)
        return (weight * sin_angle,
                (weight * cos(angle) + drag_per_length * sin_angle * sin_angle) / tension)

    step = -interval / substeps
    tensions, angles = [tension], [angle]
    for _ in range(steps):
        for _ in range(substeps):
            k1p, k1a = slope(tension, angle)
            k2p, k2a = slope(tension + 0.5 * step * k1p, angle + 0.5 * step * k1a)
            k3p, k3a = slope(tension + 0.5 * step * k2p, angle + 0.5 * step * k2a)
            k4p, k4a = slope(tension + step * k3p, angle + step * k3a)
            tension = tension + step / 6.0 * (k1p + 2.0 * k2p + 2.0 * k3p + k4p)
            angle = angle + step / 6.0 * (k1a + 2.0 * k2a + 2.0 * k3a + k4a)
        tensions.append(tension)
        angles.append(angle)
    return np.stack(tensions[::-1], axis=-1), np.stack(angles[::-1], axis=-1)


def _with_shape(system, speed, arc_length, tension, angle, drag_per_length, buoy_drag):
    """Complete an Equilibrium with curvature (eq 16) and the stretched shape."""
    sin_angle, cos_angle = np.sin(angle), np.cos(angle)
    drag = np.asarray(drag_per_length)[..., None] if np.ndim(drag_per_length) else drag_per_length
    weight = system.cable_wet_weight_per_length
    curvature = (weight * cos_angle + drag * sin_angle**2) / tension
    stiffness = system.cable.axial_stiffness
    stretch = 1.0 + tension / stiffness
    # d/dS of the integrands from dP/dS = m_e g sin(theta), dtheta/dS = K (eqs 15-16)
    stretch_slope = weight * sin_angle / stiffness
    horizontal = cumulative_integral(stretch * cos_angle, arc_length,
                                     stretch_slope * cos_angle - stretch * sin_angle * curvature)
    vertical = cumulative_integral(stretch * sin_angle, arc_length,
                                   stretch_slope * sin_angle + stretch * cos_angle * curvature)
    return Equilibrium(speed, arc_length, tension, angle, curvature, horizontal, vertical,
                       buoy_drag)


def cumulative_integral(values: np.ndarray, arc_length: np.ndarray,
                        slopes: np.ndarray | None = None) -> np.ndarray:
    """int_0^S values dS' on the grid (last axis), starting at 0.

    The trapezoid rule, with the end correction ``h^2/12 (f'_a - f'_b)`` of
    each interval when the derivatives ``slopes`` are known, which makes it
    fourth-order accurate (Euler-Maclaurin; exact for cubics).
    """
    step = np.diff(arc_length)
    increments = 0.5 * (values[..., 1:] + values[..., :-1]) * step
    if slopes is not None:
        increments = increments + step**2 / 12.0 * (slopes[..., :-1] - slopes[..., 1:])
    return np.concatenate([np.zeros(values.shape[:-1] + (1,)), np.cumsum(increments, -1)], -1)


def _drag_integrals(angle_top, angle_linear, span):
    """Drag integrals of eqs (18)-(20) along the linearised angle, stable as R -> 0.

    With Delta = theta^L - theta_a(S) = R (L - S) they are
    ``(9 C_1 - C_2)/R``, ``(3 S_1 - S_2)/R`` and ``(1/R) int_S^L (3 S_1 - S_2) dS'``,
    written as first and second divided differences times powers of (L - S),
    with Taylor series where Delta is too small for the differences.
    """
    delta = angle_top - angle_linear
    small = np.abs(delta) < 1e-3
    safe = np.where(small, 1.0, delta)
    sin_top, cos_top = np.sin(angle_top), np.cos(angle_top)
    sin3_top, cos3_top = np.sin(3 * angle_top), np.cos(3 * angle_top)
    # x-force integrand sin^3 = (3 sin - sin 3)/4 integrates to -(9 cos - cos 3)/12
    cos_difference = (9 * cos_top - cos3_top) - (9 * np.cos(angle_linear)
                                                 - np.cos(3 * angle_linear))
    cos_series = -(9 * sin_top - 3 * sin3_top) + (9 * cos_top - 9 * cos3_top) * delta / 2
    cos_term = span * np.where(small, cos_series, cos_difference / safe)
    # z-force integrand sin^2 cos integrates to (3 sin - sin 3)/12
    sin_difference = (3 * sin_top - sin3_top) - (3 * np.sin(angle_linear)
                                                 - np.sin(3 * angle_linear))
    sin_series = (3 * cos_top - 3 * cos3_top) - (-3 * sin_top + 9 * sin3_top) * delta / 2
    sin_term = span * np.where(small, sin_series, sin_difference / safe)
    # antiderivative of (3 sin - sin 3) is (-3 cos + cos 3 / 3)
    antiderivative_difference = (-3 * cos_top + cos3_top / 3) - (-3 * np.cos(angle_linear)
                                                                 + np.cos(3 * angle_linear) / 3)
    second_difference = ((3 * sin_top - sin3_top) * delta - antiderivative_difference) / safe**2
    second_series = (3 * cos_top - 3 * cos3_top) / 2 - (-3 * sin_top + 9 * sin3_top) * delta / 6
    tension_term = span**2 * np.where(small, second_series, second_difference)
    return cos_term, sin_term, tension_term


def closed_form_equilibrium(system: SystemParameters, speed, arc_length=None) -> Equilibrium:
    """Approximate closed-form equilibrium, eqs (17)-(20).

    The angle is linearised, eq (17) with l = L, between
    ``theta^L = atan((B - W)/H)`` and
    ``theta^0 = atan(((B - W) - m_e g L) / (H + rho_f C_D D L V^2 / 2))``;
    the tension is eq (20) and the angle follows from eqs (18)-(19).  The
    drag integrals are evaluated as divided differences so that V -> 0
    (R -> 0, a vertical cable) is exact.  Eqs (18)-(20) were re-derived
    from the force balance of the cable above S and dP/dS = m_e g sin(theta);
    the OCR text of all three is correct.
    """
    system.check_feasible()
    speed_array = _check_speed(speed)
    if arc_length is None:
        arc_length = np.linspace(0.0, system.cable.length, DEFAULT_STEPS + 1)
    tension, angle, drag_per_length, buoy_drag = _closed_form_profiles(system, speed_array,
                                                                       arc_length)
    if speed_array.ndim == 0:
        drag_per_length, buoy_drag = float(drag_per_length), float(buoy_drag)
    return _with_shape(system, speed, arc_length, tension, angle, drag_per_length, buoy_drag)


def _closed_form_profiles(system, speed_array, arc_length):
    """Tension and angle of eqs (17)-(20) on ``arc_length``, with the cable and buoy drag."""
    length = system.cable.length
    weight = system.cable_wet_weight_per_length
    net_buoyancy = system.net_buoyancy
    _, angle_buoy, buoy_drag = _buoy_end(system, speed_array)
    drag_per_length = np.asarray(system.cable_drag_per_length(speed_array))
    angle_anchor = np.arctan2(net_buoyancy - weight * length, buoy_drag + drag_per_length * length)
    slope = (angle_buoy - angle_anchor) / length                                   # R
    angle_top, slope, drag, buoy_force = (np.asarray(a)[..., None] for a in
                                          (angle_buoy, slope, drag_per_length, buoy_drag))
    span = length - arc_length
    angle_linear = angle_top - slope * span                                        # eq (17)
    cos_term, sin_term, tension_term = _drag_integrals(angle_top, angle_linear, span)
    # drag = rho_f C_D D V^2 / 2, hence rho_f C_D D V^2 / (24 R) = drag / (12 R)
    horizontal_force = buoy_force - drag / 12.0 * cos_term                        # eq (18)
    vertical_force = net_buoyancy - weight * span - drag / 12.0 * sin_term       # eq (19)
    # eq (20); its square goes negative for a cable buoyant enough in a fast current (m_e g
    # < 0 times the drag term): no closed-form tension there, NaN, and the closed form is
    # not valid
    with np.errstate(invalid="ignore"):
        tension = np.sqrt((net_buoyancy - weight * span)**2 + buoy_force**2
                          + weight * drag / 6.0 * tension_term)
    angle = np.arctan2(vertical_force, horizontal_force)
    return tension, angle, drag_per_length, buoy_drag


CLOSED_FORM_ANGLE_TOLERANCE = 0.02
"""Largest relative angle deviation of a valid closed form (the paper's 2 %)."""

CLOSED_FORM_TENSION_TOLERANCE = 0.004
"""Largest relative tension deviation of a valid closed form (the paper's 0.4 %)."""


def closed_form_deviations(system: SystemParameters, equilibrium: Equilibrium):
    """Signed relative deviations of eqs (17)-(20) from a numerical equilibrium, per grid point.

    ``(angle_cf - angle) / |angle|`` and ``(tension_cf - tension) / tension``: smooth in
    the current speed, unlike their largest magnitudes (what
    :func:`compare_closed_form` reports).
    """
    tension, angle, _, _ = _closed_form_profiles(system, np.asarray(equilibrium.speed, float),
                                                 equilibrium.arc_length)
    return ((angle - equilibrium.angle) / np.abs(equilibrium.angle),
            (tension - equilibrium.tension) / equilibrium.tension)


def closed_form_comparison(system: SystemParameters, deviations, *,
                           angle_tolerance: float = CLOSED_FORM_ANGLE_TOLERANCE,
                           tension_tolerance: float = CLOSED_FORM_TENSION_TOLERANCE
                           ) -> ClosedFormComparison:
    """The verdict of :func:`compare_closed_form` from :func:`closed_form_deviations`.

    ``deviations`` holds the angle and the tension deviations along the second-to-last
    axis, shape ``(..., 2, points)``: for one equilibrium (2-D) both maxima come from one
    pass and the comparison holds floats (the node's fast path).
    """
    weight_ratio = system.weight_ratio
    light_cable = abs(system.cable_weight_fraction) < 0.5
    largest = np.abs(deviations).max(axis=-1)
    if largest.ndim == 1:
        angle_deviation, tension_deviation = largest.tolist()
        valid = (light_cable and angle_deviation <= angle_tolerance
                 and tension_deviation <= tension_tolerance)
    else:
        angle_deviation, tension_deviation = largest[..., 0], largest[..., 1]
        valid = light_cable & (angle_deviation <= angle_tolerance) \
            & (tension_deviation <= tension_tolerance)
    return ClosedFormComparison(angle_deviation, tension_deviation, weight_ratio, valid)


def compare_closed_form(system: SystemParameters, equilibrium: Equilibrium,
                        angle_tolerance: float = CLOSED_FORM_ANGLE_TOLERANCE,
                        tension_tolerance: float = CLOSED_FORM_TENSION_TOLERANCE
                        ) -> ClosedFormComparison:
    """Compare eqs (17)–(20) with a numerical equilibrium on its own grid.

    Returns the largest relative angle and tension deviations; the closed
    form is ``valid`` when the cable's wet weight is a small share of the net
    buoyancy, ``|m_e g L / (B - W)| < 1/2`` (R_w > 2, eq 21, for a heavy cable;
    a buoyant cable of the same share perturbs the straight cable as little),
    and both deviations are within the tolerances (the paper's 2 % and 0.4 %).
    """
    return closed_form_comparison(system, np.stack(closed_form_deviations(system, equilibrium),
                                                   axis=-2), angle_tolerance=angle_tolerance,
                                  tension_tolerance=tension_tolerance)
