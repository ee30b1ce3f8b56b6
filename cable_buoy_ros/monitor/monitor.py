"""State and decisions of the ``mooring_monitor`` node, without ROS.

:class:`Monitor` is everything the node decides, as plain Python (no ``rclpy``
import), as nav2_simple_commander keeps its logic apart from the ``Node``.  For
each input it returns a :class:`Step`: the publications the input causes, in
order, as plain data (:class:`AnalysisOutput`, :class:`DiagnosticsOutput`), the
log lines, the values to mirror into the ROS parameters, and the analysis still
to compute (:class:`AnalysisRequest`).  The node (:mod:`cable_buoy_ros.ros`)
and the offline replay (:mod:`cable_buoy_ros.bags.replay`) only carry them out
-- through rclpy publishers, into a bag or CSV -- so their outputs are equal by
construction.

Inputs
------
:meth:`Monitor.on_current` (east, north [m/s], stamp [ns], node time [ns]):
    rejected (ERROR, previous outputs kept) unless both components are finite,
    the speed is <= :data:`MAX_CURRENT_SPEED` and the stamp within
    :data:`STAMP_RANGE_NS`; ignored when it differs from
    the current of the last analysis request by no more than the deadband
    (vector difference, m/s); otherwise an analysis is requested.  An unstamped
    current (stamp 0) takes the node time.
:meth:`Monitor.on_parameters_message` (a ``buoy_parameters`` YAML text) and
:meth:`Monitor.on_parameter_set` (a ROS parameter set, already validated by
:meth:`Monitor.check_parameter_set`):
    applied atomically on top of the current parameters; the whole update is
    rejected (nothing changes) if any value is unknown, of the wrong type, out
    of range, or if the result has no taut equilibrium at any current.  An
    accepted update that changes the model re-analyses the latest current.
:meth:`Monitor.on_tick` (node time): the periodic diagnostics.
:meth:`Monitor.on_clock_change` (node time): the node clock changed source or went
    back; the last current's age counts from then.
:meth:`Monitor.on_analysis` (a request and its :meth:`Monitor.compute` result):
    a result computed for parameters that have changed since is dropped (the
    change requested a new analysis), and so is one older than a result already
    taken (the node answers a current its fast path covers at once, while an
    older one may still be computing); a failure -- infeasible (the current lays
    the cable on the seabed) or numerical, whatever the reason -- is an ERROR
    naming it, and the last good analysis stays the published one.

The node computes requests on a worker thread (the executor stays free for
parameter services and diagnostics), keeping only the newest pending request,
except those its fast path answers at once (:meth:`Monitor.settle` with the
answer); the replay computes each at once (:meth:`Monitor.settle`).

Publications
------------
An analysis publishes the seven analysis outputs (:class:`AnalysisOutput`).
Diagnostics follow diagnostic_updater's rule: every tick (the node's timer,
``diagnostic_updater.period`` of the node clock; the replay ticks at whole
periods of the record's clock between inputs), and at once after any input
that changes the level or the message.  The status is named
``<fully qualified node name>: cable-buoy analysis`` with the ``mooring_id``
as hardware_id, so an aggregator tells a fleet's moorings apart.

Status levels (diagnostic_msgs/DiagnosticStatus): merged as
``diagnostic_updater.DiagnosticStatusWrapper.mergeSummary`` does -- the level is
the highest of the active conditions, the message joins the non-OK ones with
``"; "``, most severe first:

* STALE: no current yet, or none accepted for ``stale_timeout`` seconds
  (reception time, the node clock);
* ERROR: the latest current was rejected (until the next accepted current); the
  latest parameter input was rejected (until the next accepted one); the latest
  analysis failed (until one succeeds);
* WARN: the VIV warning is active, or a source sheds over several modes at once
  (strumming, with ``viv.warn_strumming`` and without ``viv.warn_multi_mode``);
* OK otherwise.

VIV warning hysteresis
----------------------
The physics screen classifies each shedding source in every analysis as
``lock_in``, ``multi_mode`` or ``clear``.  A current hovering at a band edge
would make that classification flicker, so the warning is a Schmitt trigger
with a debounce, counted in analyses (not time, so offline replay matches):

* **raise** at once (safety first) on an analysis in which any assessment is
  classified ``lock_in`` -- or ``multi_mode`` when ``warn_multi_mode`` is set.
  The (source, direction) pairs that raised it are remembered.
* An analysis **holds** the warning if it would raise it, or if a remembered
  (source, direction) pair still has its nearest mode inside the lock-in band
  widened by ``margin`` (default 25 %): ``|f_nearest - f_e| <= band * (1 +
  margin) * f_e``, the physics core's band test with the wider half-width --
  the hysteresis band of the trigger -- and that pair is not ``multi_mode``
  (unless ``warn_multi_mode``): a cable pair that moved on to its dense high
  modes always has one mode near the excitation.
* With the ``full`` model a pair follows the **physical mode** that raised it,
  not a place in the list by frequency: every analysis carries the shapes of
  the published modes, and :func:`cable_buoy_ros.physics.track_modes` (modal
  assurance against the previous analysis's shapes) keeps each mode's identity
  number through curve veering, where two modes exchange their numbers by
  frequency.  Such a pair holds while *that* mode (wherever it now is in the
  list) is inside the widened band; the other models, and modes above the
  published ones, have no shapes and hold by the nearest mode as above.
* **clear** after ``clear_after`` (default 3) consecutive analyses that do not
  hold it.  A hold resets the count; a raise while active adds its pairs.

Failed analyses and deadband-ignored currents do not count.  Under an input
storm the node coalesces currents (only the latest is analysed), so a replay
that analyses every message may clear after fewer wall-clock seconds; the
decisions per analysis are identical.
"""

from __future__ import annotations

import difflib
import enum
import math
from dataclasses import dataclass, field
from typing import Any, Callable, Mapping

import numpy as np

