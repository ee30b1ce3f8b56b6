"""State and decisions of the ``mooring_monitor`` node, without ROS.

:class:`Monitor` is everything the node decides, as plain Python (no ``rclpy``
import), so that the node and the offline bag replay produce the same outputs
from the same inputs — as nav2_simple_commander keeps its logic apart from the
``Node``.  The node (``cable_buoy_ros.mooring_monitor``) only converts
messages, calls these methods and publishes what they return.

One monitor holds

* the last good :class:`~cable_buoy_ros.physics.SystemParameters` and
  :class:`~cable_buoy_ros.physics.AnalysisSettings` (a rejected update never
  changes them),
* the latest accepted current and the last good
  :class:`~cable_buoy_ros.physics.Analysis` (kept, and kept published, while a
  later input is rejected or infeasible),
* the VIV warning state machine and the reasons of the latest rejections,

and turns them into a diagnostic :class:`Status` (level, message, ordered
key/values) at any time with :meth:`Monitor.status`.

Inputs
------
:meth:`Monitor.update_current` (east, north [m/s], stamp [ns]):
    rejected (ERROR, previous outputs kept) unless both components are finite
    and the speed is <= :data:`MAX_CURRENT_SPEED`; ignored (returns ``None``)
    when it differs from the current of the last analysis by no more than the
    deadband (vector difference, m/s); otherwise analysed.
:meth:`Monitor.update_parameters` (mapping of dotted physics names):
    applied atomically on top of the current parameters with
    :func:`~cable_buoy_ros.physics.system_from_mapping` and
    :func:`~cable_buoy_ros.physics.settings_from_mapping`; the whole update is
    rejected (nothing changes) if any value is unknown, of the wrong type, out
    of range, or if the result has no taut equilibrium at any current
    (``R_w <= 1``).  An accepted update that changes something re-analyses the
    latest current.

Infeasibility that depends on the current (the current lays the cable on the
seabed) is not a rejection: the inputs are kept, the analysis fails, the status
is ERROR with the reason, and the last good analysis stays the published one
until a feasible analysis replaces it.

Status levels (diagnostic_msgs/DiagnosticStatus): merged as
``diagnostic_updater.DiagnosticStatusWrapper.mergeSummary`` does — the level is
the highest of the active conditions, the message joins the non-OK ones with
``"; "``, most severe first:

* STALE: no current yet, or none accepted for ``stale_timeout`` seconds
  (reception time, the node clock);
* ERROR: the latest current was rejected (until the next accepted current); the
  latest ``buoy_parameters`` update was rejected (until the next accepted
  update); the latest analysis was infeasible (until a feasible one);
* WARN: the VIV warning is active;
* OK otherwise.

VIV warning hysteresis
----------------------
The physics screen classifies each shedding source in every analysis as
``lock_in``, ``multi_mode`` or ``clear``.  A current hovering at a band edge
would make that classification flicker, so the warning is a Schmitt trigger
with a debounce, counted in analyses (not time, so offline replay matches):

* **raise** at once (safety first) on an analysis in which any assessment is
  classified ``lock_in`` — or ``multi_mode`` when ``warn_multi_mode`` is set.
  The (source, direction) pairs that raised it are remembered.
* An analysis **holds** the warning if it would raise it, or if a remembered
  (source, direction) pair still has its nearest mode inside the lock-in band
  widened by ``margin`` (default 25 %): ``|f_nearest - f_e| <= band * (1 +
  margin) * f_e``, the physics core's band test (``|f_n - f_e| <= band * f_e``)
  with the wider half-width — the hysteresis band of the trigger — and that
  pair is not ``multi_mode`` (unless ``warn_multi_mode``): a cable pair that
  moved on to its dense high modes always has one mode near the excitation.
* **clear** after ``clear_after`` (default 3) consecutive analyses that do not
  hold it.  A hold resets the count; a raise while active adds its pairs.

Failed (infeasible) analyses and deadband-ignored currents do not count.  Under
an input storm the node coalesces currents (only the latest is analysed), so a
replay that analyses every message may clear after fewer wall-clock seconds;
the decisions per analysis are identical.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field
from typing import Any, Callable, Mapping

from cable_buoy_ros import physics
from cable_buoy_ros.params_file import parameters_from_yaml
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
    "validate_frame_id",
    "STANDARD_OVERRIDES",
    "NodeParameters",
    "split_node_parameters",
]

DEFAULT_DEADBAND = 0.005
DEFAULT_STALE_TIMEOUT = 10.0
DEFAULT_VIV_MARGIN = 0.25
DEFAULT_VIV_CLEAR_AFTER = 3

_NS = 1_000_000_000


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
    )
}


STANDARD_OVERRIDES = ("use_sim_time", "qos_overrides.", "start_type_description_service")
"""Prefixes of parameters rcl accepts for any node (neither kept nor reported as unknown)."""


@dataclass(frozen=True)
class NodeParameters:
    """A params-file mapping sorted the way the node sorts it."""

    model: dict        # physics PARAMETER_SPECS names
    options: dict      # OPTION_SPECS names
    frame_id: str | None
    ignored: tuple     # anything else: unknown to the node, which warns and ignores it


def split_node_parameters(mapping: Mapping[str, Any]) -> NodeParameters:
    """Sort a flat params mapping into model inputs, monitor options, frame_id and unknowns."""
    model, options, frame_id, ignored = {}, {}, None, []
    for name, value in mapping.items():
        if name in physics.PARAMETER_SPECS:
            model[name] = value
        elif name in OPTION_SPECS:
            options[name] = value
        elif name == "frame_id":
            frame_id = value
        elif not name.startswith(STANDARD_OVERRIDES):
            ignored.append(name)
    return NodeParameters(model, options, frame_id, tuple(ignored))


def validate_frame_id(value: Any) -> str:
    """The node's ``frame_id`` parameter: a non-empty name without spaces (ParameterError)."""
    if not isinstance(value, str) or not value or any(c.isspace() for c in value):
        raise ParameterError(f"frame_id = {value!r} must be a non-empty name without spaces")
    return value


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

    ``outcome`` is ``'ok'`` (``analysis`` is new and should be published),
    ``'rejected'`` (the current was invalid: nothing changed but the error) or
    ``'infeasible'`` (analysis failed; the previous analysis stays published).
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
    """Outcome of :meth:`Monitor.update_parameters`.

    ``changed`` maps each dotted name whose value changed to its new (converted)
    value; ``update`` is the re-analysis it caused (``None`` if nothing changed
    or no current is known yet).
    """

    accepted: bool
    changed: dict = field(default_factory=dict)
    error: str | None = None
    update: Update | None = None


