"""Fast path: one parameter set's updates tabulated over current speed, with a checked error.

For one parameter set everything an update publishes depends on the current
only through its speed (the heading only rotates the plane), and it does so
smoothly.  :class:`SpeedTable` covers the speeds from 0 to the laydown (or
10 m/s) with pieces; on each piece every published number -- the equilibrium
profiles and shape, the closed-form deviations, the modal parameters, the
published frequencies and damping ratios, the frequencies of the modes the
shedding screen can need there and the full model's mode shapes -- is a
Chebyshev interpolant of degree ``NODES - 1`` through the direct computation
(:func:`.analysis.analyze`) at ``NODES`` Chebyshev points.  An update then
costs one small matrix product and the shedding screen of the few modes near
the excitations, instead of the eigenproblems.

Certification, per piece, when it is built:

* the interpolant is compared with the direct computation at
  ``CHECK_POINTS`` (both ends and three interior points); every column must be
  within ``BUILD_TOLERANCE`` (1e-10, a tenth of the promise) of
  ``max(|value|, floor)``, where the floor is 1 m for positions, 1 rad for
  angles, 1 for the unit mode shapes, 5 for the closed-form deviations (their
  divided differences round to 2e-10 in slow currents), and
  1e-6 of the column's largest magnitude on the piece otherwise (a drag or a
  damping ratio that passes through zero);
* plus, where the check points need it, the direct computation's own rounding,
  measured on the piece (the largest difference between its results at each
  check point and 1e-12 away, times 10; 1e-12 or below for every column of
  every model).  No interpolant can follow the direct computation closer than
  it follows itself.  A piece that meets the tolerance without it is not
  probed; one whose check error exceeds 1e-7 of its column's largest magnitude
  on the piece (1e5 times any rounding measured) fails unprobed;
* a piece that fails is halved, down to ``MIN_WIDTH``; below that it is left
  to the direct computation.

The full model's damping ratios jump where they are defined differently on either side
(:func:`.full.full_modes`): where a mode becomes overdamped (from a complex pair's
``-Re s / |s|`` to a real root's ratio with the undamped frequency) and where an
overdamped mode's two real roots exchange their match to it.  A piece whose nodes show a
ratio crossing 1 is split at the crossing (bisection of the direct computation to a few
units in the last place); the overdamped side, where the pair of real roots separates as
``sqrt(|V - V_c|)``, is fitted in that variable (``_Piece.origin``), in which it is
smooth; a second crossing on that side is split the same way, its own overdamped side
fitted in its own variable (the first's square root is smooth away from its origin).  A
piece still failing at ``JUMP_SEARCH_WIDTH`` is searched for a step of its ratios
(bisection on second differences, which a step dominates whatever the other ratios'
drift) and split there.  Only ``CRITICAL_GAP`` (1e-9, relative) either side of such a
speed is left to the direct computation.

Pieces never straddle a speed where the direct computation changes its
structure: the mode count it solves (:data:`.analysis.SOLVED_MODE_LEVELS`),
found by scanning and bisection.  The fast answer is refused (None: the
caller computes directly) within 1e-9 of such a speed, on pieces not built or
not certified, and wherever a decision hangs on a margin smaller than the
certified error: a screened frequency within ``DECISION_MARGIN`` of a band
edge, two modes as near as each other to an excitation, or a closed-form
deviation at its tolerance.  So the shedding assessments (classification,
band modes, nearest mode) are those of the direct computation.

Pieces are built on demand (:meth:`SpeedTable.build_piece`) and each depends
on the parameter set alone, not on the order in which they are built, so a
table gives the same answers however it was filled.
"""

from __future__ import annotations

import bisect
import functools
import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from .analysis import (TABLE_STEP, Analysis, _analysis, _in_plane_roots, _no_damping,
                       _screen_mode_count, _screened_spectrum, check_current, model_spectrum,
                       solved_mode_count)
from .equilibrium import (CLOSED_FORM_ANGLE_TOLERANCE, CLOSED_FORM_TENSION_TOLERANCE,
                          MAX_CURRENT_SPEED, Equilibrium, closed_form_comparison,
                          closed_form_deviations, solve_equilibrium)
from .full import SHAPE_POINTS
from .modes import ModalParameters, modal_parameters
from .parameters import AnalysisSettings, InfeasibleSystemError, SystemParameters
from .viv import (DIRECTIONS, ModeFrequencies, SheddingSource, frozen_instance,
                  required_frequency, screen_with_margin, shedding_excitations)

__all__ = ["SpeedTable", "TableOnDemand", "PIECE_AFTER", "NODES", "BASE_WIDTH", "MIN_WIDTH",
           "TOLERANCE", "BUILD_TOLERANCE", "DECISION_MARGIN"]

NODES = 16
"""Chebyshev points per piece (degree 15)."""

BASE_WIDTH = 0.25
"""Width of the unrefined pieces [m/s], on a grid from 0 (the same for every order of
building)."""

MIN_WIDTH = BASE_WIDTH / 256
"""Narrowest piece [m/s]; a piece that narrow and still not certified is left direct.
(Next to a jump of the full model's damping ratio where a mode's match switches between
two damped roots of equal modal weight -- neutral or buoyant cables at 0.30 m/s -- the
pieces certify at 1.6e-3 and 8e-4 m/s wide, not at 3.2e-3.)"""

CHECK_POINTS = np.array([-1.0, -0.55, 0.05, 0.6, 1.0])
"""Where on a piece (-1 its lower end, 1 its upper end) the interpolant is checked."""

TOLERANCE = 1e-9
"""What the fast path promises against the direct computation, per column, relative to
``max(|value|, floor)`` (see the module docstring), plus the direct computation's own
rounding."""

BUILD_TOLERANCE = 1e-10
"""What the check points must meet: a tenth of TOLERANCE, for the speeds between them."""