from cable_buoy_ros import physics
from cable_buoy_ros.monitor.cdr import compass_bearing
from cable_buoy_ros.monitor.params_file import parameters_from_yaml
from cable_buoy_ros.monitor.threads import DEFAULT_BLAS_THREADS
from cable_buoy_ros.physics import (
    MAX_CURRENT_SPEED,
    AnalysisSettings,
    ParameterSpec,
    InfeasibleSystemError,
    ParameterError,
    SystemParameters,
    check_current,
    settings_from_mapping,
    system_from_mapping,
    to_mapping,
)

__all__ = [
    "MAX_CURRENT_SPEED",
    "TASK_NAME",
    "AnalysisRequest",
    "AnalysisFailure",
    "AnalysisOutput",
    "DiagnosticsOutput",
    "LogLine",
    "Step",
    "DEFAULT_DEADBAND",
    "DEFAULT_STALE_TIMEOUT",
    "DEFAULT_VIV_MARGIN",
    "DEFAULT_VIV_CLEAR_AFTER",
    "OPTION_SPECS",
    "Level",
    "Status",
    "Update",
    "ParameterUpdate",
    "VivWarning",
    "VivHysteresis",
    "Monitor",
    "STANDARD_OVERRIDES",
    "NodeParameters",
    "split_node_parameters",
    "check_node_parameters",
    "unknown_parameter_error",
]

DEFAULT_DEADBAND = 0.005
DEFAULT_STALE_TIMEOUT = 10.0
DEFAULT_VIV_MARGIN = 0.25
DEFAULT_VIV_CLEAR_AFTER = 3
DEFAULT_DIAGNOSTIC_PERIOD = 1.0
TASK_NAME = "cable-buoy analysis"
"""The diagnostic task: the status is named ``<fully qualified node name>: <task>``."""

_NS = 1_000_000_000

STAMP_RANGE_NS = (-2**31 * _NS, 2**31 * _NS - 1)
"""The stamps builtin_interfaces/Time holds (int32 seconds, nanoseconds below 1e9 once
carried over): a current stamped outside them is rejected, its outputs could not carry
its stamp (sec 2147483647 with nanosec 1e9 or more is one)."""


def _check_stamp(stamp_ns: int) -> None:
    if not STAMP_RANGE_NS[0] <= stamp_ns <= STAMP_RANGE_NS[1]:
        raise ParameterError(f"stamp {stamp_ns // _NS} s + {stamp_ns % _NS} ns is outside "
                             "the int32 seconds of builtin_interfaces/Time")


OPTION_SPECS: dict[str, ParameterSpec] = {
    spec.name: spec
    for spec in (
        ParameterSpec("current.deadband", DEFAULT_DEADBAND, "m/s",
                      "A current closer than this (vector difference) to the current of the "
                      "last analysis is not re-analysed", 0.0, 1.0),
        ParameterSpec("stale_timeout", DEFAULT_STALE_TIMEOUT, "s",
                      "Diagnostics go STALE when no current was accepted for this long "
                      "(node clock)", 0.0, 86400.0, exclusive_minimum=True),
        ParameterSpec("viv.warn_multi_mode", False, "",
                      "Also raise the VIV warning for multi-mode (several modes in band) "
                      "excitation, not only single-mode lock-in", kind="bool"),
        ParameterSpec("viv.warn_strumming", True, "",
                      "WARN while a source sheds over several modes at once (cable strumming), "
                      "as its own condition beside the lock-in warning", kind="bool"),
        ParameterSpec("fast_path", True, "",
                      "Answer from the fast path (a table over current speed, prepared in "
                      "the background) wherever it certifies the answer; false: always the "
                      "direct computation", kind="bool"),
        ParameterSpec("table_store", "", "",
                      "Directory where the fast path's tables are kept between runs, a file "
                      "per parameter set and code version: a restart, or a replay, loads "
                      "the pieces built before instead of building them again; empty: not "
                      "kept", kind="path"),
        ParameterSpec("blas_threads", DEFAULT_BLAS_THREADS, "",
                      "BLAS threads of the computation; 0 = the library's default (one per "
                      "core). One thread is faster for these small matrices and "
                      "bit-reproducible", 0, 256, kind="int"),
        ParameterSpec("diagnostic_updater.period", DEFAULT_DIAGNOSTIC_PERIOD, "s",
                      "Period of the diagnostics (node clock); a change of level or message "
                      "is published at once", 0.0, 3600.0, exclusive_minimum=True),
        ParameterSpec("mooring_id", "", "",
                      "Hardware id of the diagnostic status, to group a fleet by mooring; "
                      "empty: the namespace ('mooring' in the root namespace)", kind="name"),
        ParameterSpec("frame_id", "", "",
                      "Frame of the published geometry, ENU with the anchor at the origin; "
                      "empty: '<namespace>/anchor' ('anchor' in the root namespace)",
                      kind="name"),
    )
}


STANDARD_OVERRIDES = ("use_sim_time", "qos_overrides.", "start_type_description_service")
"""Prefixes of parameters rcl accepts for any node (neither kept nor reported as unknown)."""


@dataclass(frozen=True)
class NodeParameters:
    """A params-file mapping sorted the way the node sorts it."""

    model: dict        # physics PARAMETER_SPECS names
    options: dict      # OPTION_SPECS names
    unknown: tuple     # anything else: a start-up error (see unknown_parameter_error)


def split_node_parameters(mapping: Mapping[str, Any]) -> NodeParameters:
    """Sort a flat params mapping into model inputs, monitor options and unknown names."""
    model, options, unknown = {}, {}, []
    for name, value in mapping.items():
        if name in physics.PARAMETER_SPECS:
            model[name] = value
        elif name in OPTION_SPECS:
            options[name] = value
        elif not name.startswith(STANDARD_OVERRIDES):
            unknown.append(name)
    return NodeParameters(model, options, tuple(unknown))


def unknown_parameter_error(names) -> ParameterError:
    """The one-line error for unknown parameter names, each with the nearest valid name."""
    known = list(physics.PARAMETER_SPECS) + list(OPTION_SPECS)
    described = []
    for name in names:
        nearest = difflib.get_close_matches(str(name), known, n=1, cutoff=0.6)
        described.append(f"{name}" + (f" (did you mean {nearest[0]}?)" if nearest else ""))
    return ParameterError(f"unknown parameter(s): {', '.join(described)}")