class VivHysteresis:
    """The VIV warning trigger (see "VIV warning hysteresis" in the module docstring).

    Feed it the shedding assessments of each successful analysis with
    :meth:`step`; assessments need ``source``, ``direction``,
    ``classification``, ``excitation_hz`` and ``nearest_hz``.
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
        self.keys: frozenset = frozenset()
        self.quiet_count = 0
        self.triggers: tuple = ()

    @staticmethod
    def raises(assessment, warn_multi_mode: bool) -> bool:
        return assessment.classification == "lock_in" or (
            warn_multi_mode and assessment.classification == "multi_mode")

    def step(self, assessments, band: float, warn_multi_mode: bool = False) -> VivWarning:
        """Advance by one analysis; return the decision."""
        wide = band * (1.0 + self.margin)
        raising = tuple(a for a in assessments if self.raises(a, warn_multi_mode))
        event = None
        if raising:
            if not self.active:
                event = "raised"
                self.keys = frozenset()
            self.active = True
            self.keys = self.keys | {(a.source, a.direction) for a in raising}
            self.quiet_count = 0
            self.triggers = raising
        elif self.active:
            # A pair now exciting several modes holds only if multi-mode warns: the dense
            # cable modes always have one within the widened band, which would hold forever.
            holding = tuple(a for a in assessments
                            if (a.source, a.direction) in self.keys and a.excitation_hz > 0.0
                            and (warn_multi_mode or a.classification != "multi_mode")
                            and abs(a.nearest_hz - a.excitation_hz) <= wide * a.excitation_hz)
            if holding:
                self.quiet_count = 0
                self.triggers = holding
            else:
                self.quiet_count += 1
                self.triggers = ()
                if self.quiet_count >= self.clear_after:
                    self.active = False
                    self.keys = frozenset()
                    self.quiet_count = 0
                    event = "cleared"
        else:
            self.triggers = ()
        return VivWarning(self.active, event, self.quiet_count, self.triggers)


_fmt = "%.6g".__mod__   # a number's status text; bound, so formatting costs no Python call


def _fmt_list(values) -> str:
    return ", ".join(map(_fmt, values))


def _describe_assessment(a) -> str:
    return (f"{a.source} {a.direction.replace('_', '-')} shedding f_s {a.shedding_hz:.4g} Hz "
            f"(excitation {a.excitation_hz:.4g} Hz) vs {a.mode_family.replace('_', '-')} mode "
            f"{a.nearest_mode} f_n {a.nearest_hz:.4g} Hz (ratio {a.frequency_ratio:.3f}, "
            f"reduced velocity {a.reduced_velocity:.3g}, {a.classification})")


class Monitor:
    """Mooring monitor state; see the module docstring for the rules.

    ``parameters`` is the initial dotted mapping (physics names, applied on
    Table 1; unknown names raise ParameterError), ``options`` the monitor
    options of :data:`OPTION_SPECS`.  An invalid or statically infeasible
    initial configuration raises (ParameterError / InfeasibleSystemError):
    there is no "last good" state to fall back on.

    ``analyze`` is the computation behind every analysis, with the signature
    and errors of :func:`cable_buoy_ros.physics.analyze` (the default); the
    offline replay passes one that answers from batches computed ahead
    (:func:`cable_buoy_ros.physics.analyze_batch`), so the decisions here stay
    the single copy.
    """

    def __init__(self, parameters: Mapping[str, Any] | None = None,
                 options: Mapping[str, Any] | None = None, *,
                 viv_margin: float = DEFAULT_VIV_MARGIN,
                 viv_clear_after: int = DEFAULT_VIV_CLEAR_AFTER,
                 start_ns: int = 0,
                 analyze: Callable[..., "physics.Analysis"] = physics.analyze) -> None:
        self._analyze = analyze
        system, settings = self.check_parameters(parameters or {}, base=(None, None))
        self._system: SystemParameters = system
        self._settings: AnalysisSettings = settings
        self._options = {name: spec.default for name, spec in OPTION_SPECS.items()}
        self.configure(options or {})
        self._start_ns = int(start_ns)
        # latest accepted current (None before the first) and its times
        self._current: tuple[float, float] | None = None
        self._current_stamp_ns = 0
        self._received_ns: int | None = None
        # last good analysis and what produced it
        self._analysis = None
        self._analysis_stamp_ns = 0
        self._analysis_system: SystemParameters | None = None
        self._analysis_settings: AnalysisSettings | None = None
        # errors (None = fine)
        self._current_error: str | None = None
        self._parameter_error: str | None = None
        self._analysis_error: str | None = None
        self._viv = VivHysteresis(viv_margin, viv_clear_after)
        # status text, kept with the objects it was built from (see _configuration_values)
        self._configuration_text: tuple | None = None
        self._analysis_text: tuple | None = None
        # counters
        self.counts = {"analyses": 0, "infeasible": 0, "deadband_skipped": 0,
                       "currents_rejected": 0, "parameters_rejected": 0,
                       "parameter_updates": 0}

    # ------------------------------------------------------------------ options
    def configure(self, options: Mapping[str, Any]) -> dict:
        """Validate and apply monitor options (all or nothing); return the changed ones."""
        if not isinstance(options, Mapping):
            raise ParameterError("options must be a mapping of names to values")
        new = dict(self._options)
        for name, value in options.items():
            spec = OPTION_SPECS.get(name)
            if spec is None:
                raise ParameterError(f"unknown option: {name}")
            new[name] = spec.validate(value)
        changed = {k: v for k, v in new.items() if self._options[k] != v}
        self._options = new
        return changed

    @property
    def deadband(self) -> float:
        return self._options["current.deadband"]

    @property
    def stale_timeout(self) -> float:
        return self._options["stale_timeout"]

    @property
    def warn_multi_mode(self) -> bool:
        return self._options["viv.warn_multi_mode"]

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
        base_system, base_settings = base if base is not None else (self._system, self._settings)
        try:
            system = system_from_mapping(mapping, base=base_system)
            settings = settings_from_mapping(mapping, base=base_settings)
        except (TypeError, AttributeError) as exc:  # defensive: never let a bad value escape
            raise ParameterError(f"invalid parameters: {exc}") from None
        system.check_feasible()
        return system, settings

    def update_parameters(self, mapping: Mapping[str, Any], source: str = "buoy_parameters"
                          ) -> ParameterUpdate:
        """Apply a parameter update atomically; re-analyse if something changed.

        On any error nothing changes except the recorded rejection (ERROR
        status until the next accepted update); ``source`` names the input in
        that message.
        """
        try:
            system, settings = self.check_parameters(mapping)
        except (ParameterError, InfeasibleSystemError) as exc:
            return self.reject_parameters(str(exc), source)
        old = to_mapping(self._system, self._settings)
        new = to_mapping(system, settings)
        changed = {k: v for k, v in new.items() if old[k] != v}
        self._system, self._settings = system, settings
        self._parameter_error = None
        self.counts["parameter_updates"] += 1
        update = None
        if changed and self._current is not None:
            update = self._analyse("parameters", self._current_stamp_ns)
        return ParameterUpdate(True, changed, None, update)

    def update_parameters_message(self, text: str) -> ParameterUpdate:
        """A ``buoy_parameters`` message: YAML parsed as rcl would, then applied atomically."""
        try:
            mapping = parameters_from_yaml(text)
        except ParameterError as exc:
            return self.reject_parameters(str(exc))
        return self.update_parameters(mapping)

    def reject_parameters(self, reason: str, source: str = "buoy_parameters") -> ParameterUpdate:
        """Record a rejected parameter input (e.g. YAML that did not parse)."""
        self._parameter_error = f"{source} rejected: {reason}"
        self.counts["parameters_rejected"] += 1
        return ParameterUpdate(False, {}, self._parameter_error, None)

    # ----------------------------------------------------------------- current
    def validate_current(self, east: Any, north: Any) -> tuple[float, float]:
        """Return (east, north) as floats or raise ParameterError (physics.check_current)."""
        check_current(east, north)
        return float(east), float(north)

    def receive_current(self, east: float, north: float, stamp_ns: int, received_ns: int
                        ) -> tuple[Update | None, bool]:
        """The node's rule for one received current: ``(update, diagnostics_due)``.

        An unstamped current (stamp 0) takes its reception time.  ``update`` is
        :meth:`update_current`'s; within the deadband (``None``) diagnostics are
        due only if this current ends a problem (a rejected current, staleness).
        The node and the offline replay both follow this, so they publish alike.
        """
        if stamp_ns == 0:
            stamp_ns = received_ns
        had_problem = self.current_error is not None or self.is_stale(received_ns)
        update = self.update_current(east, north, stamp_ns, received_ns)
        return update, update is not None or had_problem

    def update_current(self, east: float, north: float, stamp_ns: int,
                       received_ns: int | None = None) -> Update | None:
        """Take a current measurement (ENU, m/s) stamped ``stamp_ns``.

        ``received_ns`` is when it arrived (node clock; default ``stamp_ns``),
        the time staleness is measured from.  Returns ``None`` when the current
        is within the deadband of the last analysed one (nothing to publish),
        else the :class:`Update` (rejected, infeasible or ok).
        """
        stamp_ns = int(stamp_ns)
        try:
            e, n = self.validate_current(east, north)
        except ParameterError as exc:
            self._current_error = f"current rejected: {exc}"
            self.counts["currents_rejected"] += 1
            return Update("current", "rejected", stamp_ns, (east, north),
                          error=self._current_error, system=self._system,
                          settings=self._settings)
        self._current_error = None
        self._received_ns = int(stamp_ns if received_ns is None else received_ns)
        if self._current is not None and \
                math.hypot(e - self._current[0], n - self._current[1]) <= self.deadband:
            self.counts["deadband_skipped"] += 1
            return None
        self._current = (e, n)
        self._current_stamp_ns = stamp_ns
        return self._analyse("current", stamp_ns)

    # ---------------------------------------------------------------- analysis
    def _analyse(self, cause: str, stamp_ns: int) -> Update:
        east, north = self._current
        try:
            analysis = self._analyze(self._system, east, north, self._settings)
        except (InfeasibleSystemError, ParameterError) as exc:
            self._analysis_error = (f"infeasible at current ({east:.4g}, {north:.4g}) m/s: {exc}")
            self.counts["infeasible"] += 1
            return Update(cause, "infeasible", stamp_ns, (east, north), error=self._analysis_error,
                          system=self._system, settings=self._settings)
        self._analysis = analysis
        self._analysis_stamp_ns = stamp_ns
        self._analysis_system = self._system
        self._analysis_settings = self._settings
        self._analysis_error = None
        self.counts["analyses"] += 1
        viv = self._viv.step(analysis.shedding, self._settings.band, self.warn_multi_mode)
        return Update(cause, "ok", stamp_ns, (east, north), analysis=analysis,
                      system=self._system, settings=self._settings, viv=viv)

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
        return Level.WARN if self._viv.active else Level.OK

    def status(self, now_ns: int) -> Status:
        """The diagnostic status at node-clock time ``now_ns``."""
        now_ns = int(now_ns)
        conditions: list[tuple[Level, str]] = []
        if self._received_ns is None:
            conditions.append((Level.STALE, "no current received yet"))
        elif self.is_stale(now_ns):
            age = (now_ns - self._received_ns) / _NS
            conditions.append((Level.STALE, f"no current for {age:.1f} s "
                                            f"(stale_timeout {self.stale_timeout:g} s)"))
        for error in (self._current_error, self._parameter_error, self._analysis_error):
            if error:
                conditions.append((Level.ERROR, error))
        viv = self._viv
        if viv.active:
            if viv.triggers:
                described = self._analysis_values()[1]
                detail = "; ".join(described.get(id(a)) or _describe_assessment(a)
                                   for a in viv.triggers)
            else:
                detail = f"clearing ({viv.quiet_count}/{viv.clear_after} quiet analyses)"
            conditions.append((Level.WARN, f"VIV: {detail}"))
        level = self.level(now_ns)
        if level == Level.OK:
            message = "OK"
        else:
            ordered = sorted(conditions, key=lambda c: -c[0])  # stable: keeps insertion order
            message = "; ".join(text for _, text in ordered)
        return Status(level, message, tuple(self._values(now_ns)))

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
        values.extend(self._analysis_values()[0])
        add(("VIV warning", "active" if self._viv.active else "clear"))
        add(("VIV quiet analyses", f"{self._viv.quiet_count}/{self._viv.clear_after}"))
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

    def _analysis_values(self) -> tuple[tuple[tuple[str, str], ...], dict[int, str]]:
        """Key/values of the last good analysis, and its shedding descriptions by id."""
        a = self._analysis
        cached = self._analysis_text
        if cached is not None and cached[0] is a:
            return cached[1], cached[2]
        if a is None:
            text, described = (("analysis stamp [s]", "none"),), {}
        else:
            eq = a.equilibrium
            described = {id(s): _describe_assessment(s) for s in a.shedding}
            text = (
                ("analysis stamp [s]", f"{self._analysis_stamp_ns / _NS:.9f}"),
                ("analysis current [m/s]", f"{_fmt(a.current_east)}, {_fmt(a.current_north)}"),
                ("speed [m/s]", _fmt(a.speed)),
                ("heading [deg]", _fmt(math.degrees(a.heading))),
                ("tension at buoy [N]", _fmt(eq.tension_at_buoy)),
                ("tension at anchor [N]", _fmt(eq.tension_at_anchor)),
                ("angle at buoy [deg]", _fmt(math.degrees(eq.angle_at_buoy))),
                ("angle at anchor [deg]", _fmt(math.degrees(eq.angle_at_anchor))),
                ("buoy position ENU [m]", _fmt_list(a.buoy_position_enu)),
                ("in-plane [Hz]", _fmt_list(a.in_plane_hz)),
                ("out-of-plane [Hz]", _fmt_list(a.out_of_plane_hz)),
                ("closed form valid", "true" if a.closed_form.valid else "false"),
            ) + tuple((f"VIV {s.source} {s.direction}", described[id(s)]) for s in a.shedding)
        self._analysis_text = (a, text, described)
        return text, described
