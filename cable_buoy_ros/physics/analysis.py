"""One complete update of the monitor: equilibrium, frequencies and shedding screen.

:func:`analyze` is the single computation behind the ROS node, the bag
replay and the CLI; :func:`analyze_batch` gives the same for many currents
at once (the offline replay).  Frames follow REP 103: the current is given
east and north in m/s and positions and forces come back in the anchor's
ENU frame.

The taut model screens vortex shedding without computing every mode up to
the excitation: the out-of-plane roots depend on z_1 alone, the same for
every current, and bound the in-plane ones (interlacing), so only the few
in-plane modes next to each band edge and excitation are solved (see
:func:`.viv.screen_windows`) besides the published ones.

The full model (:mod:`.full`) resolves the lowest :data:`.full.FULL_MODE_COUNT`
modes of each family; the screen and the published lists take those from
it and every mode above from variable_tension (high modes are string modes:
their tension stiffness grows like n^2 while the drag stiffness and the
curvature coupling the full model adds stay bounded, see
``test_physics_full.py`` for the difference at the switch).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property, lru_cache

import numpy as np

from .equilibrium import (ClosedFormComparison, Equilibrium, compare_closed_form,
                          cumulative_integral, solve_equilibrium, MAX_CURRENT_SPEED)
from .full import FAMILIES, FULL_MODE_COUNT, full_modes
from .modes import (InPlaneRoots, ModalParameters, in_plane_eigenvalues, modal_parameters,
                    out_of_plane_eigenvalues)
from .parameters import AnalysisSettings, InfeasibleSystemError, ParameterError, SystemParameters
from .variable_tension import variable_tension_eigenvalues
from .viv import (ModeFrequencies, SheddingAssessment, frozen_instance, required_frequency,
                  screen_vortex_shedding, screen_windows, shedding_excitations)

__all__ = ["Analysis", "Sweep", "analyze", "analyze_batch", "check_current", "sweep_currents"]

BATCH_BLOCK = 512
"""Currents that analyze_batch solves together: enough to spread numpy's cost per call thin,
few enough for the working arrays to stay in cache."""

TABLE_STEP = 64
"""The in-plane solver (out-of-plane roots as brackets) is kept per z_1 for a whole multiple
of this many modes, so that currents screened up to about the same mode share one."""


@dataclass(frozen=True)
class Analysis:
    """Everything the monitor publishes for one current and parameter set.

    ``in_plane_damping_ratio`` and ``out_of_plane_damping_ratio`` are aligned with
    ``in_plane_hz`` and ``out_of_plane_hz``: the modal damping ratio of each published mode
    from the linearised drag of the full model (>= 1: overdamped, the frequency is still
    the undamped one), NaN for the modes it does not resolve (above
    ``full.FULL_MODE_COUNT``, published from variable_tension) and for every mode of the
    taut and variable_tension models, which have no drag.  ``mode_shapes`` holds the full
    model's shapes of the published modes it resolves (in-plane, out-of-plane; rows as
    ``FullModes.shapes``, unit vectors whose sign is a convention), which
    :func:`.full.track_modes` follows from one update to the next; None for the other
    models.  The fast path (:mod:`.speed_table`) gives them up to sign.
    """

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
    in_plane_damping_ratio: np.ndarray
    out_of_plane_damping_ratio: np.ndarray
    mode_shapes: tuple[np.ndarray, np.ndarray] | None = None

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

    # The ENU geometry is computed once per analysis (the node's status and its five
    # outputs all read it) and read-only, since it is shared.
    @cached_property
    def shape_enu(self) -> np.ndarray:
        """Cable points (N x 3, anchor first) in the anchor's ENU frame [m]."""
        east, north = math.cos(self.heading), math.sin(self.heading)
        horizontal = self.equilibrium.horizontal
        shape = np.column_stack([horizontal * east, horizontal * north,
                                 self.equilibrium.vertical])
        shape.flags.writeable = False
        return shape

    @property
    def buoy_position_enu(self) -> np.ndarray:
        """Buoy position relative to the anchor, ENU [m] (with the elastic stretch P/EA)."""
        return self.shape_enu[-1]

    @cached_property
    def buoy_position_inextensible(self) -> np.ndarray:
        """Buoy position relative to the anchor, ENU [m], of the inextensible cable.

        The same angle theta(S) integrated without the stretch factor 1 + P/EA
        (fourth order, as the equilibrium's shape): what the taut model's
        geometry would give.
        """
        equilibrium = self.equilibrium
        angle, arc_length = equilibrium.angle, equilibrium.arc_length
        sin_angle, cos_angle = np.sin(angle), np.cos(angle)
        curvature = equilibrium.curvature
        horizontal = float(cumulative_integral(cos_angle, arc_length,
                                               -sin_angle * curvature)[-1])
        vertical = float(cumulative_integral(sin_angle, arc_length, cos_angle * curvature)[-1])
        position = np.array([horizontal * math.cos(self.heading),
                             horizontal * math.sin(self.heading), vertical])
        position.flags.writeable = False
        return position

    @cached_property
    def anchor_load_enu(self) -> np.ndarray:
        """Force the cable exerts on the anchor, ENU [N]: P(0) along the tangent."""
        tension = float(self.equilibrium.tension_at_anchor)
        angle = float(self.equilibrium.angle_at_anchor)
        horizontal = tension * math.cos(angle)
        load = np.array([horizontal * math.cos(self.heading),
                         horizontal * math.sin(self.heading), tension * math.sin(angle)])
        load.flags.writeable = False
        return load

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
                "buoy_position_inextensible": self.buoy_position_inextensible.tolist(),
                "anchor_load": self.anchor_load_enu.tolist(),
                "weight_ratio": self.weight_ratio,
                # None where eq (20) has no real tension (a cable buoyant enough)
                "closed_form_angle_deviation": _json_list([self.closed_form.angle_deviation])[0],
                "closed_form_tension_deviation":
                    _json_list([self.closed_form.tension_deviation])[0],
                "closed_form_valid": self.closed_form.valid,
            },
            "in_plane_hz": self.in_plane_hz.tolist(),
            "out_of_plane_hz": self.out_of_plane_hz.tolist(),
            "in_plane_damping_ratio": _json_list(self.in_plane_damping_ratio),
            "out_of_plane_damping_ratio": _json_list(self.out_of_plane_damping_ratio),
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