JUMP_SEARCH_WIDTH = BASE_WIDTH / 16
"""A piece this narrow that still fails is searched for a step of its damping ratios
(:func:`_damping_step`) before it is halved again: a step is left to the direct
computation within CRITICAL_GAP of it, not over MIN_WIDTH."""

_STEP_SIZE = 1e-6       # a relative change of a damping ratio over STEP_BRACKET that is a step

CRITICAL_GAP = 1e-9
"""Relative distance from a critical-damping speed within which the fast path declines
(and beyond which a square-root piece starts: see :func:`_critical_speed`)."""

CROSSING_MIN_WIDTH = 1e-6
"""Narrowest piece (relative to its speed) split at a critical-damping crossing: a ratio
that touches 1 would otherwise cross it again and again where the direct computation's
rounding decides the side, each split costing a bisection to a few ulp; a crossing in a
narrower piece leaves it to the direct computation (it is narrower than MIN_WIDTH)."""

STEP_BRACKET = CRITICAL_GAP / 4
"""How closely a step of the damping ratios is bracketed (relative): the sliver left direct
around it, CRITICAL_GAP beyond either side of the bracket, stays within 2.25 CRITICAL_GAP,
and the bisection stops 18 halvings before a few units in the last place (a critical
speed is found to those: it is the origin of a square-root piece's variable)."""

DECISION_MARGIN = 1e-8
"""Relative distance from a band edge (or tie) below which the fast path declines to decide
(raised to ten times a piece's measured rounding where that is larger; a piece whose check
points meet BUILD_TOLERANCE without the rounding is not probed and keeps this margin)."""

PIECE_AFTER = 100
"""Currents after which :class:`TableOnDemand` takes the fast path: the table is started
after this many currents of its parameter set, and each piece of it is built once this
many currents more have fallen in it, then answers them (the ski-rental rule).  Starting a
table costs about 50 direct updates (its scan for the mode-count levels), a piece 21 when
it certifies at once, several hundred where the full model's damping ratios jump and it is
split (230 on average over the 17 base pieces of 0-2.2 m/s for Table 1).  A piece that
gets exactly this many currents is where the rule does worst against knowing the future:
(100 + cost) / min(100, cost), 5.8 times the best choice for a 21-update piece, 3.3 for a
230-update one; a piece with many currents costs what it would have anyway, plus 100
direct updates."""

_ROUNDING_STEP = 1e-12       # relative speed step of the rounding probe
_ROUNDING_SAFETY = 10.0
_FAR_MISS = 1e-7             # a check error above this share of its column's largest magnitude
                             # on the piece: no rounding is that large (measured: 1e-12 of it
                             # or below), so the piece fails unprobed
_SCAN_STEP = 0.01            # m/s, the scan for changes of the solved mode count
_WINDOW_MARGIN = 1e-3        # relative widening of the excitation levels' range on a piece
_WINDOW_NEIGHBOURS = 2       # modes either side of a level taken into a window


@dataclass(frozen=True)
class _Piece:
    """One certified piece: ``values(x) = T(x) @ coefficients`` on [lower, upper]."""

    lower: float
    upper: float
    coefficients: np.ndarray      # (NODES, columns)
    nan_columns: np.ndarray       # columns that are NaN at every sample (no damping)
    windows: tuple                # 1-based mode numbers screened, per family (in, out)
    margin: float                 # DECISION_MARGIN or more (see the module docstring)
    layout: "_Layout"
    origin: float | None = None   # a critical-damping speed: the variable is sqrt(|V - origin|)

    @property
    def window_lists(self) -> tuple:
        return self._window_lists

    def __post_init__(self) -> None:
        object.__setattr__(self, "_window_lists", tuple(w.tolist() for w in self.windows))
        object.__setattr__(self, "has_nan", bool(self.nan_columns.any()))
        object.__setattr__(self, "_range", _variable_range(self.lower, self.upper, self.origin))

    def x(self, speed: float) -> float:
        """Where ``speed`` lies on the piece's Chebyshev variable, -1 at lower, 1 at upper."""
        low, high = self._range
        u = speed if self.origin is None else math.sqrt(abs(speed - self.origin))
        return (2.0 * u - low - high) / (high - low)


def _variable_range(lower: float, upper: float, origin: float | None) -> tuple[float, float]:
    """The piece's variable at its ends: the speed, or sqrt(|V - origin|)."""
    if origin is None:
        return lower, upper
    return math.sqrt(abs(lower - origin)), math.sqrt(abs(upper - origin))


@dataclass(frozen=True)
class _Crossing:
    """Two neighbouring nodes of a piece between which a damping ratio crosses critical
    damping: ``underdamped`` the speed where it is below 1, ``overdamped`` where it is 1
    or above."""

    family: int
    mode: int
    underdamped: float
    overdamped: float


@dataclass(frozen=True)
class _Uncertified:
    """A piece left to the direct computation."""

    lower: float
    upper: float


class _Layout:
    """Where each published quantity sits in a piece's columns."""

    def __init__(self, points: int, published: int, windows: tuple, shape_widths: tuple):
        self.published, self.shape_widths = published, shape_widths
        sizes = [("tension", points), ("angle", points), ("curvature", points),
                 ("horizontal", points), ("vertical", points),
                 ("angle_deviation", points), ("tension_deviation", points),
                 ("buoy_drag", 1), ("lambda_squared", 1), ("strain", 1), ("frequency_scale", 1),
                 ("normal_speed", 1), ("in_plane_hz", published),
                 ("out_of_plane_hz", published), ("in_plane_damping", published),
                 ("out_of_plane_damping", published), ("in_plane_window", len(windows[0])),
                 ("out_of_plane_window", len(windows[1])),
                 ("in_plane_shapes", shape_widths[0]), ("out_of_plane_shapes", shape_widths[1])]
        self.slices, start = {}, 0
        for name, size in sizes:
            self.slices[name] = slice(start, start + size)
            start += size
        self.columns = start
        # the scalars, and the two deviations, side by side as _evaluate takes them
        self.scalars = slice(self.slices["buoy_drag"].start,
                             self.slices["normal_speed"].stop)
        self.deviations = slice(self.slices["angle_deviation"].start,
                                self.slices["tension_deviation"].stop)
        self.arc_length = None     # the equilibrium grid, set by _fit
        # floors of the tolerance (see the module docstring); 0 = relative to the column
        self.floor = np.zeros(start)
        for name in ("horizontal", "vertical", "angle", "in_plane_shapes",
                     "out_of_plane_shapes"):
            self.floor[self.slices[name]] = 1.0
        # the closed form's divided differences round to 2e-10 in slow currents: 5e-10 at
        # the check points, half the promise
        for name in ("angle_deviation", "tension_deviation"):
            self.floor[self.slices[name]] = 5.0


