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

import bisect
import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from .equilibrium import Equilibrium, cumulative_integral
from .parameters import AnalysisSettings, SystemParameters

__all__ = [
    "SheddingAssessment",
    "SheddingSource",
    "ModeFrequencies",
    "shedding_excitations",
    "required_frequency",
    "screen_windows",
    "screen_vortex_shedding",
    "screen_with_margin",
    "CLASSIFICATIONS",
    "DIRECTIONS",
]

CLASSIFICATIONS = ("clear", "lock_in", "multi_mode")

DIRECTIONS = (("cross_flow", "out_of_plane", 1.0), ("in_line", "in_plane", 2.0))
"""Shedding direction, the mode family it drives and its excitation in multiples of f_s."""

WINDOW_MARGIN = 1e-9
"""Relative margin on the band edges and the excitation when mode bounds decide a mode's
side: far above the rounding of f = eta x scale, far below the spacing of modes."""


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
    """A body that sheds vortices: its diameter, the velocity that sheds and f_s.

    ``flow_speed`` and ``shedding_hz`` are floats for one equilibrium and
    arrays over the currents for a vectorised one.
    """

    source: str
    diameter: float
    flow_speed: float | np.ndarray
    shedding_hz: float | np.ndarray


class ModeFrequencies(NamedTuple):
    """Frequencies of some modes of one family, as the screen takes them.

    Attributes
    ----------
    modes : int ndarray
        1-based mode numbers along the last axis.
    hz : ndarray
        Their frequencies [Hz]; leading axes (if any) over the currents.

    Frequencies increase with the mode number, so a mode left out lies
    between the given modes on either side of it.
    """

    modes: np.ndarray
    hz: np.ndarray


def frozen_instance(cls, fields: dict):
    """An instance of a frozen dataclass from a new dict of all its fields, without ``__init__``.

    ``__init__`` of a frozen dataclass sets each field through
    ``object.__setattr__``; taking ``fields`` as the instance's ``__dict__``
    gives the same object several times faster, which counts when a batch
    builds eight per current.  Only for dataclasses without
    ``__post_init__`` or ``__slots__`` (a test checks the ones this package
    builds so).
    """
    instance = object.__new__(cls)
    object.__setattr__(instance, "__dict__", fields)
    return instance


def shedding_excitations(system: SystemParameters, equilibrium: Equilibrium,
                         settings: AnalysisSettings) -> tuple[SheddingSource, SheddingSource]:
    """The cable's and the buoy's shedding at one equilibrium or a vectorised one."""
    angle = equilibrium.angle
    sine_integral = cumulative_integral(np.sin(angle), equilibrium.arc_length,
                                        np.cos(angle) * equilibrium.curvature)[..., -1]
    speed = equilibrium.speed
    if np.ndim(speed) == 0:
        speed, sine_integral = float(speed), float(sine_integral)
    normal_speed = speed * sine_integral / float(equilibrium.arc_length[-1])
    return (
        SheddingSource("cable", system.cable.diameter, normal_speed,
                       settings.strouhal_cable * normal_speed / system.cable.diameter),
        SheddingSource("buoy", system.buoy.diameter, speed,
                       settings.strouhal_buoy * speed / system.buoy.diameter),
    )


def required_frequency(sources, band: float) -> float:
    """Highest frequency a full screen needs: (1 + band) x the highest (in-line) excitation [Hz].

    With vectorised sources, the highest over all currents.
    """
    return (1.0 + band) * 2.0 * max(float(np.max(item.shedding_hz)) for item in sources)


_DOUBT = np.array([0, 0, 1, 1, 1, 1]), np.array([0, 1, -2, -1, 0, 1])
"""Window columns from the modes in doubt at the lower edge and at the excitation: those
modes and the next (lower edge), and the two modes before and the one after (excitation)."""

_AT_EXCITATION = np.array([False, True])
_CLASSIFICATIONS = np.array(CLASSIFICATIONS, dtype=object)
_MULTIPLES = np.array([multiple for *_, multiple in DIRECTIONS]).reshape(-1, 1, 1, 1)
_FAMILY = np.arange(len(DIRECTIONS)).reshape(-1, 1, 1, 1)