def _json_list(values) -> list:
    """Floats, NaN (a model without drag, a mode the full model does not resolve, a closed
    form without a value) as None."""
    return [value if math.isfinite(value) else None for value in np.asarray(values).tolist()]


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
        Mode count, frequency model ('taut', 'variable_tension' or 'full') and
        shedding parameters.  'full' publishes the full model's frequencies
        and damping ratios for its resolved modes and variable_tension's
        above them, and screens shedding with the same frequencies.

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
    if settings.model == "taut":
        modal, in_plane_hz, out_of_plane_hz, shedding = _taut_modes(system, settings,
                                                                    equilibrium)
        damping, shapes = (_no_damping(settings.mode_count),) * 2, None
    else:
        modal, in_plane_hz, out_of_plane_hz, shedding, damping, shapes = _spectral_modes(
            system, settings, equilibrium)
    return _analysis(system, settings, float(current_east), float(current_north), equilibrium,
                     compare_closed_form(system, equilibrium), modal[0], in_plane_hz[0],
                     out_of_plane_hz[0], shedding, damping, shapes)


def analyze_batch(system: SystemParameters, current_east, current_north,
                  settings: AnalysisSettings = AnalysisSettings(),
                  table=None) -> list[Analysis]:
    """:func:`analyze` for many currents: item i is ``analyze(system, e[i], n[i], settings)``
    (where the fast path answers, within its 1e-9 and with the same shedding assessments,
    the full model's mode shapes up to sign).

    For the taut model the currents go in blocks of :data:`BATCH_BLOCK`,
    each through one vectorised equilibrium, one in-plane root solve and
    one screen (the out-of-plane roots are the system's, shared by all);
    the arrays of each result are views into its block's arrays.
    variable_tension and full take the fast path where it pays
    (:class:`.speed_table.TableOnDemand`: a piece of the speed table is built once
    :data:`.speed_table.PIECE_AFTER` currents fall in it) and analyse the others
    one by one.

    Parameters
    ----------
    system : SystemParameters
    current_east, current_north : array_like
        1-D, one length: the currents, ENU [m/s].
    settings : AnalysisSettings
    table : speed_table.TableOnDemand or speed_table.SpeedTable, optional
        The fast path for this system and settings, kept by the caller: a TableOnDemand
        fed across batches (the replay's), or a SpeedTable whose pieces for these speeds
        are built (if not yet) and answer every current they certify.  The others are
        analysed directly.  Default: a TableOnDemand for these currents alone.

    Raises
    ------
    ParameterError
        Naming the first current that is not finite or faster than 10 m/s.
    InfeasibleSystemError
        B - W <= m_e g L, or naming the first current that lays the cable on
        the seabed (analyze the others one by one).
    """
    east, north = _current_components(current_east, current_north)
    speeds = [math.hypot(e, n) for e, n in zip(east, north)]   # as check_current
    _check_components(east, north, speeds)
    system.check_feasible()             # not a matter of any one current
    from .speed_table import TableOnDemand    # it builds on this module
    if table is None:
        table = TableOnDemand(system, settings)
    if table.system != system or table.settings != settings:
        raise ValueError("the table is for another system or settings")
    if isinstance(table, TableOnDemand):
        table = table.demand(speeds)            # only the pieces due are built
    else:
        table.build(speeds)
    if table is not None:
        return [table.analyze(e, n) or _indexed(index, analyze, system, e, n, settings)
                for index, (e, n) in enumerate(zip(east, north))]
    if settings.model != "taut":
        return [_indexed(index, analyze, system, e, n, settings)
                for index, (e, n) in enumerate(zip(east, north))]
    analyses = []
    for start in range(0, len(speeds), BATCH_BLOCK):
        stop = start + BATCH_BLOCK
        analyses += _taut_block(system, settings, east[start:stop], north[start:stop],
                                speeds[start:stop], start)
    return analyses