def check_node_parameters(mapping: Mapping[str, Any]) -> NodeParameters:
    """:func:`split_node_parameters`, with unknown names an error (the node and the CLI)."""
    split = split_node_parameters(mapping)
    if split.unknown:
        raise unknown_parameter_error(split.unknown)
    return split


class Level(enum.IntEnum):
    """diagnostic_msgs/DiagnosticStatus levels."""

    OK = 0
    WARN = 1
    ERROR = 2
    STALE = 3


@dataclass(frozen=True)
class Status:
    """A diagnostic status as plain data: level, one-line message, ordered key/values."""

    level: Level
    message: str
    values: tuple[tuple[str, str], ...]

    def value(self, key: str) -> str:
        for k, v in self.values:
            if k == key:
                return v
        raise KeyError(key)


@dataclass(frozen=True)
class VivWarning:
    """What the VIV warning state machine decided for one analysis."""

    active: bool
    event: str | None  # 'raised' | 'cleared' | None
    quiet_count: int
    triggers: tuple  # SheddingAssessments of this analysis that raise/hold the warning


@dataclass(frozen=True)
class Update:
    """Outcome of one analysis attempt (or of a rejected current).

    ``outcome`` is ``'ok'`` (``analysis`` is new and is published),
    ``'rejected'`` (the current was invalid: nothing changed but the error) or
    ``'failed'`` (the analysis failed, infeasible or numerically; the previous
    analysis stays published).
    ``stamp_ns`` is the stamp of the current the analysis is for.
    """

    cause: str  # 'current' | 'parameters'
    outcome: str
    stamp_ns: int
    current: tuple[float, float]
    analysis: Any = None
    system: SystemParameters | None = None
    settings: AnalysisSettings | None = None
    error: str | None = None
    viv: VivWarning | None = None

    @property
    def ok(self) -> bool:
        return self.outcome == "ok"


@dataclass(frozen=True)
class ParameterUpdate:
    """Outcome of a parameter input.

    ``changed`` maps each dotted name whose value changed to its new (converted)
    value; ``source`` names the input (``buoy_parameters`` or ``parameter set``).
    """

    accepted: bool
    changed: dict = field(default_factory=dict)
    error: str | None = None
    source: str = "buoy_parameters"


@dataclass(frozen=True)
class AnalysisRequest:
    """An analysis the monitor needs: compute it with :meth:`Monitor.compute` (pure, any
    thread) and give the result to :meth:`Monitor.on_analysis`."""

    cause: str          # 'current' | 'parameters'
    stamp_ns: int       # stamp of the current
    current: tuple[float, float]
    system: SystemParameters
    settings: AnalysisSettings
    generation: int     # of the parameters it was requested with
    sequence: int       # requests made before it, by this monitor


@dataclass(frozen=True)
class AnalysisFailure:
    """Why an analysis could not be made (one line)."""

    reason: str


@dataclass(frozen=True)
class AnalysisOutput:
    """The seven analysis outputs of one analysis (``~/in_plane_frequencies``, ...)."""

    analysis: Any
    stamp_ns: int
    frame_id: str


@dataclass(frozen=True)
class DiagnosticsOutput:
    """One ``/diagnostics`` message: a status stamped with the node clock."""

    stamp_ns: int
    name: str
    hardware_id: str
    status: "Status"


@dataclass(frozen=True)
class LogLine:
    """A log line for the node: ``key`` throttles it (None: always), ``force`` overrides."""

    severity: str       # 'info' | 'warn' | 'error'
    text: str
    key: str | None = None
    force: bool = False


@dataclass(frozen=True)
class Step:
    """What one input causes: publications in order, logs, values to mirror into the ROS
    parameters, the analysis still to compute, and the outcomes (CSV rows, tests)."""

    publications: tuple = ()
    logs: tuple = ()
    mirror: dict = field(default_factory=dict)
    request: AnalysisRequest | None = None
    update: Update | None = None
    parameters: ParameterUpdate | None = None

    def then(self, later: "Step") -> "Step":
        """This step followed by ``later`` (a settled analysis)."""
        return Step(self.publications + later.publications, self.logs + later.logs,
                    {**self.mirror, **later.mirror}, later.request,
                    later.update or self.update, self.parameters or later.parameters)


class VivHysteresis:
    """The VIV warning trigger (see "VIV warning hysteresis" in the module docstring).

    Feed it the shedding assessments of each successful analysis with
    :meth:`step`; assessments need ``source``, ``direction``, ``mode_family``,
    ``classification``, ``excitation_hz``, ``nearest_mode`` and ``nearest_hz``.
    ``keys`` maps each (source, direction) pair that raised the warning to the
    identity number of the mode it follows, None where it has none.
    """

    def __init__(self, margin: float = DEFAULT_VIV_MARGIN,
                 clear_after: int = DEFAULT_VIV_CLEAR_AFTER) -> None:
        if not (math.isfinite(margin) and margin >= 0.0):
            raise ValueError(f"viv margin = {margin!r} must be finite and >= 0")
        if isinstance(clear_after, bool) or int(clear_after) != clear_after or clear_after < 1:
            raise ValueError(f"viv clear_after = {clear_after!r} must be an integer >= 1")
        self.margin = float(margin)
        self.clear_after = int(clear_after)
        self.active = False
        self.keys: dict = {}
        self.quiet_count = 0
        self.triggers: tuple = ()

    @staticmethod
    def raises(assessment, warn_multi_mode: bool) -> bool:
        return assessment.classification == "lock_in" or (
            warn_multi_mode and assessment.classification == "multi_mode")

    def step(self, assessments, band: float, warn_multi_mode: bool = False,
             identities: Mapping[str, tuple] | None = None) -> VivWarning:
        """Advance by one analysis; return the decision.

        ``identities`` maps a mode family to ``(ids, hz)``: the identity numbers of its
        lowest modes (by frequency, as :func:`cable_buoy_ros.physics.track_modes` gives
        them) and their frequencies [Hz]; None (or a family left out) where the model
        gives no shapes.
        """
        identities = identities or {}
        wide = band * (1.0 + self.margin)
        raising = tuple(a for a in assessments if self.raises(a, warn_multi_mode))
        event = None
        if raising:
            if not self.active:
                event = "raised"
                self.keys = {}
            self.active = True
            for a in raising:
                self.keys[a.source, a.direction] = _identity(identities, a)
            self.quiet_count = 0
            self.triggers = raising
        elif self.active:
            # A pair now exciting several modes holds only if multi-mode warns: the dense
            # cable modes always have one within the widened band, which would hold forever.
            holding = tuple(a for a in assessments
                            if (a.source, a.direction) in self.keys and a.excitation_hz > 0.0
                            and (warn_multi_mode or a.classification != "multi_mode")
                            and abs(_followed_hz(self.keys[a.source, a.direction], identities,
                                                 a) - a.excitation_hz)
                            <= wide * a.excitation_hz)
            if holding:
                self.quiet_count = 0
                self.triggers = holding
            else:
                self.quiet_count += 1
                self.triggers = ()
                if self.quiet_count >= self.clear_after:
                    self.active = False
                    self.keys = {}
                    self.quiet_count = 0
                    event = "cleared"
        else:
            self.triggers = ()
        return VivWarning(self.active, event, self.quiet_count, self.triggers)