class SpeedTable:
    """The fast path for one parameter set and settings (see the module docstring).

    Parameters
    ----------
    system : SystemParameters
    settings : AnalysisSettings
    workers : map-like callable, optional
        How the independent direct computations of the build are evaluated, as scipy's
        ``workers``: ``workers(function, speeds)``, the results in order -- a piece's
        nodes, then its check points and rounding probes, and the scan for the mode-count
        levels.  The built-in ``map`` (the default) computes them in this process; a
        process pool's ``map`` spreads them over its processes, and gives the same table
        bit for bit where its processes use as many BLAS threads (one, the product's
        default).  The bisections for critical speeds and steps stay sequential.  The
        attribute of the same name can be changed later (a table loaded from a store).

    Raises
    ------
    InfeasibleSystemError
        If the system has no taut equilibrium at any speed (B - W <= m_e g L).
    """

    def __init__(self, system: SystemParameters, settings: AnalysisSettings,
                 workers: Callable = map) -> None:
        system.check_feasible()
        top_speed = _laydown_speed(system)
        self._start(system, settings, top_speed,
                    _count_changes(system, settings, top_speed, workers), workers)

    def _start(self, system, settings, top_speed: float, breakpoints: list,
               workers: Callable = map) -> None:
        self.system, self.settings = system, settings
        self.workers = workers
        self.top_speed, self.breakpoints = top_speed, breakpoints
        edges = sorted(set(np.arange(0.0, self.top_speed, BASE_WIDTH).tolist())
                       | set(self.breakpoints) | {self.top_speed})
        self.base_pieces = [(low, high) for low, high in zip(edges, edges[1:]) if high > low]
        self._lowers = [low for low, _ in self.base_pieces]
        self._built: dict[int, list] = {}
        self._piece_lowers: dict[int, list] = {}
        self.currents_met: dict[int, int] = {}
        """Currents met per base piece not built (:class:`TableOnDemand`'s count, kept with
        the table so that it adds up across the runs that keep it)."""

    # ------------------------------------------------------------ as arrays
    def to_arrays(self) -> dict[str, np.ndarray]:
        """The table as named arrays (what :meth:`from_arrays` takes back): its domain and
        every built piece, certified or not, exactly.  For keeping a table beyond the
        process (``numpy.savez``); the parameter set is not included, the caller keys the
        arrays by it."""
        arrays = {"domain": np.array([self.top_speed, *self.breakpoints])}
        pieces = []   # (base index, lower, upper, certified, margin, points, published, origin)
        for index, built in sorted(self._built.items()):
            for piece in built:
                k = len(pieces)
                if isinstance(piece, _Uncertified):
                    pieces.append((index, piece.lower, piece.upper, 0, 0.0, 0, 0, math.nan))
                    continue
                layout = piece.layout
                pieces.append((index, piece.lower, piece.upper, 1, piece.margin,
                               len(layout.arc_length), layout.published,
                               math.nan if piece.origin is None else piece.origin))
                arrays[f"{k}.coefficients"] = piece.coefficients
                arrays[f"{k}.nan_columns"] = piece.nan_columns
                arrays[f"{k}.in_plane_window"] = piece.windows[0]
                arrays[f"{k}.out_of_plane_window"] = piece.windows[1]
                arrays[f"{k}.shape_widths"] = np.array(layout.shape_widths)
                arrays[f"{k}.arc_length"] = layout.arc_length
        arrays["pieces"] = np.array(pieces, dtype=float).reshape(-1, 8)
        arrays["currents_met"] = np.array(sorted(self.currents_met.items()),
                                          dtype=np.int64).reshape(-1, 2)
        return arrays

    @classmethod
    def from_arrays(cls, system: SystemParameters, settings: AnalysisSettings,
                    arrays) -> "SpeedTable":
        """The table :meth:`to_arrays` gave, for the parameter set it was built for (the
        caller's to know: nothing here can tell); its pieces answer as they did there.

        Raises
        ------
        ValueError
            If the arrays are not a table's (missing or misshapen).
        """
        try:
            domain = np.asarray(arrays["domain"], dtype=float)
            table = cls.__new__(cls)
            table._start(system, settings, float(domain[0]), domain[1:].tolist())
            rows = np.asarray(arrays["pieces"], dtype=float)
            built: dict[int, list] = {}
            for k, (index, lower, upper, certified, margin, points, published, origin) in \
                    enumerate(rows.tolist()):
                if not certified:
                    piece = _Uncertified(lower, upper)
                else:
                    windows = tuple(np.asarray(arrays[f"{k}.{family}_window"], dtype=np.int64)
                                    for family in ("in_plane", "out_of_plane"))
                    layout = _Layout(int(points), int(published), windows, tuple(
                        int(w) for w in arrays[f"{k}.shape_widths"]))
                    layout.arc_length = np.array(arrays[f"{k}.arc_length"], dtype=float)
                    coefficients = np.array(arrays[f"{k}.coefficients"], dtype=float)
                    nan_columns = np.array(arrays[f"{k}.nan_columns"], dtype=bool)
                    if coefficients.shape != (NODES, layout.columns) or \
                            nan_columns.shape != (layout.columns,) or \
                            layout.arc_length.shape != (int(points),):
                        raise ValueError(f"piece {k} is misshapen")
                    coefficients.flags.writeable = False
                    piece = _Piece(lower, upper, coefficients, nan_columns, windows, margin,
                                   layout, None if math.isnan(origin) else origin)
                built.setdefault(int(index), []).append(piece)
        except (KeyError, IndexError, TypeError) as exc:
            raise ValueError(f"not a speed table's arrays: {type(exc).__name__}: {exc}") \
                from None
        try:
            met = np.asarray(arrays["currents_met"], dtype=np.int64).reshape(-1, 2).tolist()
        except (KeyError, ValueError, TypeError) as exc:
            raise ValueError(f"not a speed table's arrays: {type(exc).__name__}: {exc}") \
                from None
        for index, pieces in built.items():
            if not 0 <= index < len(table.base_pieces):
                raise ValueError(f"base piece {index} is outside the table")
            pieces.sort(key=lambda p: p.lower)
            table._built[index] = pieces
            table._piece_lowers[index] = [p.lower for p in pieces]
        table.currents_met = {index: count for index, count in met if index not in table._built}
        return table

    def merge(self, other: "SpeedTable") -> int:
        """Take the base pieces ``other`` (a table of the same parameter set, over the same
        domain) has built and this one has not; returns how many.  A piece depends on the
        parameter set alone, so either table's is the same.  Of the two counts of currents
        met on a piece not built, the larger is kept (they may count the same currents)."""
        if (other.system, other.settings) != (self.system, self.settings) or \
                other.base_pieces != self.base_pieces:
            raise ValueError("the tables are of different parameter sets or domains")
        taken = [index for index in other._built if index not in self._built]
        for index in taken:
            # the lowers first, as build_piece: a reader that finds the piece finds them
            self._piece_lowers[index] = other._piece_lowers[index]
            self._built[index] = other._built[index]
        for index, count in other.currents_met.items():
            if index not in self._built:
                self.currents_met[index] = max(count, self.currents_met.get(index, 0))
        for index in taken:
            self.currents_met.pop(index, None)
        return len(taken)

    # ----------------------------------------------------------------- building
    def base_index(self, speed: float) -> int | None:
        """Index of the base piece holding ``speed`` (None above the table)."""
        if not 0.0 <= speed <= self.top_speed:
            return None
        return max(bisect.bisect_right(self._lowers, speed) - 1, 0)

    def is_built(self, index: int) -> bool:
        return index in self._built

    @property
    def built_count(self) -> int:
        """Base pieces built."""
        return len(self._built)

    def build_piece(self, index: int) -> None:
        """Build and certify base piece ``index`` (halving where needed); idempotent."""
        if index in self._built:
            return
        pieces = _certified_pieces(self.system, self.settings, *self.base_pieces[index],
                                   workers=self.workers)
        self._piece_lowers[index] = [p.lower for p in pieces]
        self._built[index] = pieces

    def build(self, speeds=None) -> None:
        """Build the pieces holding ``speeds`` (all pieces if None)."""
        if speeds is None:
            indices = range(len(self.base_pieces))
        else:
            indices = sorted({i for i in map(self.base_index, np.asarray(speeds, float).ravel()
                                             .tolist()) if i is not None})
        for index in indices:
            self.build_piece(index)

    @property
    def nbytes(self) -> int:
        """Memory held by the built pieces' coefficients [bytes]."""
        return sum(p.coefficients.nbytes for pieces in self._built.values() for p in pieces
                   if isinstance(p, _Piece))

    @property
    def uncertified_width(self) -> float:
        """Total width of the built pieces left to the direct computation [m/s]."""
        return sum(p.upper - p.lower for pieces in self._built.values() for p in pieces
                   if isinstance(p, _Uncertified))

    # --------------------------------------------------------------- answering
    def analyze(self, current_east: float, current_north: float = 0.0) -> Analysis | None:
        """The update :func:`.analysis.analyze` gives, from the table; None where the table
        cannot certify it (the caller computes directly).  Raises as ``analyze`` for an
        invalid current."""
        speed = check_current(current_east, current_north)
        piece = self._piece(speed)
        if piece is None:
            return None
        return _evaluate(self.system, self.settings, piece, float(current_east),
                         float(current_north), speed)

    def _piece(self, speed: float):
        index = self.base_index(speed)
        if index is None or index not in self._built or speed == self.top_speed:
            return None
        breakpoints = self.breakpoints
        near = bisect.bisect_left(breakpoints, speed)
        for breakpoint in breakpoints[max(near - 1, 0):near + 1]:
            if abs(speed - breakpoint) <= 1e-9 * breakpoint:
                return None
        pieces = self._built[index]
        piece = pieces[max(bisect.bisect_right(self._piece_lowers[index], speed) - 1, 0)]
        return piece if isinstance(piece, _Piece) else None