def _taut_block(system, settings, east, north, speeds, first_index) -> list[Analysis]:
    """Taut analyses of currents ``first_index``, ... of a batch, vectorised."""
    equilibrium = _batch_equilibrium(system, np.array(speeds), first_index)
    closed_form = compare_closed_form(system, equilibrium)
    modal, in_plane_hz, out_of_plane_hz, shedding = _taut_modes(system, settings, equilibrium)
    arc_length, weight_ratio = equilibrium.arc_length, system.weight_ratio
    rows = zip(speeds, equilibrium.tension, equilibrium.angle, equilibrium.curvature,
               equilibrium.horizontal, equilibrium.vertical, equilibrium.buoy_drag,
               closed_form.angle_deviation.tolist(), closed_form.tension_deviation.tolist(),
               closed_form.valid.tolist())
    analyses = []
    no_damping = _no_damping(settings.mode_count)
    for i, (speed, tension, angle, curvature, horizontal, vertical, buoy_drag,
            angle_deviation, tension_deviation, valid) in enumerate(rows):
        row_equilibrium = frozen_instance(Equilibrium, {
            "speed": speed, "arc_length": arc_length, "tension": tension, "angle": angle,
            "curvature": curvature, "horizontal": horizontal, "vertical": vertical,
            "buoy_drag": buoy_drag})
        row_closed_form = frozen_instance(ClosedFormComparison, {
            "angle_deviation": angle_deviation, "tension_deviation": tension_deviation,
            "weight_ratio": weight_ratio, "valid": valid})
        analyses.append(_analysis(system, settings, east[i], north[i], row_equilibrium,
                                  row_closed_form, modal[i], in_plane_hz[i],
                                  out_of_plane_hz[i], shedding[i], (no_damping, no_damping)))
    return analyses


def _current_components(current_east, current_north) -> tuple[list, list]:
    try:
        east = np.asarray(current_east, dtype=float)
        north = np.asarray(current_north, dtype=float)
    except (TypeError, ValueError) as error:
        raise ParameterError(f"currents are not arrays of numbers: {error}") from None
    if east.ndim != 1 or east.shape != north.shape:
        raise ParameterError(f"current east {east.shape} and north {north.shape} components "
                             "must be 1-D arrays of one length")
    return east.tolist(), north.tolist()