def _identity(identities, assessment):
    """Identity number of the assessment's nearest mode, None if its family has none."""
    ids = identities.get(assessment.mode_family)
    if ids is None or assessment.nearest_mode > len(ids[0]):
        return None
    return int(ids[0][assessment.nearest_mode - 1])


def _followed_hz(identity, identities, assessment) -> float:
    """Frequency of the mode a pair follows: the mode of that identity (NaN -- no hold --
    when it is no longer among the tracked ones), or the nearest mode if it has none."""
    if identity is None:
        return assessment.nearest_hz
    ids, hz = identities.get(assessment.mode_family, ((), ()))
    for mode_id, frequency in zip(ids, hz):
        if mode_id == identity:
            return frequency
    return math.nan


_fmt = "%.6g".__mod__   # a number's status text; bound, so formatting costs no Python call


def _fmt_list(values) -> str:
    return ", ".join(map(_fmt, values))


def _describe_assessment(a) -> str:
    band = (f", modes {a.band_modes[0]}-{a.band_modes[-1]} in band"
            if len(a.band_modes) > 1 else "")
    return (f"{a.source} {a.direction.replace('_', '-')} shedding f_s {a.shedding_hz:.4g} Hz "
            f"(excitation {a.excitation_hz:.4g} Hz) vs {a.mode_family.replace('_', '-')} mode "
            f"{a.nearest_mode} f_n {a.nearest_hz:.4g} Hz (ratio {a.frequency_ratio:.3f}, "
            f"reduced velocity {a.reduced_velocity:.3g}, {a.classification}{band})")