def screen_windows(sources, band: float, frequency_scale, in_plane_bounds,
                   out_of_plane_bounds) -> dict[str, np.ndarray]:
    """Mode numbers that decide the screen, from bounds on every mode's frequency.

    Where a mode's bounds put it outside the band (or on one side of the
    excitation) by the screen's own test, its frequency cannot change the
    result.  Bounds of consecutive modes that interlace (the in-plane
    brackets) or are exact (the out-of-plane roots) leave one mode in doubt
    at each band edge and at the excitation; the screen then needs that mode
    and the next one inside the band at each edge, and at the excitation
    the last mode surely below, the mode in doubt and the next, and the mode
    before the last surely below: where two brackets end on one root, that
    mode has the same frequency and wins the tie.  8 per source.  With
    their exact frequencies :func:`screen_vortex_shedding` gives what it
    gives with every mode.

    Parameters
    ----------
    sources : sequence of SheddingSource
    band : float
    frequency_scale : float or ndarray
        Hz per unit of the non-dimensional frequency eta, per current.
    in_plane_bounds, out_of_plane_bounds : (ndarray, ndarray)
        Lower and upper bounds of eta for modes 1..M (one M for both),
        shared by all currents: non-decreasing, each mode's upper bound at
        most the next one's lower bound, consecutive upper bounds pi/2 or
        more apart.

    Returns
    -------
    dict
        ``'in_plane'`` and ``'out_of_plane'``: mode numbers, one row per
        current (some repeated).

    Raises
    ------
    ValueError
        If the bounds stop short of a window.
    """
    bounds = {"in_plane": in_plane_bounds, "out_of_plane": out_of_plane_bounds}
    families = [bounds[family] for _, family, _ in DIRECTIONS]
    lower = np.array([low for low, _ in families], float)              # (families, modes)
    upper = np.array([high for _, high in families], float)
    count = upper.shape[1]
    scale = np.asarray(frequency_scale, float).reshape(-1, 1, 1)
    shedding = np.array([np.asarray(item.shedding_hz, float).reshape(-1) for item in sources]
                        ).T[..., None]                                    # (currents, sources, 1)
    excitation = _MULTIPLES * shedding                      # (families, currents, sources, 1)
    reach = band * excitation
    # Thresholds in eta (lower edge, excitation, upper edge) with the margin that makes the
    # bounds' verdict safe; the screen's own test in Hz then moves it by at most one mode.
    thresholds = excitation * (np.array([(1.0 - band) * (1.0 - WINDOW_MARGIN),
                                         1.0 - WINDOW_MARGIN,
                                         (1.0 + band) * (1.0 + WINDOW_MARGIN)]) / scale)
    below = np.array([high.searchsorted(levels[..., :2])               # first not surely below
                      for high, levels in zip(upper, thresholds)]) + 1
    above = np.array([low.searchsorted(levels[..., 2:], side="right")  # last not surely above
                      for low, levels in zip(lower, thresholds)])
    # Whether the mode in doubt is surely below after all: under the band (as the screen
    # tests it) at the lower edge, under the excitation at the excitation.  (Beyond the
    # bounds the check is moot: the result raises below.)
    highest = upper[_FAMILY, np.minimum(below, count) - 1] * scale
    below += (highest < excitation) & ((excitation - highest > reach) | _AT_EXCITATION)
    lowest = lower[_FAMILY, np.maximum(above, 1) - 1] * scale
    above -= (above > 0) & (lowest > excitation) & (lowest - excitation > reach)
    columns, offsets = _DOUBT
    modes = np.concatenate([below[..., columns] + offsets, above - 1, above], axis=-1)
    if modes.max() > count:
        raise ValueError(f"the bounds reach mode {count}, short of the screen's mode "
                         f"{modes.max()}")
    modes = np.maximum(modes.reshape(len(DIRECTIONS), len(shedding), -1), 1)
    return {family: rows for (_, family, _), rows in zip(DIRECTIONS, modes)}