def _check_components(east, north, speeds) -> None:
    """ParameterError naming the first current analyze would refuse."""
    valid = np.isfinite(east) & np.isfinite(north) & (np.array(speeds) <= MAX_CURRENT_SPEED)
    if not valid.all():
        index = int(np.argmin(valid))
        _indexed(index, check_current, east[index], north[index])


def _indexed(index, function, *args):
    """``function(*args)``, with the index of the current in the message of its error."""
    try:
        return function(*args)
    except (ParameterError, InfeasibleSystemError) as error:
        raise type(error)(f"current {index}: {error}") from None


def _batch_equilibrium(system: SystemParameters, speeds: np.ndarray,
                       first_index: int) -> Equilibrium:
    """Vectorised equilibrium; InfeasibleSystemError names the first infeasible current."""
    try:
        return solve_equilibrium(system, speeds)
    except InfeasibleSystemError:
        pass
    # Bisect for the first infeasible speed, half a block at a time.
    start, stop = 0, len(speeds)
    while stop - start > 1:
        middle = (start + stop) // 2
        try:
            solve_equilibrium(system, speeds[start:middle])
            start = middle
        except InfeasibleSystemError:
            stop = middle
    _indexed(first_index + start, solve_equilibrium, system, float(speeds[start]))
    raise AssertionError("unreachable: the bisected speed is infeasible")


def _analysis(system, settings, current_east, current_north, equilibrium, closed_form, modal,
              in_plane_hz, out_of_plane_hz, shedding, damping, mode_shapes=None) -> Analysis:
    """The Analysis of these parts (built as by its ``__init__``, see frozen_instance)."""
    return frozen_instance(Analysis, {
        "system": system, "settings": settings, "current_east": current_east,
        "current_north": current_north, "equilibrium": equilibrium,
        "closed_form": closed_form, "modal": modal, "in_plane_hz": in_plane_hz,
        "out_of_plane_hz": out_of_plane_hz, "shedding": shedding,
        "in_plane_damping_ratio": damping[0], "out_of_plane_damping_ratio": damping[1],
        "mode_shapes": mode_shapes})


@lru_cache(maxsize=8)
def _no_damping(count: int) -> np.ndarray:
    """The damping ratios of a model without drag: NaN per published mode (shared, read-only)."""
    values = np.full(count, np.nan)
    values.flags.writeable = False
    return values


def _modal_rows(modal: ModalParameters) -> list[ModalParameters]:
    """ModalParameters of each current of (possibly vectorised) ones, with floats."""
    columns = [np.asarray(value).reshape(-1).tolist() for value in (
        modal.tension, modal.curvature, modal.lambda_squared, modal.strain,
        modal.frequency_scale)]
    mass_ratio = modal.mass_ratio
    return [frozen_instance(ModalParameters, {
        "tension": tension, "curvature": curvature, "lambda_squared": lambda_squared,
        "mass_ratio": mass_ratio, "strain": strain, "frequency_scale": frequency_scale})
        for tension, curvature, lambda_squared, strain, frequency_scale in zip(*columns)]


@lru_cache(maxsize=16)
def _in_plane_roots(mass_ratio: float, count: int) -> InPlaneRoots:
    """The in-plane solver for modes 1..count, kept: its brackets depend on z_1 alone."""
    out_of_plane = out_of_plane_eigenvalues(mass_ratio, count=count)
    out_of_plane.flags.writeable = False
    return InPlaneRoots(mass_ratio, out_of_plane)