class Monitor:
    """Mooring monitor state; see the module docstring for the rules.

    ``parameters`` is the initial dotted mapping (physics names, applied on
    Table 1; unknown names raise ParameterError), ``options`` the monitor
    options of :data:`OPTION_SPECS`.  ``node_name`` and ``namespace`` are the
    node's (they name the diagnostic status and derive ``mooring_id`` and
    ``frame_id`` when those are empty).  An invalid or statically infeasible
    initial configuration raises (ParameterError / InfeasibleSystemError):
    there is no "last good" state to fall back on.

    ``analyze`` is the computation behind every analysis, with the signature
    and errors of :func:`cable_buoy_ros.physics.analyze` (the default); the
    offline replay passes one that answers from batches computed ahead
    (:func:`cable_buoy_ros.physics.analyze_batch`), the node the fast path
    (:class:`cable_buoy_ros.monitor.fast_path.FastPathAnalyzer`), so the
    decisions here stay the single copy.  If it has a ``status_values()``
    method, its (key, value) pairs join the diagnostic status.
    """

    def __init__(self, parameters: Mapping[str, Any] | None = None,
                 options: Mapping[str, Any] | None = None, *,
                 node_name: str = "mooring_monitor", namespace: str = "",
                 viv_margin: float = DEFAULT_VIV_MARGIN,
                 viv_clear_after: int = DEFAULT_VIV_CLEAR_AFTER,
                 start_ns: int = 0,
                 analyze: Callable[..., "physics.Analysis"] = physics.analyze) -> None:
        self._analyze = analyze
        system, settings = self.check_parameters(parameters or {}, base=(None, None))
        self._system: SystemParameters = system
        self._settings: AnalysisSettings = settings
        self._generation = 0
        self._requests = 0              # AnalysisRequest.sequence of the next one
        self._settled = -1              # sequence of the last result taken
        self._namespace = namespace.strip("/")
        parts = [p for p in self._namespace.split("/") if p]
        self.status_name = "/" + "/".join(parts + [node_name]) + ": " + TASK_NAME
        self._options = {name: spec.default for name, spec in OPTION_SPECS.items()}
        self.configure(options or {})
        self._start_ns = int(start_ns)
        # latest accepted current (None before the first) and its times
        self._current: tuple[float, float] | None = None
        self._current_stamp_ns = 0
        self._received_ns: int | None = None
        # last good analysis and what produced it
        self._analysis = None
        # (identity numbers, shapes) of the published modes per family (see track_modes)
        self._mode_tracks: dict[str, tuple] = {}
        self._analysis_stamp_ns = 0
        self._analysis_system: SystemParameters | None = None
        # errors (None = fine)
        self._current_error: str | None = None
        self._parameter_error: str | None = None
        self._analysis_error: str | None = None
        self._viv = VivHysteresis(viv_margin, viv_clear_after)
        # (level, message) of the last published diagnostics: a change publishes at once
        self._published_headline: tuple | None = None
        # status text, kept with the objects it was built from (see _configuration_values)
        self._configuration_text: tuple | None = None
        self._analysis_text: tuple | None = None
        self._trigger_description: tuple | None = None
        self._headline_kept: tuple | None = None    # see _headline
        self._strumming_kept: tuple | None = None
        self.include_status_values = True
        """False: the diagnostics published carry level and message but no key/values (a
        CSV-only replay counts them and never encodes them; the message and level decide
        when the next one is published, so they are still made)."""
        self.counts = {"analyses": 0, "analyses_failed": 0, "analyses_dropped": 0,
                       "deadband_skipped": 0, "currents_rejected": 0,
                       "parameters_rejected": 0, "parameter_updates": 0}

    # ------------------------------------------------------------------ options
    def configure(self, options: Mapping[str, Any]) -> dict:
        """Validate and apply monitor options (all or nothing); return the changed ones."""
        new = self.check_options(options)
        changed = {k: v for k, v in new.items() if self._options[k] != v}
        self._options = new
        return changed

    def check_options(self, options: Mapping[str, Any]) -> dict:
        """All options with ``options`` applied (ParameterError naming a bad one)."""
        if not isinstance(options, Mapping):
            raise ParameterError("options must be a mapping of names to values")
        new = dict(self._options)
        for name, value in options.items():
            spec = OPTION_SPECS.get(name)
            if spec is None:
                raise unknown_parameter_error([name])
            new[name] = spec.validate(value)
        return new

    @property
    def deadband(self) -> float:
        return self._options["current.deadband"]

    @property
    def stale_timeout(self) -> float:
        return self._options["stale_timeout"]

    @property
    def warn_multi_mode(self) -> bool:
        return self._options["viv.warn_multi_mode"]

    @property
    def warn_strumming(self) -> bool:
        return self._options["viv.warn_strumming"]

    @property
    def blas_threads(self) -> int:
        return self._options["blas_threads"]

    @property
    def fast_path(self) -> bool:
        return self._options["fast_path"]

    @property
    def table_store(self) -> str:
        """Directory of the kept fast-path tables ("" = not kept)."""
        return self._options["table_store"]

    @property
    def diagnostic_period(self) -> float:
        """Seconds between periodic diagnostics (node clock)."""
        return self._options["diagnostic_updater.period"]

    @property
    def mooring_id(self) -> str:
        """Hardware id of the status: the option, else the namespace (else 'mooring')."""
        return self._options["mooring_id"] or self._namespace or "mooring"

    @property
    def frame_id(self) -> str:
        """Frame of the geometry: the option, else '<namespace>/anchor' (else 'anchor')."""
        return self._options["frame_id"] or "/".join(
            [p for p in self._namespace.split("/") if p] + ["anchor"])

    # ------------------------------------------------------------- read access
    @property
    def system(self) -> SystemParameters:
        return self._system

    @property
    def settings(self) -> AnalysisSettings:
        return self._settings

    @property
    def current(self) -> tuple[float, float] | None:
        """Latest accepted current (east, north) [m/s], or None."""
        return self._current

    @property
    def analysis(self):
        """Last good Analysis (or None)."""
        return self._analysis

    @property
    def analysis_stamp_ns(self) -> int:
        return self._analysis_stamp_ns

    @property
    def analysis_system(self) -> SystemParameters | None:
        """The parameters the last good analysis was computed with."""
        return self._analysis_system

    @property
    def mode_identities(self) -> dict[str, np.ndarray]:
        """Identity numbers of the published modes with shapes, by frequency, per family
        (see "VIV warning hysteresis"); empty for models without shapes."""
        return {family: ids for family, (ids, _) in self._mode_tracks.items()}

    @property
    def viv(self) -> "VivHysteresis":
        """The VIV warning state machine."""
        return self._viv

    @property
    def viv_active(self) -> bool:
        return self._viv.active

    @property
    def current_error(self) -> str | None:
        """Reason the latest current was rejected, or None."""
        return self._current_error

    def parameter_mapping(self) -> dict:
        """Dotted mapping of the current physics parameters and settings."""
        return to_mapping(self._system, self._settings)

    # ------------------------------------------------------------------ inputs
    def on_current(self, east: Any, north: Any, stamp_ns: int, now_ns: int) -> Step:
        """A current received at node time ``now_ns`` (stamp 0: stamped ``now_ns``)."""
        stamp_ns = int(stamp_ns) or int(now_ns)
        try:
            check_current(east, north)
            _check_stamp(stamp_ns)
        except ParameterError as exc:
            self._current_error = f"current rejected: {exc}"
            self.counts["currents_rejected"] += 1
            update = Update("current", "rejected", stamp_ns, (east, north),
                            error=self._current_error, system=self._system,
                            settings=self._settings)
            return self._step(now_ns, update=update,
                              logs=(LogLine("warn", self._current_error, "rejected"),))
        e, n = float(east), float(north)
        self._current_error = None
        self._received_ns = int(now_ns)
        if self._within_deadband(e, n, self._current):
            self.counts["deadband_skipped"] += 1
            return self._step(now_ns)
        self._current = (e, n)
        self._current_stamp_ns = stamp_ns
        return self._step(now_ns, request=self._request("current"))

    def _within_deadband(self, east: float, north: float, last) -> bool:
        return last is not None and math.hypot(east - last[0], north - last[1]) <= self.deadband

    def currents_to_analyse(self, currents) -> list[tuple[float, float]]:
        """Of ``currents`` (east, north) about to arrive in this order, with no parameter
        change between them, those :meth:`on_current` will analyse: valid, and out of the
        deadband of the last one taken.  The replay computes only these ahead."""
        last, taken = self._current, []
        for east, north in currents:
            try:
                check_current(east, north)
            except ParameterError:
                continue
            current = (float(east), float(north))
            if not self._within_deadband(*current, last):
                taken.append(current)
                last = current
        return taken

    def on_parameters_message(self, text: str, now_ns: int) -> Step:
        """A ``buoy_parameters`` message: YAML parsed as rcl would, then applied atomically."""
        try:
            mapping = parameters_from_yaml(text)
            system, settings = self.check_parameters(mapping)
        except (ParameterError, InfeasibleSystemError) as exc:
            return self._reject_parameters(str(exc), "buoy_parameters", now_ns)
        return self._apply_parameters(system, settings, {}, "buoy_parameters", now_ns)

    def check_parameter_set(self, mapping: Mapping[str, Any]):
        """Validate a ROS parameter set (model inputs and options) without applying it.

        Returns the (system, settings, options) it would give; ParameterError /
        InfeasibleSystemError with the one-line reason.
        """
        bad = [key for key in mapping if not isinstance(key, str)]
        if bad:
            raise ParameterError(f"parameter name {bad[0]!r} is not a string")
        split = check_node_parameters(mapping)
        return (*self.check_parameters(split.model), self.check_options(split.options))

    def on_parameter_set(self, mapping: Mapping[str, Any], now_ns: int) -> Step:
        """A ROS parameter set (``ros2 param set``), applied atomically."""
        try:
            system, settings, options = self.check_parameter_set(mapping)
        except (ParameterError, InfeasibleSystemError) as exc:
            return self._reject_parameters(str(exc), "parameter set", now_ns)
        return self._apply_parameters(system, settings, options, "parameter set", now_ns)

    def on_tick(self, now_ns: int) -> Step:
        """The periodic diagnostics (the node's timer, the replay's record clock)."""
        return Step(publications=(self._diagnostics(now_ns),))

    def on_clock_change(self, now_ns: int) -> Step:
        """The node clock changed source (``use_sim_time`` switched) or went back (a
        record played again): a reception time on the old clock says nothing on the new
        one, so the last current's age counts from ``now_ns``; the status is published."""
        if self._received_ns is not None:
            self._received_ns = int(now_ns)
        return Step(publications=(self._diagnostics(now_ns),))

    def compute(self, request: AnalysisRequest):
        """The Analysis of ``request``, or an :class:`AnalysisFailure` naming the reason.

        Pure (reads only the request), so the node runs it on a worker thread.  Any
        failure is caught: an infeasible current, and a numerical error too -- the
        monitor must report it and keep its last good outputs, never die of it.
        """
        east, north = request.current
        try:
            return self._analyze(request.system, east, north, request.settings)
        except (InfeasibleSystemError, ParameterError) as exc:
            reason = str(exc)
        except Exception as exc:  # noqa: BLE001 -- see the docstring
            reason = f"numerical failure ({type(exc).__name__}: {exc})"
        return AnalysisFailure(f"analysis failed at current ({east:.4g}, {north:.4g}) m/s: "
                               f"{reason}")

    def on_analysis(self, request: AnalysisRequest, result, now_ns: int) -> Step:
        """The result of :meth:`compute` for ``request``: published, or dropped if the
        parameters changed since it was requested (they requested a new analysis) or the
        result of a later request was taken first."""
        if request.generation != self._generation or request.sequence < self._settled:
            self.counts["analyses_dropped"] += 1
            return Step()
        self._settled = request.sequence
        if isinstance(result, AnalysisFailure):
            self._analysis_error = result.reason
            self.counts["analyses_failed"] += 1
            update = Update(request.cause, "failed", request.stamp_ns, request.current,
                            error=result.reason, system=request.system,
                            settings=request.settings)
            return self._step(now_ns, update=update,
                              logs=(LogLine("warn", result.reason, "failed"),))
        self._analysis = result
        self._analysis_stamp_ns = request.stamp_ns
        self._analysis_system = request.system
        self._analysis_error = None
        self.counts["analyses"] += 1
        viv = self._viv.step(result.shedding, request.settings.band, self.warn_multi_mode,
                             self._track_modes(result))
        update = Update(request.cause, "ok", request.stamp_ns, request.current,
                        analysis=result, system=request.system, settings=request.settings,
                        viv=viv)
        logs = ()
        if viv.event == "cleared":
            logs = (LogLine("info", "VIV warning cleared"),)
        elif viv.active and viv.triggers:
            logs = (LogLine("warn", self._headline(now_ns)[1], "viv", viv.event == "raised"),)
        return self._step(now_ns, update=update, logs=logs,
                          outputs=(AnalysisOutput(result, request.stamp_ns, self.frame_id),))

    def _track_modes(self, analysis) -> dict[str, tuple]:
        """Identity numbers and frequencies of the analysis's modes with shapes, per family,
        carried over from the previous analysis (new numbers when there was none)."""
        if analysis.mode_shapes is None:
            self._mode_tracks = {}
            return {}
        tracks, identities = {}, {}
        for family, shapes, hz in zip(("in_plane", "out_of_plane"), analysis.mode_shapes,
                                      (analysis.in_plane_hz, analysis.out_of_plane_hz)):
            previous = self._mode_tracks.get(family)
            if previous is not None and previous[1].shape[1] == shapes.shape[1]:
                ids = physics.track_modes(previous[0], previous[1], shapes)
            else:
                ids = np.arange(1, len(shapes) + 1)
            tracks[family] = ids, shapes
            identities[family] = ids, hz[:len(ids)]
        self._mode_tracks = tracks
        return identities

    def settle(self, step: Step, now_ns: int, result=None) -> Step:
        """``step`` with its analysis request computed at once (or answered by ``result``,
        an Analysis already made for it) and handed back: the replay, the tests, and the
        node's fast-path answers; the node computes the others on a worker thread."""
        if step.request is None:
            return step
        if result is None:
            result = self.compute(step.request)
        return step.then(self.on_analysis(step.request, result, now_ns))

    # -------------------------------------------------------------- parameters
    def check_parameters(self, mapping: Mapping[str, Any], base=None
                         ) -> tuple[SystemParameters, AnalysisSettings]:
        """Validate ``mapping`` on top of ``base`` (default: the current parameters).

        Returns the (system, settings) it would produce, changes nothing.
        Raises ParameterError (unknown name, type, range, NaN) or
        InfeasibleSystemError (no taut equilibrium at any current).
        """
        if not isinstance(mapping, Mapping):
            raise ParameterError(
                f"parameters must be a mapping of names to values, not {type(mapping).__name__}")
        for key in mapping:
            if not isinstance(key, str):
                raise ParameterError(f"parameter name {key!r} is not a string")
        options = [key for key in mapping if key in OPTION_SPECS]
        if options:
            kind = "is a node option" if len(options) == 1 else "are node options"
            raise ParameterError(f"{', '.join(options)} {kind}: set as ROS parameters, not "
                                 "by a buoy_parameters message")
        unknown = [key for key in mapping if key not in physics.PARAMETER_SPECS]
        if unknown:
            raise unknown_parameter_error(unknown)
        base_system, base_settings = base if base is not None else (self._system, self._settings)
        try:
            system = system_from_mapping(mapping, base=base_system)
            settings = settings_from_mapping(mapping, base=base_settings)
        except (TypeError, AttributeError) as exc:  # defensive: never let a bad value escape
            raise ParameterError(f"invalid parameters: {exc}") from None
        system.check_feasible()
        return system, settings

    def _reject_parameters(self, reason: str, source: str, now_ns: int) -> Step:
        self._parameter_error = f"{source} rejected: {reason}"
        self.counts["parameters_rejected"] += 1
        return self._step(now_ns, parameters=ParameterUpdate(False, {}, self._parameter_error,
                                                            source),
                          logs=(LogLine("warn", self._parameter_error),))

    def _apply_parameters(self, system, settings, options, source: str, now_ns: int) -> Step:
        old = to_mapping(self._system, self._settings)
        new = to_mapping(system, settings)
        changed = {k: v for k, v in new.items() if old[k] != v}
        changed.update({k: v for k, v in options.items() if self._options[k] != v})
        model_changed = system != self._system or settings != self._settings
        self._system, self._settings = system, settings
        self._options = options or self._options
        self._parameter_error = None
        self.counts["parameter_updates"] += 1
        request = None
        if model_changed:
            self._generation += 1
            if self._current is not None:
                request = self._request("parameters")
        logs = (LogLine("info", f"{source}: " + ", ".join(
            f"{k} = {v}" for k, v in changed.items())),) if changed else ()
        return self._step(now_ns, parameters=ParameterUpdate(True, changed, None, source),
                          logs=logs, request=request,
                          mirror=changed if source == "buoy_parameters" else {},
                          republish=bool(changed.keys() & {"frame_id"}) and request is None)

    # ---------------------------------------------------------------- analysis
    def _request(self, cause: str) -> AnalysisRequest:
        self._requests += 1
        return AnalysisRequest(cause, self._current_stamp_ns, self._current, self._system,
                               self._settings, self._generation, self._requests - 1)

    def _step(self, now_ns: int, *, outputs=(), logs=(), update=None, parameters=None,
              request=None, mirror=None, republish=False) -> Step:
        """A step publishing ``outputs`` then, if its level or message changed, diagnostics
        (after the requested analysis instead, if there is one: it decides the status)."""
        if republish and self._analysis is not None:  # the geometry in its new frame
            outputs = (AnalysisOutput(self._analysis, self._analysis_stamp_ns, self.frame_id),)
        publications = tuple(outputs)
        if request is None and self._headline(now_ns) != self._published_headline:
            publications += (self._diagnostics(now_ns),)
        return Step(publications, tuple(logs), mirror or {}, request, update, parameters)

    def _diagnostics(self, now_ns: int) -> DiagnosticsOutput:
        level, message = self._published_headline = self._headline(now_ns)
        status = Status(level, message,
                        tuple(self._values(int(now_ns))) if self.include_status_values else ())
        return DiagnosticsOutput(int(now_ns), self.status_name, self.mooring_id, status)

    # ------------------------------------------------------------------ status
    def is_stale(self, now_ns: int) -> bool:
        if self._received_ns is None:
            return True
        return (int(now_ns) - self._received_ns) > self.stale_timeout * _NS

    def level(self, now_ns: int) -> Level:
        """The level of :meth:`status` at ``now_ns``, without building its text (the CSV's)."""
        if self.is_stale(now_ns):
            return Level.STALE
        if self._current_error or self._parameter_error or self._analysis_error:
            return Level.ERROR
        return Level.WARN if self._viv.active or self._strumming() else Level.OK

    def _strumming(self) -> tuple:
        """Multi-mode assessments of the last good analysis when they warn by themselves
        (``viv.warn_strumming``; with ``viv.warn_multi_mode`` they are lock-in warnings)."""
        return self._strumming_condition()[0]

    def _strumming_condition(self) -> tuple[tuple, str]:
        """:meth:`_strumming` and the status text naming them ("" when none)."""
        if not self.warn_strumming or self.warn_multi_mode or self._analysis is None:
            return (), ""
        cached = self._strumming_kept             # per analysis: level() asks per CSV row
        if cached is None or cached[0] is not self._analysis:
            strumming = tuple(a for a in self._analysis.shedding
                              if a.classification == "multi_mode")
            # names only: the frequencies and modes (in the values) change with every
            # analysis, and a changed message is published at once
            text = "strumming: " + ", ".join(
                f"{a.source} {a.direction.replace('_', '-')} shedding over "
                f"{a.mode_family.replace('_', '-')} modes" for a in strumming)
            cached = self._strumming_kept = (self._analysis, strumming,
                                             text if strumming else "")
        return cached[1], cached[2]

    def _headline(self, now_ns: int) -> tuple[Level, str]:
        """Level and one-line message of the status at ``now_ns``.

        Every decision makes one (the deadband's and the timer's too) and it rarely
        changes: unless the status is stale (its age is in the message), it is kept until
        an error, the VIV state, the strumming sources or the options change (values, and
        the identity of the objects, which are replaced, never mutated): not with every
        analysis."""
        if self.is_stale(now_ns):
            return self._make_headline(now_ns)
        viv = self._viv
        values = (self._current_error, self._parameter_error, self._analysis_error,
                  viv.active, viv.quiet_count, self._strumming_condition()[1])
        objects = (viv.triggers, self._options)
        cached = self._headline_kept
        if cached is not None and cached[0] == values and all(
                a is b for a, b in zip(cached[1], objects)):
            return cached[2]
        headline = self._make_headline(now_ns)
        self._headline_kept = (values, objects, headline)
        return headline

    def _make_headline(self, now_ns: int) -> tuple[Level, str]:
        conditions: list[tuple[Level, str]] = []
        if self._received_ns is None:
            conditions.append((Level.STALE, "no current received yet"))
        elif self.is_stale(now_ns):
            age = (int(now_ns) - self._received_ns) / _NS
            conditions.append((Level.STALE, f"no current for {age:.1f} s "
                                            f"(stale_timeout {self.stale_timeout:g} s)"))
        for error in (self._current_error, self._parameter_error, self._analysis_error):
            if error:
                conditions.append((Level.ERROR, error))
        viv = self._viv
        if viv.active:
            if viv.triggers:
                detail = self._trigger_text()
            else:
                detail = f"clearing ({viv.quiet_count}/{viv.clear_after} quiet analyses)"
            conditions.append((Level.WARN, f"VIV: {detail}"))
        strumming = self._strumming_condition()[1]
        if strumming:
            conditions.append((Level.WARN, strumming))
        if not conditions:
            return Level.OK, "OK"
        # the worst first (the level, as level() gives); stable: keeps insertion order
        ordered = sorted(conditions, key=lambda c: -c[0])
        return ordered[0][0], "; ".join(text for _, text in ordered)

    def _trigger_text(self) -> str:
        """The VIV triggers described, kept until the hysteresis names others (every
        decision, deadband and timer tick included, makes a headline)."""
        triggers, cached = self._viv.triggers, self._trigger_description
        if cached is None or cached[0] is not triggers:
            cached = self._trigger_description = (
                triggers, "; ".join(map(_describe_assessment, triggers)))
        return cached[1]

    def status(self, now_ns: int) -> Status:
        """The diagnostic status at node-clock time ``now_ns``."""
        level, message = self._headline(now_ns)
        return Status(level, message, tuple(self._values(int(now_ns))))

    def _values(self, now_ns: int) -> list[tuple[str, str]]:
        values: list[tuple[str, str]] = []
        add = values.append
        if self._current is not None:
            e, n = self._current
            add(("current east [m/s]", _fmt(e)))
            add(("current north [m/s]", _fmt(n)))
            add(("current stamp [s]", f"{self._current_stamp_ns / _NS:.9f}"))
        else:
            add(("current east [m/s]", "none"))
            add(("current north [m/s]", "none"))
            add(("current stamp [s]", "none"))
        age = "none" if self._received_ns is None else f"{(now_ns - self._received_ns) / _NS:.3f}"
        add(("current age [s]", age))
        values.extend(self._configuration_values())
        values.extend(self._analysis_values())
        values.extend(getattr(self._analyze, "status_values", tuple)())
        add(("VIV warning", "active" if self._viv.active else "clear"))
        add(("VIV quiet analyses", f"{self._viv.quiet_count}/{self._viv.clear_after}"))
        add(("VIV followed modes", "; ".join(
            f"{source} {direction.replace('_', '-')}: mode identity {identity}"
            for (source, direction), identity in self._viv.keys.items()
            if identity is not None) or "none"))
        add(("last current error", self._current_error or "none"))
        add(("last parameter error", self._parameter_error or "none"))
        add(("last analysis error", self._analysis_error or "none"))
        for key, count in self.counts.items():
            add((key.replace("_", " "), str(count)))
        return values

    # The status is built after every analysis and on every timer tick, mostly from
    # values that change only with the configuration or the analysis: their text is
    # kept until those change (identity of the objects, which are replaced, never
    # mutated).
    def _configuration_values(self) -> tuple[tuple[str, str], ...]:
        key = (self._options, self._system, self._settings)
        cached = self._configuration_text
        if cached is None or any(a is not b for a, b in zip(cached[0], key)):
            text = (("stale_timeout [s]", _fmt(self.stale_timeout)),
                    ("deadband [m/s]", _fmt(self.deadband)),
                    ("model", self._settings.model),
                    ("mode count", str(self._settings.mode_count)),
                    ("weight ratio R_w", _fmt(self._system.weight_ratio)))
            cached = self._configuration_text = (key, text)
        return cached[1]

    def _analysis_values(self) -> tuple[tuple[str, str], ...]:
        """Key/values of the last good analysis."""
        a = self._analysis
        cached = self._analysis_text
        if cached is not None and cached[0] is a:
            return cached[1]
        if a is None:
            text = (("analysis stamp [s]", "none"),)
        else:
            eq = a.equilibrium
            text = (
                ("analysis stamp [s]", f"{self._analysis_stamp_ns / _NS:.9f}"),
                ("analysis current [m/s]", f"{_fmt(a.current_east)}, {_fmt(a.current_north)}"),
                ("speed [m/s]", _fmt(a.speed)),
                ("heading [deg]", _fmt(math.degrees(a.heading))),
                ("bearing [deg]", _fmt(compass_bearing(a.current_east, a.current_north))),
                ("tension at buoy [N]", _fmt(eq.tension_at_buoy)),
                ("tension at anchor [N]", _fmt(eq.tension_at_anchor)),
                ("angle at buoy [deg]", _fmt(math.degrees(eq.angle_at_buoy))),
                ("angle at anchor [deg]", _fmt(math.degrees(eq.angle_at_anchor))),
                ("buoy position ENU [m]", _fmt_list(a.buoy_position_enu)),
                ("in-plane [Hz]", _fmt_list(a.in_plane_hz)),
                ("out-of-plane [Hz]", _fmt_list(a.out_of_plane_hz)),
                ("closed form valid", "true" if a.closed_form.valid else "false"),
            ) + tuple((f"VIV {s.source} {s.direction}", _describe_assessment(s))
                      for s in a.shedding)
        self._analysis_text = (a, text)
        return text