class TableOnDemand:
    """A :class:`SpeedTable` started and filled as the currents asked of it pay for it.

    Feed it the speeds about to be analysed (:meth:`demand`); it counts them and builds
    what :data:`PIECE_AFTER` makes due, so one rule serves every caller with many currents
    (:func:`.analysis.analyze_batch`, the bag replay).  The taut model never takes a table:
    its batches are vectorised already.

    Parameters
    ----------
    system : SystemParameters
    settings : AnalysisSettings
    table : SpeedTable, optional
        A table of this parameter set kept from before (:meth:`SpeedTable.from_arrays`):
        started already, its built pieces answer at once and the others are built by the
        rule.
    workers : map-like callable, optional
        How the table's direct computations are evaluated (:class:`SpeedTable`'s; it is
        given to ``table`` too).
    """

    def __init__(self, system: SystemParameters, settings: AnalysisSettings,
                 table: SpeedTable | None = None, workers: Callable = map) -> None:
        if table is not None and (table.system, table.settings) != (system, settings):
            raise ValueError("the table is for another system or settings")
        self.system, self.settings = system, settings
        self.workers = workers
        if table is not None:
            table.workers = workers
        self.table: SpeedTable | None = table
        """The table (None before :data:`PIECE_AFTER` currents, and for taut)."""
        self._seen = 0

    def demand(self, speeds) -> SpeedTable | None:
        """Count ``speeds`` [m/s]; start the table and build the pieces now due.

        Returns the table whose built pieces are to answer these speeds, or None.
        Raises InfeasibleSystemError, as SpeedTable, when it starts the table of a system
        with no taut equilibrium.
        """
        speeds = list(speeds)
        self._seen += len(speeds)
        if (self.table is None and self.settings.model != "taut"
                and self._seen >= PIECE_AFTER):
            self.table = SpeedTable(self.system, self.settings, self.workers)
        table = self.table
        if table is not None:
            met = table.currents_met
            for speed in speeds:
                index = table.base_index(speed)
                if index is not None and not table.is_built(index):
                    met[index] = met.get(index, 0) + 1
                    if met[index] >= PIECE_AFTER:
                        table.build_piece(index)
                        del met[index]
        return table