def _taut_modes(system, settings, equilibrium):
    """Modal parameters, published frequencies and shedding screen of the taut model.

    For one equilibrium or a vectorised one; the frequencies have one row
    per current and the screen is a tuple (one equilibrium) or a list of
    tuples.
    """
    modal = modal_parameters(system, equilibrium)
    scale = np.asarray(modal.frequency_scale).reshape(-1)
    published = settings.mode_count
    sources = shedding_excitations(system, equilibrium, settings)
    # Windows reach 4 modes above the highest band edge, whose mode is below eta / pi + 2.
    highest_eta = required_frequency(sources, settings.band) / scale.min()
    size = max(published, int(highest_eta / math.pi) + 6)
    solver = _in_plane_roots(system.mass_ratio, -(-size // TABLE_STEP) * TABLE_STEP)
    table = solver.out_of_plane
    windows = screen_windows(sources, settings.band, scale, (solver.ends[:-1], solver.ends[1:]),
                             (table, table))
    # Solve the published in-plane modes and the window columns that reach above them.
    in_plane_windows = windows["in_plane"]
    beyond = (in_plane_windows > published).any(axis=0)
    solved = np.concatenate([np.zeros((len(scale), 1), int) + np.arange(1, published + 1),
                             in_plane_windows[:, beyond]], axis=1)
    in_plane_hz = solver(np.asarray(modal.lambda_squared).reshape(-1),
                         np.asarray(modal.strain).reshape(-1), solved) * scale[:, None]
    position = np.where(beyond, published + np.cumsum(beyond) - 1, in_plane_windows - 1)
    out_of_plane_windows = windows["out_of_plane"]
    shedding = screen_vortex_shedding(
        sources, settings.band,
        ModeFrequencies(in_plane_windows,
                        in_plane_hz[np.arange(len(scale))[:, None], position]),
        ModeFrequencies(out_of_plane_windows, table[out_of_plane_windows - 1] * scale[:, None]))
    return (_modal_rows(modal), in_plane_hz[:, :published], table[:published] * scale[:, None],
            shedding)


SCREEN_MODE_LIMIT = 400
"""Modes per family solved for the shedding screen beyond the published ones.  Above it the
screen takes the string modes' asymptote (see :func:`_screened_spectrum`): the cost of an
update is then bounded whatever ``L V / D`` (a long, thin cable in fast current would
otherwise need thousands of modes)."""


def _screen_mode_count(system, settings, equilibrium, modal, sources) -> int:
    """Modes per family below the screen's highest frequency (``2 f_s (1 + band)``)."""
    limit_eta = required_frequency(sources, settings.band) / modal.frequency_scale
    # Lower tension along the cable packs more modes below the limit than at the buoy.
    packing = math.sqrt(equilibrium.tension_at_buoy / equilibrium.tension_at_anchor)
    return int(limit_eta * packing / math.pi) + 3


def _screened_spectrum(hz, count: int):
    """``hz`` extended to ``count`` modes by the asymptote of high string modes.

    Beyond the solved modes the frequencies of a taut string with end mass grow by a
    constant step, ``1 / (2 int dS / c)`` by the WKB approximation for any tension profile;
    the step is taken from the last eight solved modes.  Modes that high (above
    :data:`SCREEN_MODE_LIMIT`) lie tens to a band, so what the screen decides there --
    several modes in band, strumming -- does not hang on their exact values.
    """
    if len(hz) >= count:
        return hz
    step = (hz[-1] - hz[-9]) / 8.0
    return np.concatenate([hz, hz[-1] + step * np.arange(1, count - len(hz) + 1)])


SOLVED_MODE_LEVELS = (16, 20, 24, 32, 40, 48, 64, 80, 96, 128, 160, 192, 256, 320, 400)
"""Mode counts solved for the screen: the first level at or above what it needs.  The
variable_tension basis follows the count, which moves every frequency by up to about 1e-9;
in levels those steps fall at a few speeds per parameter set, which the fast path
(:mod:`.speed_table`) takes as edges of its pieces.  About 12 % more modes on average
than the exact count."""


def solved_mode_count(settings: AnalysisSettings, screened: int) -> int:
    """Modes per family to solve: the published ones and the screen's ``screened`` (as a
    level of :data:`SOLVED_MODE_LEVELS`; above :data:`SCREEN_MODE_LIMIT` the asymptote)."""
    needed = min(screened, SCREEN_MODE_LIMIT)
    level = next((level for level in SOLVED_MODE_LEVELS if level >= needed), needed)
    return max(settings.mode_count, level)


def model_spectrum(system: SystemParameters, settings: AnalysisSettings,
                   equilibrium: Equilibrium, frequency_scale: float, count: int):
    """The lowest ``count`` modes of each family of the variable_tension or full model.

    Returns
    -------
    hz : (in_plane, out_of_plane)
        Frequencies [Hz], increasing.
    damping : (in_plane, out_of_plane)
        Damping ratios, NaN where the model has none.
    shapes : (in_plane, out_of_plane) or None
        The full model's shapes of its resolved modes up to the published count.

    The full model gives the lowest ``FULL_MODE_COUNT`` modes of each family;
    variable_tension the modes above them (it is not solved at all when the
    full model's modes reach ``count``).
    """
    if settings.model == "variable_tension":
        in_plane, out_of_plane = variable_tension_eigenvalues(system, equilibrium, count)
        nan = np.full(count, np.nan)
        return (in_plane * frequency_scale, out_of_plane * frequency_scale), (nan, nan), None
    full = full_modes(system, equilibrium, FULL_MODE_COUNT)
    resolved = FULL_MODE_COUNT
    spectra = [[full.in_plane_hz, full.in_plane_damping_ratio],
               [full.out_of_plane_hz, full.out_of_plane_damping_ratio]]
    if count > resolved:
        in_plane, out_of_plane = variable_tension_eigenvalues(system, equilibrium, count)
        above = np.full(count - resolved, np.nan)
        for family, spectrum, eta in zip(FAMILIES, spectra, (in_plane, out_of_plane)):
            hz = np.concatenate([spectrum[0], eta[resolved:] * frequency_scale])
            # Table 1: the switch is 0.1 % off, a fourteenth of the modes' spacing there.
            # Put in order, variable_tension's modes moved into the full model's and took
            # mode numbers and damping ratios (NaN) that were not theirs.
            if not hz[resolved] > hz[resolved - 1]:
                raise InfeasibleSystemError(
                    f"{family.replace('_', '-')} mode {resolved + 1} of variable_tension, "
                    f"{hz[resolved]:.6g} Hz, is not above mode {resolved} of the full model, "
                    f"{hz[resolved - 1]:.6g} Hz: the models disagree by more than a mode's "
                    f"spacing where the cable's tension varies "
                    f"{np.max(equilibrium.tension) / np.min(equilibrium.tension):.3g}-fold "
                    "along it, and the spectrum above the full model's is not resolved")
            spectrum[:] = hz, np.concatenate([spectrum[1], above])
    shapes = tuple(full.shapes(family)[:settings.mode_count] for family in FAMILIES)
    return ((spectra[0][0], spectra[1][0]), (spectra[0][1], spectra[1][1]), shapes)


def _spectral_modes(system, settings, equilibrium):
    """As :func:`_taut_modes` for variable_tension and full, one equilibrium, with the
    damping ratios and shapes of :func:`model_spectrum`: every mode up to the screen's
    (up to :data:`SCREEN_MODE_LIMIT`, the asymptote above).  The screen and the published
    lists take one spectrum, so the screen's frequency of mode k is the published one."""
    modal = modal_parameters(system, equilibrium)
    sources = shedding_excitations(system, equilibrium, settings)
    screened = _screen_mode_count(system, settings, equilibrium, modal, sources)
    hz, damping, shapes = model_spectrum(system, settings, equilibrium,
                                         modal.frequency_scale,
                                         solved_mode_count(settings, screened))
    screen = [_screened_spectrum(values, screened) for values in hz]
    numbers = np.arange(1, len(screen[0]) + 1)
    shedding = screen_vortex_shedding(sources, settings.band,
                                      ModeFrequencies(numbers, screen[0]),
                                      ModeFrequencies(numbers, screen[1]))
    published = settings.mode_count
    in_plane_hz, out_of_plane_hz = (values[:published] for values in hz)
    damping = tuple(values[:published] for values in damping)
    for array in (in_plane_hz, out_of_plane_hz) + damping:
        array.flags.writeable = False
    return (_modal_rows(modal), in_plane_hz[None, :], out_of_plane_hz[None, :], shedding,
            damping, shapes)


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