def screen_vortex_shedding(sources, band: float, in_plane: ModeFrequencies,
                           out_of_plane: ModeFrequencies):
    """Screen every source of ``shedding_excitations`` and direction against the given modes.

    The modes given must include, for every excitation, the first and the
    last mode in its band and every mode nearest it (ties go to the lowest
    mode, as over a full list): every mode up to :func:`required_frequency`
    (as variable_tension gives) or the windows of :func:`screen_windows` (as
    the taut model gives).  The modes between two given ones in the band
    are in it too.

    Returns
    -------
    tuple of SheddingAssessment
        Per source and direction, for scalar sources; for vectorised
        sources a list of such tuples, one per current.
    """
    single = np.ndim(sources[0].shedding_hz) == 0
    if single:
        return _screen_one(sources, band, in_plane, out_of_plane)[0]
    spectra = _rows_of_equal_width(in_plane, out_of_plane)
    shedding = [np.asarray(item.shedding_hz, float).reshape(-1) for item in sources]
    flow_speed = [np.asarray(item.flow_speed, float).reshape(-1) for item in sources]
    count = len(shedding[0])
    order = [(item, direction, family, multiple)
             for item in sources for direction, family, multiple in DIRECTIONS]
    columns = _screen(
        np.concatenate([multiple * values for values in shedding for _, _, multiple in DIRECTIONS]),
        np.concatenate([values for values in flow_speed for _ in DIRECTIONS]),
        np.array([item.diameter for item, *_ in order]).repeat(count), band,
        np.concatenate([spectra[family][0] for *_, family, _ in order]),
        np.concatenate([spectra[family][1] for *_, family, _ in order]))
    assessments = []
    bands: dict[tuple[int, int], tuple[int, ...]] = {}     # equal bands share one tuple
    for index, (item, direction, family, _) in enumerate(order):
        rows = slice(index * count, (index + 1) * count)
        source, column = item.source, []
        for (shedding_hz, excitation_hz, flow, first, in_band, nearest, nearest_hz, ratio,
             reduced, classification) in zip(shedding[index // len(DIRECTIONS)].tolist(),
                                             *(values[rows] for values in columns)):
            band_modes = bands.get((first, in_band))
            if band_modes is None:
                band_modes = bands[first, in_band] = tuple(range(first, first + in_band))
            column.append(frozen_instance(SheddingAssessment, {
                "source": source, "direction": direction, "mode_family": family,
                "shedding_hz": shedding_hz, "excitation_hz": excitation_hz, "flow_speed": flow,
                "band_modes": band_modes, "nearest_mode": nearest, "nearest_hz": nearest_hz,
                "frequency_ratio": ratio, "reduced_velocity": reduced,
                "classification": classification}))
        assessments.append(column)
    results = list(zip(*assessments))
    return results[0] if single else results


def _plain_spectra(in_plane: ModeFrequencies, out_of_plane: ModeFrequencies) -> dict:
    """(modes, hz) per family as lists by increasing mode number, each mode once.  Lists are
    taken as they are (the fast path's windows are in order); arrays are put in order (the
    taut model's windows repeat modes and go back)."""
    spectra = {}
    for family, (modes, hz) in (("in_plane", in_plane), ("out_of_plane", out_of_plane)):
        if not isinstance(modes, list):
            modes, hz = np.ravel(modes).tolist(), np.ravel(hz).tolist()
            if any(a >= b for a, b in zip(modes, modes[1:])):
                modes, hz = map(list, zip(*sorted(dict(zip(modes, hz)).items())))
        spectra[family] = modes, hz
    return spectra


def _screen_one(sources, band, in_plane: ModeFrequencies, out_of_plane: ModeFrequencies):
    """:func:`screen_vortex_shedding` of one current, by bisection in each spectrum, and its
    decision margin (see :func:`screen_with_margin`): a few microseconds whatever the
    number of modes, with the floating-point tests of :func:`_screen` (a test compares
    the two).

    ``|f - f_e| <= reach`` holds on one run of indices (rounded subtraction is
    monotone): bisection on the band edges puts each end within a step of it, and that
    very test settles it.  Written out in one loop: this is a third of the node's update.
    """
    spectra = _plain_spectra(in_plane, out_of_plane)
    assessments = []
    margin = math.inf
    for item in sources:
        source, diameter = item.source, item.diameter
        shedding_hz, flow = float(item.shedding_hz), float(item.flow_speed)
        for direction, family, multiple in DIRECTIONS:
            modes, hz = spectra[family]
            size = len(hz)
            excitation = multiple * shedding_hz
            reach = band * excitation
            # first, last: the modes in the band; above: the first at or above the excitation
            above = bisect.bisect_left(hz, excitation)
            first = min(bisect.bisect_left(hz, excitation - reach), above)
            while first > 0 and abs(hz[first - 1] - excitation) <= reach:
                first -= 1
            while first < above and abs(hz[first] - excitation) > reach:
                first += 1
            last = max(bisect.bisect_right(hz, excitation + reach), above) - 1
            while last + 1 < size and abs(hz[last + 1] - excitation) <= reach:
                last += 1
            while last >= above and abs(hz[last] - excitation) > reach:
                last -= 1
            if above == 0:
                nearest = 0
            elif above == size:
                nearest = above - 1
            else:
                below_gap, above_gap = abs(hz[above - 1] - excitation), abs(hz[above] - excitation)
                nearest = above - 1 if below_gap <= above_gap else above  # ties: the lower
            count = 0
            if excitation > 0.0:
                if last >= first:
                    count = modes[last] - modes[first] + 1
                # the modes either side of each band edge, and the tie of the nearest two
                closest = math.inf
                for index in (first - 1, first, last, last + 1):
                    if 0 <= index < size:
                        gap = abs(abs(hz[index] - excitation) - reach)
                        if gap < closest:
                            closest = gap
                if 0 < above < size:
                    gap = abs(above_gap - below_gap)
                    if gap < closest:
                        closest = gap
                closest /= excitation
                if closest < margin:
                    margin = closest
            nearest_hz = hz[nearest]
            assessments.append(frozen_instance(SheddingAssessment, {
                "source": source, "direction": direction, "mode_family": family,
                "shedding_hz": shedding_hz, "excitation_hz": excitation, "flow_speed": flow,
                "band_modes": tuple(range(modes[first], modes[first] + count)) if count else (),
                "nearest_mode": modes[nearest], "nearest_hz": nearest_hz,
                "frequency_ratio": excitation / nearest_hz,
                "reduced_velocity": flow / (nearest_hz * diameter),
                "classification": CLASSIFICATIONS[min(count, 2)]}))
    return tuple(assessments), margin


def screen_with_margin(sources, band: float, in_plane: ModeFrequencies,
                       out_of_plane: ModeFrequencies):
    """:func:`screen_vortex_shedding` of one current and how far it is from deciding
    otherwise, relative to each excitation.

    The margin is the smallest of: the distance of a mode either side of a band edge
    from that edge, and the difference of the distances of the two modes either side of
    an excitation (a tie for the nearest).  Frequencies off by less than the margin
    (times the excitation) give the same assessments.  Excitations at 0 Hz (no current)
    decide nothing and are skipped (infinite margin if all are).
    """
    return _screen_one(sources, band, in_plane, out_of_plane)


def _rows_of_equal_width(*spectra: ModeFrequencies) -> dict[str, tuple]:
    """(mode numbers, Hz) per family as 2-D arrays of one width; a narrower spectrum is
    padded with its last mode, which changes no result."""
    rows = []
    for spectrum in spectra:
        hz = np.asarray(spectrum.hz, float)
        hz = hz.reshape(-1, hz.shape[-1])
        modes = np.asarray(spectrum.modes)
        rows.append((modes if modes.shape == hz.shape else np.broadcast_to(modes, hz.shape), hz))
    width = max(hz.shape[1] for _, hz in rows)
    rows = [tuple(a if a.shape[1] == width else
                  np.concatenate([a, np.repeat(a[:, -1:], width - a.shape[1], axis=1)], axis=1)
                  for a in pair) for pair in rows]
    return dict(zip(("in_plane", "out_of_plane"), rows))


def _screen(excitation, flow_speed, diameter, band, modes, hz):
    """Per row: excitation, flow speed, first band mode, band count, nearest mode, its
    frequency, frequency ratio, reduced velocity and class (lists)."""
    target = excitation[:, None]
    distance = np.abs(hz - target)
    in_band = (distance <= band * target) & (target > 0.0)
    unset = np.iinfo(modes.dtype).max
    first = np.where(in_band, modes, unset).min(axis=1)
    count = np.maximum(np.where(in_band, modes, 0).max(axis=1) - first + 1, 0)
    # ties go to the lower mode, as argmin over the whole spectrum gives
    nearest = np.where(distance == distance.min(axis=1, keepdims=True), modes, unset).min(axis=1)
    nearest_hz = hz[np.arange(len(hz)), np.argmax(modes == nearest[:, None], axis=1)]
    return (excitation.tolist(), flow_speed.tolist(), first.tolist(), count.tolist(),
            nearest.tolist(), nearest_hz.tolist(), (excitation / nearest_hz).tolist(),
            (flow_speed / (nearest_hz * diameter)).tolist(),
            _CLASSIFICATIONS[np.minimum(count, 2)].tolist())