# ------------------------------------------------------------------- the domain
def _feasible(system: SystemParameters, speed: float) -> bool:
    try:
        solve_equilibrium(system, speed)
    except InfeasibleSystemError:
        return False
    return True


def _laydown_speed(system: SystemParameters) -> float:
    """Highest speed of the table: 10 m/s, or just below the speed that lays the cable down."""
    if _feasible(system, MAX_CURRENT_SPEED):
        return MAX_CURRENT_SPEED
    low, high = 0.0, MAX_CURRENT_SPEED
    while high - low > 1e-12 * high:
        middle = 0.5 * (low + high)
        low, high = (middle, high) if _feasible(system, middle) else (low, middle)
    return low * (1.0 - 1e-9)


def _solved_count(system, settings, speed) -> int:
    """The mode count the direct computation solves at ``speed`` (0 for taut: its roots
    do not depend on how many are solved)."""
    if settings.model == "taut":
        return 0
    equilibrium = solve_equilibrium(system, speed)
    modal = modal_parameters(system, equilibrium)
    sources = shedding_excitations(system, equilibrium, settings)
    return solved_mode_count(settings, _screen_mode_count(system, settings, equilibrium, modal,
                                                          sources))


def _count_changes(system, settings, top_speed, workers=map) -> list[float]:
    """Speeds where the solved mode count changes, to 1e-13 (a scan at _SCAN_STEP by
    ``workers``, then bisection)."""
    if settings.model == "taut":
        return []
    grid = np.append(np.arange(0.0, top_speed, _SCAN_STEP), top_speed).tolist()
    counts = list(workers(functools.partial(_solved_count, system, settings), grid))
    changes = []
    for (low, high), (before, after) in zip(zip(grid, grid[1:]), zip(counts, counts[1:])):
        if before == after:
            continue
        while high - low > 1e-13 * high:
            middle = 0.5 * (low + high)
            if _solved_count(system, settings, middle) == before:
                low = middle
            else:
                high = middle
        changes.append(high)
    return changes


# ------------------------------------------------------------------- sampling
@dataclass(frozen=True)
class _Sample:
    """What the direct computation gives at one speed, before the windows are chosen."""

    speed: float
    equilibrium: Equilibrium
    modal: ModalParameters
    deviations: tuple
    sources: tuple
    hz: tuple                 # all modes up to the piece's need, per family
    damping: tuple            # published modes
    shapes: tuple | None


def _sample(system, settings, speed, count, needed) -> _Sample:
    equilibrium = solve_equilibrium(system, speed)
    modal = modal_parameters(system, equilibrium)
    sources = shedding_excitations(system, equilibrium, settings)
    published = settings.mode_count
    if settings.model == "taut":
        size = max(needed, published)
        solver = _in_plane_roots(system.mass_ratio, -(-size // TABLE_STEP) * TABLE_STEP)
        numbers = np.arange(1, size + 1)
        scale = modal.frequency_scale
        hz = (solver(modal.lambda_squared, modal.strain, numbers) * scale,
              solver.out_of_plane[:size] * scale)
        damping = (_no_damping(published),) * 2
        shapes = None
    else:
        hz, damping, shapes = model_spectrum(system, settings, equilibrium,
                                             modal.frequency_scale, count)
        hz = tuple(_screened_spectrum(values, needed) for values in hz)
        damping = tuple(values[:published] for values in damping)
    return _Sample(speed, equilibrium, modal, closed_form_deviations(system, equilibrium),
                   sources, hz, damping, shapes)


def _needed_modes(system, settings, speed) -> int:
    """Modes per family the screen can need at ``speed`` (as the direct computation)."""
    equilibrium = solve_equilibrium(system, speed)
    modal = modal_parameters(system, equilibrium)
    sources = shedding_excitations(system, equilibrium, settings)
    if settings.model == "taut":
        highest = required_frequency(sources, settings.band) / modal.frequency_scale
        return max(settings.mode_count, int(highest / math.pi) + 6)
    return _screen_mode_count(system, settings, equilibrium, modal, sources)


def _excitations(settings, sources) -> list[tuple[int, float]]:
    """(family index, excitation [Hz]) of each source and direction, as the screen has them."""
    family_index = {"in_plane": 0, "out_of_plane": 1}
    return [(family_index[family], multiple * float(item.shedding_hz))
            for item in sources for _, family, multiple in DIRECTIONS]


def _windows(settings, samples) -> tuple:
    """1-based mode numbers per family that hold every band edge and excitation on the piece."""
    band = settings.band
    levels = [[], []]
    per_sample = [_excitations(settings, sample.sources) for sample in samples]
    for column in range(len(per_sample[0])):
        family = per_sample[0][column][0]
        values = np.array([row[column][1] for row in per_sample])
        for factor in (1.0 - band, 1.0, 1.0 + band):
            levels[family].append((factor * values.min() * (1.0 - _WINDOW_MARGIN),
                                   factor * values.max() * (1.0 + _WINDOW_MARGIN)))
    windows = []
    for family in (0, 1):
        chosen = set()
        for sample in samples:
            hz = sample.hz[family]
            for low, high in levels[family]:
                first = int(np.searchsorted(hz, low)) - _WINDOW_NEIGHBOURS
                last = int(np.searchsorted(hz, high)) + _WINDOW_NEIGHBOURS
                chosen.update(range(max(first, 0), min(last, len(hz) - 1) + 1))
        windows.append(np.array(sorted(chosen), dtype=int) + 1)
    return tuple(windows)


def _row(layout: _Layout, sample: _Sample, windows, published) -> np.ndarray:
    equilibrium = sample.equilibrium
    row = np.empty(layout.columns)
    put = layout.slices
    for name in ("tension", "angle", "curvature", "horizontal", "vertical"):
        row[put[name]] = getattr(equilibrium, name)
    row[put["buoy_drag"]] = equilibrium.buoy_drag
    row[put["angle_deviation"]], row[put["tension_deviation"]] = sample.deviations
    modal = sample.modal
    row[put["lambda_squared"]] = modal.lambda_squared
    row[put["strain"]] = modal.strain
    row[put["frequency_scale"]] = modal.frequency_scale
    row[put["normal_speed"]] = sample.sources[0].flow_speed
    for index, family in enumerate(("in_plane", "out_of_plane")):
        row[put[f"{family}_hz"]] = sample.hz[index][:published]
        row[put[f"{family}_damping"]] = sample.damping[index]
        row[put[f"{family}_window"]] = sample.hz[index][windows[index] - 1]
        if sample.shapes is not None:
            row[put[f"{family}_shapes"]] = sample.shapes[index].ravel()
    return row


def _chebyshev(x) -> np.ndarray:
    """T_0..T_{NODES-1} at x (rows)."""
    return np.cos(np.multiply.outer(np.arccos(np.clip(x, -1.0, 1.0)), np.arange(NODES)))


_NODE_X = np.cos(math.pi * (np.arange(NODES) + 0.5) / NODES)
_FIT = 2.0 / NODES * _chebyshev(_NODE_X).T
_FIT[0] *= 0.5


def _speeds(low, high, x, origin=None):
    """Speeds at ``x`` on a piece's variable (see :meth:`_Piece.x`)."""
    start, stop = _variable_range(low, high, origin)
    u = start + (stop - start) * 0.5 * (np.asarray(x) + 1.0)
    if origin is None:
        return u
    return origin + u * u if low >= origin else origin - u * u


def _aligned(samples):
    """The samples' mode shapes with signs that follow the first sample's (smooth in V)."""
    if samples[0].shapes is None:
        return samples
    reference = samples[0].shapes
    aligned = []
    for sample in samples:
        shapes = tuple(s * np.sign(np.sum(s * r, axis=1, keepdims=True) + 0.0)
                       for s, r in zip(sample.shapes, reference))
        aligned.append(_Sample(sample.speed, sample.equilibrium, sample.modal,
                               sample.deviations, sample.sources, sample.hz, sample.damping,
                               shapes))
    return aligned


def _fit(system, settings, low, high, origin=None, workers=map
         ) -> _Piece | _Crossing | None:
    """The certified piece on [low, high] (in the variable sqrt(|V - origin|) with an
    ``origin``), or where a damping ratio crosses critical damping between its nodes, or
    None if it misses the tolerance.

    The direct computation's rounding is measured (at the probes) only when the check
    points miss BUILD_TOLERANCE without it; a piece whose check points miss by far more
    than any rounding (``_FAR_MISS``) fails without it, and one whose damping ratios jump
    between its nodes fails on them alone: most pieces pass or fail on 21 direct updates
    or fewer instead of 26.  The samples of each of those three stages are computed by
    ``workers`` (see SpeedTable).
    """
    node_speeds = _speeds(low, high, _NODE_X, origin).tolist()
    check_speeds = _speeds(low, high, CHECK_POINTS, origin).tolist()
    count, needed = _levels(system, settings, low, high)
    sample_at = functools.partial(_sample, system, settings, count=count, needed=needed)
    try:
        samples = list(workers(sample_at, node_speeds))
        jump = _damping_jump(samples)
        if jump is not None:
            return jump or None
        samples += workers(sample_at, check_speeds)
    except InfeasibleSystemError:
        return None
    samples = _aligned(samples)
    windows = _windows(settings, samples)
    published = settings.mode_count
    shapes = samples[0].shapes
    layout = _Layout(len(samples[0].equilibrium.arc_length), published, windows,
                     (0, 0) if shapes is None else tuple(s.size for s in shapes))
    layout.arc_length = samples[0].equilibrium.arc_length
    rows = np.array([_row(layout, sample, windows, published) for sample in samples])
    nan = np.isnan(rows)
    nan_columns = nan.all(axis=0)
    if np.any(nan & ~nan_columns):        # a damping ratio that comes and goes
        return None
    rows[:, nan_columns] = 0.0
    nodes, checks = rows[:NODES], rows[NODES:]
    coefficients = _FIT @ nodes
    scale = np.maximum(np.abs(rows).max(axis=0) * 1e-6, layout.floor)
    error = np.abs(_chebyshev(CHECK_POINTS) @ coefficients - checks)
    allowed = BUILD_TOLERANCE * np.maximum(np.abs(checks), scale)
    rounding = np.zeros(layout.columns)
    if np.any(error > allowed):
        if np.any(error > _FAR_MISS * np.maximum(np.abs(rows).max(axis=0), layout.floor)):
            return None
        # each check point again a rounding step away (inwards, so inside the table): how
        # far the direct computation differs from itself there
        steps = [speed * _ROUNDING_STEP + _ROUNDING_STEP for speed in check_speeds]
        try:
            probes = list(workers(sample_at, [speed + step if speed + step <= high
                                              else speed - step
                                              for speed, step in zip(check_speeds, steps)]))
        except InfeasibleSystemError:
            return None
        probes = np.array([_row(layout, sample, windows, published)
                           for sample in _aligned(samples[:1] + probes)[1:]])
        if np.isnan(probes[:, ~nan_columns]).any():    # a damping ratio that comes and goes
            return None
        probes[:, nan_columns] = 0.0
        rounding = _ROUNDING_SAFETY * np.abs(probes - checks).max(axis=0)
        if np.any(error > allowed + rounding):
            return None
    windows_hz = np.concatenate([rows[:, layout.slices["in_plane_window"]],
                                 rows[:, layout.slices["out_of_plane_window"]]], axis=1)
    window_rounding = np.concatenate([rounding[layout.slices["in_plane_window"]],
                                      rounding[layout.slices["out_of_plane_window"]]])
    relative = window_rounding / np.maximum(np.abs(windows_hz).min(axis=0), 1e-300)
    margin = max(DECISION_MARGIN, 10.0 * float(relative.max(initial=0.0)))
    coefficients.flags.writeable = False
    return _Piece(low, high, coefficients, nan_columns, windows, margin, layout, origin)


def _damping_jump(samples) -> _Crossing | bool | None:
    """Where a published damping ratio jumps between the samples: a :class:`_Crossing`
    where one crosses critical damping (below 1 at one node, 1 or above at the next: its
    definition changes there, :func:`.full.full_modes`, from a complex pair's to a real
    root's with the undamped frequency); False where one is NaN at some samples and not at
    others; None where none jumps."""
    order = np.argsort([sample.speed for sample in samples])
    speeds = np.array([samples[i].speed for i in order])
    for family in (0, 1):
        ratios = np.array([samples[i].damping[family] for i in order])
        missing = np.isnan(ratios)
        if np.any(missing.any(axis=0) & ~missing.all(axis=0)):
            return False
        with np.errstate(invalid="ignore"):
            over = ratios >= 1.0
        for mode in np.flatnonzero(over.any(axis=0) & ~over.all(axis=0)):
            k = int(np.flatnonzero(over[1:, mode] != over[:-1, mode])[0])
            under_first = not over[k, mode]
            return _Crossing(family, int(mode),
                             float(speeds[k] if under_first else speeds[k + 1]),
                             float(speeds[k + 1] if under_first else speeds[k]))
    return None


def _certified_pieces(system, settings, low: float, high: float,
                      origin: float | None = None, workers: Callable = map) -> list:
    """[low, high] (fitted in sqrt(|V - origin|) if given) as certified pieces and the
    slivers left uncertified, in order: halved where a fit fails, split at a critical-damping
    speed or a step of the damping ratios; the fits' samples computed by ``workers``."""
    pieces = []
    pending = [(low, high, origin)]
    while pending:
        low, high, origin = pending.pop()
        piece = _fit(system, settings, low, high, origin, workers)
        if isinstance(piece, _Piece):
            pieces.append(piece)
        elif isinstance(piece, _Crossing) and high - low > CROSSING_MIN_WIDTH * high and (
                critical := _critical_speed(system, settings, piece)):
            # the overdamped side in the variable sqrt(|V - critical|); the underdamped side
            # is smooth there and keeps the piece's variable (a second crossing in an
            # overdamped piece: the first's sqrt is smooth away from its origin)
            upwards = piece.overdamped > piece.underdamped
            pending += _split(pieces, low, high, critical, critical,
                              (origin, critical) if upwards else (critical, origin))
        elif high - low <= MIN_WIDTH:
            pieces.append(_Uncertified(low, high))
        else:
            step = None
            if high - low <= JUMP_SEARCH_WIDTH:
                step = _damping_step(system, settings, low, high)
            if step is not None:
                pending += _split(pieces, low, high, *step, (origin, origin))
            else:
                middle = 0.5 * (low + high)
                pending += [(middle, high, origin), (low, middle, origin)]
    pieces.sort(key=lambda p: p.lower)
    return pieces


def _split(pieces: list, low: float, high: float, first: float, last: float,
           origins: tuple) -> list[tuple]:
    """[low, high] split around a jump between ``first`` and ``last``: CRITICAL_GAP either
    side goes to ``pieces`` as uncertified, the pending pieces below and above it (with
    ``origins``) are returned, in the order build_piece takes them."""
    below = max(low, first * (1.0 - CRITICAL_GAP))
    above = min(high, last * (1.0 + CRITICAL_GAP))
    pieces.append(_Uncertified(below, above))
    return [(start, stop, origin) for start, stop, origin in
            ((above, high, origins[1]), (low, below, origins[0])) if stop > start]


def _levels(system, settings, low, high) -> tuple[int, int]:
    """The solved mode count on [low, high] (a piece never straddles a change of it) and the
    modes the screen needs there, as :func:`_sample` takes them."""
    middle = 0.5 * (low + high)
    count = 0 if settings.model == "taut" else _solved_count(system, settings, middle)
    needed = max(_needed_modes(system, settings, speed) for speed in (low, middle, high))
    return count, max(needed, settings.mode_count)


def _damping_step(system, settings, low, high) -> tuple[float, float] | None:
    """Two speeds at most ``STEP_BRACKET`` apart (relative) between which the damping ratios
    jump, if they do on [low, high] (an overdamped mode's ratio steps where its real roots
    exchange their match to it, :func:`.full.full_modes`).  Bisection into the half whose
    ratios have the larger second difference: a step adds its size to its half's whatever
    the ratios' drift, which only adds its curvature (first differences would follow the
    fastest drifting ratio instead).  Once the stepping ratio's drift over a half is a
    hundredth of its step, its first differences point to the step alone, at one sample a
    halving instead of two.  None where the ratios are NaN or change smoothly."""
    count, needed = _levels(system, settings, low, high)

    def ratios(speed):
        at = np.concatenate(_sample(system, settings, speed, count, needed).damping)
        if np.isnan(at).any():
            raise _NoStep
        return at

    try:
        middle = 0.5 * (low + high)
        at_low, at_middle, at_high = ratios(low), ratios(middle), ratios(high)
        stepping = None     # the ratio that steps, once its drift is a hundredth of the step
        while high - low > STEP_BRACKET * high:
            if stepping is not None:
                # one sample a halving: the half where that ratio changes more
                middle = 0.5 * (low + high)
                at_middle = ratios(middle)
                if abs(at_middle[stepping] - at_low[stepping]) > \
                        abs(at_high[stepping] - at_middle[stepping]):
                    high, at_high = middle, at_middle
                else:
                    low, at_low = middle, at_middle
                continue
            lower, upper = 0.5 * (low + middle), 0.5 * (middle + high)
            at_lower, at_upper = ratios(lower), ratios(upper)
            below = np.abs(at_low - 2.0 * at_lower + at_middle)
            above = np.abs(at_middle - 2.0 * at_upper + at_high)
            if below.max() >= above.max():
                mode = int(np.argmax(below))
                drift = abs(at_high[mode] - at_middle[mode])    # over the half left out
                high, middle, at_high, at_middle = middle, lower, at_middle, at_lower
            else:
                mode = int(np.argmax(above))
                drift = abs(at_middle[mode] - at_low[mode])
                low, middle, at_low, at_middle = middle, upper, at_middle, at_upper
            if 100.0 * drift < max(below.max(), above.max()):
                stepping = mode
    except (InfeasibleSystemError, _NoStep):
        return None
    step = np.abs(at_high - at_low) / np.maximum(np.abs(at_low), 1e-6)
    return (low, high) if np.max(step) > _STEP_SIZE else None


class _NoStep(Exception):
    """A damping ratio is NaN: no step to look for (see _damping_step)."""


def _critical_speed(system, settings, crossing: _Crossing) -> float | None:
    """The speed where the crossing's damping ratio reaches critical damping, to a few
    units in the last place (bisection on the direct computation): the first overdamped
    speed found (None if a speed between has no equilibrium, which nodes either side of
    it that have one exclude)."""
    under, over = crossing.underdamped, crossing.overdamped
    count, needed = _levels(system, settings, min(under, over), max(under, over))
    while abs(over - under) > 4.0 * math.ulp(over):
        middle = 0.5 * (under + over)
        try:
            sample = _sample(system, settings, middle, count, needed)
        except InfeasibleSystemError:
            return None
        if sample.damping[crossing.family][crossing.mode] >= 1.0:
            over = middle
        else:
            under = middle
    return over


# ------------------------------------------------------------------ answering
def _evaluate(system, settings, piece, current_east, current_north, speed):
    """The analysis at ``speed`` from ``piece``, or None where a decision is too close."""
    at = piece.layout.slices
    x = piece.x(speed)
    values = np.dot(np.cos(_ORDERS * math.acos(min(max(x, -1.0), 1.0))), piece.coefficients)
    if piece.has_nan:
        values[piece.nan_columns] = np.nan
    values.flags.writeable = False           # and so are the views the analysis holds
    closed_form = closed_form_comparison(system, values[piece.layout.deviations].reshape(2, -1))
    if (abs(closed_form.angle_deviation - CLOSED_FORM_ANGLE_TOLERANCE) <= DECISION_MARGIN
            or abs(closed_form.tension_deviation - CLOSED_FORM_TENSION_TOLERANCE)
            <= DECISION_MARGIN):
        return None
    scalars = values[piece.layout.scalars].tolist()
    buoy_drag, lambda_squared, strain, frequency_scale, normal_speed = scalars
    cable, buoy = system.cable.diameter, system.buoy.diameter
    sources = (SheddingSource("cable", cable, normal_speed,
                              settings.strouhal_cable * normal_speed / cable),
               SheddingSource("buoy", buoy, speed, settings.strouhal_buoy * speed / buoy))
    shedding, margin = screen_with_margin(
        sources, settings.band,
        ModeFrequencies(piece.window_lists[0], values[at["in_plane_window"]].tolist()),
        ModeFrequencies(piece.window_lists[1], values[at["out_of_plane_window"]].tolist()))
    if margin <= piece.margin:
        return None
    tension, curvature = values[at["tension"]], values[at["curvature"]]
    equilibrium = frozen_instance(Equilibrium, {
        "speed": speed, "arc_length": piece.layout.arc_length, "tension": tension,
        "angle": values[at["angle"]], "curvature": curvature,
        "horizontal": values[at["horizontal"]], "vertical": values[at["vertical"]],
        "buoy_drag": buoy_drag})
    modal = frozen_instance(ModalParameters, {
        "tension": float(tension[-1]), "curvature": float(curvature[-1]),
        "lambda_squared": lambda_squared, "mass_ratio": system.mass_ratio, "strain": strain,
        "frequency_scale": frequency_scale})
    shapes = None
    if settings.model == "full":
        # up to sign (MAC, all they are used for, is blind to it): no normalisation to pay
        shapes = (values[at["in_plane_shapes"]].reshape(-1, 2 * SHAPE_POINTS),
                  values[at["out_of_plane_shapes"]].reshape(-1, SHAPE_POINTS))
        damping = values[at["in_plane_damping"]], values[at["out_of_plane_damping"]]
    else:
        damping = (_no_damping(settings.mode_count),) * 2
    return _analysis(system, settings, current_east, current_north, equilibrium, closed_form,
                     modal, values[at["in_plane_hz"]], values[at["out_of_plane_hz"]], shedding,
                     damping, shapes)


_ORDERS = np.arange(NODES, dtype=float)
