"""ROS 2 node ``mooring_monitor``: equilibrium, natural frequencies and VIV screen live.

Run::

    ros2 run cable_buoy_ros mooring_monitor --ros-args --params-file config/table1.yaml
    python -m cable_buoy_ros.mooring_monitor --ros-args --params-file config/table1.yaml

The node is a thin adapter: :class:`cable_buoy_ros.monitor.Monitor` decides
everything (validation, deadband, hysteresis, staleness, diagnostic content)
and :func:`cable_buoy_ros.messages.current_from_cdr` reads the current and
:mod:`cable_buoy_ros.cdr` serializes the outputs, as in the offline replay (the
same bytes); this module wires them to topics,
parameters, timers and the executor.

Topics (relative to the node's namespace; ``~`` = ``<ns>/mooring_monitor``)

===============================  ====================================  ==========================
topic                            type                                  QoS
===============================  ====================================  ==========================
``current`` (sub)                geometry_msgs/TwistStamped            best effort, volatile,
                                                                       keep last 1
``buoy_parameters`` (sub)        std_msgs/String (YAML mapping)        reliable, volatile, 10
``~/in_plane_frequencies``       std_msgs/Float64MultiArray [Hz]       reliable, transient local,
``~/out_of_plane_frequencies``   std_msgs/Float64MultiArray [Hz]       keep last 1 (latched)
``~/equilibrium``                std_msgs/Float64MultiArray            "
``~/cable_shape``                nav_msgs/Path                         "
``~/markers``                    visualization_msgs/MarkerArray        "
``/diagnostics``                 diagnostic_msgs/DiagnosticArray       "
===============================  ====================================  ==========================

Coalescing: the ``current`` subscription keeps only the newest sample in the
middleware (keep last 1), its callback only stores the message and triggers a
guard condition, and the guard callback analyses the newest stored current.
Whatever arrives while an analysis runs overwrites the stored one, so a storm
costs neither memory nor stale work, and the parameter services (handled by
the same executor every wait cycle) stay responsive.

Parameters: every model input of :data:`cable_buoy_ros.physics.PARAMETER_SPECS`
(descriptor with description, unit, range; integers accepted for floats) and
``current.deadband``, ``stale_timeout``, ``viv.warn_multi_mode``,
``frame_id``.  A set is validated in the on-set callback (rejected with the
physics core's one-line reason: the caller of ``ros2 param set`` sees it) and
applied in the post-set callback (re-analysis of the latest current).  An
accepted ``buoy_parameters`` message is mirrored into the ROS parameters so
``ros2 param get`` always shows the model in use.

Rejections: a rejected parameter-service set is answered to its caller with the
reason (and logged); rejected topic inputs (``current``, ``buoy_parameters``),
which have no reply channel, turn the diagnostics to ERROR with the reason
until the next accepted input of that kind.  The last good outputs stay
latched in every case.

Stamps: analysis outputs carry the stamp of the current they were computed for
(also when a parameter change re-analyses it); an unstamped current (stamp 0)
gets the node clock at reception.  Diagnostics carry the node clock, which is
also what staleness is measured on, so ``use_sim_time`` works throughout.
The latched ``/diagnostics`` publisher is compatible with the usual volatile
subscribers (diagnostic_aggregator, rqt).

Startup with an invalid or statically infeasible configuration logs one FATAL
line and exits with status 1.  SIGINT / SIGTERM exit cleanly with status 0.
"""

from __future__ import annotations

import math
import sys
import time

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import TwistStamped
from nav_msgs.msg import Path
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    ParameterType,
    SetParametersResult,
)
from rclpy.exceptions import (
    InvalidParameterTypeException,
    InvalidParameterValueException,
    ParameterException,
)
from rclpy.executors import ExternalShutdownException
from rclpy.logging import get_logger
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Float64MultiArray, String
from visualization_msgs.msg import MarkerArray

from cable_buoy_ros import cdr, messages
from cable_buoy_ros.monitor import OPTION_SPECS, Monitor, split_node_parameters, validate_frame_id
from cable_buoy_ros.physics import PARAMETER_SPECS, InfeasibleSystemError, ParameterError

__all__ = ["NODE_NAME", "DIAGNOSTIC_NAME", "CURRENT_QOS", "PARAMETERS_QOS", "LATCHED_QOS",
           "MooringMonitorNode", "main"]

NODE_NAME = "mooring_monitor"
DIAGNOSTIC_NAME = f"{NODE_NAME}: cable-buoy analysis"
DEFAULT_FRAME_ID = "anchor"
DIAGNOSTIC_PERIOD = 1.0  # s, node clock
VIV_LOG_PERIOD = 10.0    # s between VIV warning log lines while the warning is active
ERROR_LOG_PERIOD = 5.0   # s between log lines for rejected currents / infeasible analyses

#: sensor-data QoS with depth 1: only the newest current matters.
CURRENT_QOS = QoSProfile(reliability=ReliabilityPolicy.BEST_EFFORT,
                         durability=DurabilityPolicy.VOLATILE,
                         history=HistoryPolicy.KEEP_LAST, depth=1)
#: configuration messages: none may be lost, volatile so any reliable publisher matches.
PARAMETERS_QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE,
                            durability=DurabilityPolicy.VOLATILE,
                            history=HistoryPolicy.KEEP_LAST, depth=10)
#: outputs: a late joiner gets the latest value at once.
LATCHED_QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL,
                         history=HistoryPolicy.KEEP_LAST, depth=1)

_FLOAT_NAMES = frozenset(
    [n for n, s in PARAMETER_SPECS.items() if s.kind == "float"]
    + [n for n, s in OPTION_SPECS.items() if s.kind == "float"])


class ConfigurationError(Exception):
    """The startup configuration is unusable (one-line reason)."""


def _describe(description: str, unit: str, range_text: str) -> str:
    unit_text = f" [{unit}]" if unit and unit != "1" else ""
    return f"{description}{unit_text}; {range_text}"


def _finite(value: float) -> bool:
    return value == value and abs(value) != float("inf")


def _descriptor(spec) -> tuple[object, ParameterDescriptor]:
    """Default value and descriptor of a physics ParameterSpec or monitor OptionSpec."""
    text = _describe(spec.description, spec.unit, spec.range_text())
    if spec.kind == "float":
        d = ParameterDescriptor(type=ParameterType.PARAMETER_DOUBLE, description=text,
                                additional_constraints=spec.range_text())
        if _finite(spec.minimum) and _finite(spec.maximum):
            d.floating_point_range = [FloatingPointRange(
                from_value=float(spec.minimum), to_value=float(spec.maximum), step=0.0)]
        return float(spec.default), d
    if spec.kind == "int":
        d = ParameterDescriptor(type=ParameterType.PARAMETER_INTEGER, description=text,
                                additional_constraints=spec.range_text())
        d.integer_range = [IntegerRange(from_value=int(spec.minimum),
                                        to_value=int(spec.maximum), step=1)]
        return int(spec.default), d
    if spec.kind == "choice":
        return str(spec.default), ParameterDescriptor(
            type=ParameterType.PARAMETER_STRING, description=text,
            additional_constraints=spec.range_text())
    if spec.kind == "bool":
        return bool(spec.default), ParameterDescriptor(
            type=ParameterType.PARAMETER_BOOL, description=text,
            additional_constraints=spec.range_text())
    raise ValueError(f"unsupported parameter kind {spec.kind!r} of {spec.name}")


class MooringMonitorNode(Node):
    """The ``mooring_monitor`` node (see the module docstring)."""

    def __init__(self, **kwargs) -> None:
        super().__init__(NODE_NAME, **kwargs)
        self._mirroring = False
        self._pending = False
        self._last_log: dict[str, float] = {}
        self._latest_current: bytes | None = None
        self._latest_received_ns = 0
        self._declare_all()
        values = {name: self.get_parameter(name).value for name in PARAMETER_SPECS}
        options = {name: self.get_parameter(name).value for name in OPTION_SPECS}
        try:
            self._frame_id = validate_frame_id(self.get_parameter("frame_id").value)
            self.monitor = Monitor(values, options, start_ns=self._now_ns())
        except (ParameterError, InfeasibleSystemError) as exc:
            raise ConfigurationError(f"invalid configuration: {exc}") from None

        # in the order of cdr.AnalysisCdr
        self._analysis_publishers = (
            self.create_publisher(Float64MultiArray, "~/in_plane_frequencies", LATCHED_QOS),
            self.create_publisher(Float64MultiArray, "~/out_of_plane_frequencies", LATCHED_QOS),
            self.create_publisher(Float64MultiArray, "~/equilibrium", LATCHED_QOS),
            self.create_publisher(Path, "~/cable_shape", LATCHED_QOS),
            self.create_publisher(MarkerArray, "~/markers", LATCHED_QOS))
        self._pub_diagnostics = self.create_publisher(DiagnosticArray, "/diagnostics",
                                                      LATCHED_QOS)

        self._guard = self.create_guard_condition(self._process_latest_current)
        # raw: decoded by messages.current_from_cdr, as the offline replay decodes a bag
        self.create_subscription(TwistStamped, "current", self._on_current, CURRENT_QOS,
                                 raw=True)
        self.create_subscription(String, "buoy_parameters", self._on_buoy_parameters,
                                 PARAMETERS_QOS)
        self.create_timer(DIAGNOSTIC_PERIOD, self._publish_diagnostics)

        self.add_pre_set_parameters_callback(self._pre_set_parameters)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.add_post_set_parameters_callback(self._post_set_parameters)
        self._publish_diagnostics()
        self.get_logger().info(
            f"ready: model {self.monitor.settings.model}, {self.monitor.settings.mode_count} "
            f"modes, R_w = {self.monitor.system.weight_ratio:.4g}, frame '{self._frame_id}'")

    # ------------------------------------------------------------ parameters
    def _declare_all(self) -> None:
        overrides = getattr(self, "_parameter_overrides", {})  # rclpy keeps --params-file here
        specs = list(PARAMETER_SPECS.values()) + list(OPTION_SPECS.values())
        for spec in specs:
            default, descriptor = _descriptor(spec)
            self._declare(spec.name, default, descriptor, overrides)
        self._declare("frame_id", DEFAULT_FRAME_ID, ParameterDescriptor(
            type=ParameterType.PARAMETER_STRING,
            description="Frame of the published geometry: ENU with the anchor at the origin",
            additional_constraints="non-empty, no spaces"), overrides)
        for name in sorted(split_node_parameters(overrides).ignored):
            self.get_logger().warn(f"ignoring unknown parameter '{name}'")

    def _declare(self, name, default, descriptor, overrides) -> None:
        override = overrides.get(name)
        try:
            if name in _FLOAT_NAMES and override is not None and \
                    override.type_ == Parameter.Type.INTEGER:
                # an integer in the params file where a float is meant: accept it as a float
                self.declare_parameter(name, float(override.value), descriptor,
                                       ignore_override=True)
            else:
                self.declare_parameter(name, default, descriptor)
        except (InvalidParameterTypeException, InvalidParameterValueException) as exc:
            raise ConfigurationError(f"invalid parameter {name}: {exc}") from None

    def _pre_set_parameters(self, parameters: list[Parameter]) -> list[Parameter]:
        """Accept integers for float parameters (``ros2 param set ... cable.length 40``)."""
        return [Parameter(p.name, Parameter.Type.DOUBLE, float(p.value))
                if p.name in _FLOAT_NAMES and p.type_ == Parameter.Type.INTEGER else p
                for p in parameters]

    @staticmethod
    def _split(parameters: list[Parameter]) -> tuple[dict, dict, list]:
        physics_values, options, frame = {}, {}, []
        for p in parameters:
            if p.name in PARAMETER_SPECS:
                physics_values[p.name] = p.value
            elif p.name in OPTION_SPECS:
                options[p.name] = p.value
            elif p.name == "frame_id":
                frame.append(p.value)
        return physics_values, options, frame

    def _on_set_parameters(self, parameters: list[Parameter]) -> SetParametersResult:
        """Validate only (no side effects); the physics core gives the reason."""
        physics_values, options, frame = self._split(parameters)
        try:
            if physics_values:
                self.monitor.check_parameters(physics_values)
            for name, value in options.items():
                OPTION_SPECS[name].validate(value)
            for value in frame:
                validate_frame_id(value)
        except (ParameterError, InfeasibleSystemError) as exc:
            self.get_logger().warn(f"parameter set rejected: {exc}")
            return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    def _post_set_parameters(self, parameters: list[Parameter]) -> None:
        physics_values, options, frame = self._split(parameters)
        if options:
            self.monitor.configure(options)
        republish = False
        if frame and frame[-1] != self._frame_id:
            self._frame_id = frame[-1]
            republish = True
        if physics_values and not self._mirroring:
            result = self.monitor.update_parameters(physics_values, source="parameter set")
            if result.accepted and result.changed:
                self.get_logger().info(
                    "parameters: " + ", ".join(f"{k} = {v}" for k, v in result.changed.items()))
            if result.update is not None:
                self._handle_update(result.update)
                republish = False
        if republish and self.monitor.analysis is not None:
            self._publish_outputs(self.monitor.analysis, self.monitor.analysis_stamp_ns,
                                  self.monitor.analysis_system)
        if physics_values or options or frame:
            self._publish_diagnostics()

    # ---------------------------------------------------------------- inputs
    def _on_current(self, msg: bytes) -> None:
        """Store the newest current (CDR); the guard callback analyses it (coalescing)."""
        self._latest_current = msg
        self._latest_received_ns = self._now_ns()
        if not self._pending:
            self._pending = True
            self._guard.trigger()

    def _process_latest_current(self) -> None:
        self._pending = False
        msg, self._latest_current = self._latest_current, None
        if msg is None:
            return
        received_ns = self._latest_received_ns
        try:
            east, north, stamp_ns = messages.current_from_cdr(msg)
        except ValueError as exc:  # not from a ROS 2 middleware: rclpy cannot read it either
            if self._throttle("undecodable", ERROR_LOG_PERIOD):
                self.get_logger().error(f"current message unreadable: {exc}")
            return
        update, diagnostics_due = self.monitor.receive_current(east, north, stamp_ns,
                                                               received_ns)
        if update is not None:
            self._handle_update(update)
        elif diagnostics_due:  # within the deadband, but it ends a problem
            self._publish_diagnostics()

    def _on_buoy_parameters(self, msg: String) -> None:
        result = self.monitor.update_parameters_message(msg.data)
        if not result.accepted:
            self.get_logger().warn(result.error)
        elif result.changed:
            self.get_logger().info(
                "buoy_parameters: " + ", ".join(f"{k} = {v}" for k, v in result.changed.items()))
            self._mirror(result.changed)
        if result.update is not None:
            self._handle_update(result.update)
        else:
            self._publish_diagnostics()

    def _mirror(self, changed: dict) -> None:
        """Show values accepted from ``buoy_parameters`` in the ROS parameters."""
        self._mirroring = True
        try:
            result = self.set_parameters_atomically(
                [Parameter(name, value=value) for name, value in changed.items()])
            if not result.successful:
                self.get_logger().error(f"could not mirror buoy_parameters: {result.reason}")
        except ParameterException as exc:
            self.get_logger().error(f"could not mirror buoy_parameters: {exc}")
        finally:
            self._mirroring = False

    # --------------------------------------------------------------- outputs
    def _handle_update(self, update) -> None:
        if update.ok:
            self._publish_outputs(update.analysis, update.stamp_ns, update.system)
            viv = update.viv
            if viv is not None:
                if viv.event == "cleared":
                    self.get_logger().info("VIV warning cleared")
                elif viv.active and viv.triggers and self._throttle("viv", VIV_LOG_PERIOD,
                                                                    viv.event == "raised"):
                    self.get_logger().warn(self.monitor.status(self._now_ns()).message)
        elif self._throttle(update.outcome, ERROR_LOG_PERIOD):
            self.get_logger().warn(update.error)
        self._publish_diagnostics()

    def _throttle(self, key: str, period: float, force: bool = False) -> bool:
        """True at most once per ``period`` seconds (wall clock) per key, or when forced.

        Throttling here, not with the logger's ``throttle_duration_sec``: an rclpy log
        call costs ~1 ms (caller lookup) even when it is throttled away.
        """
        now = time.monotonic()
        if force or now - self._last_log.get(key, -math.inf) >= period:
            self._last_log[key] = now
            return True
        return False

    def _publish_outputs(self, analysis, stamp_ns: int, system) -> None:
        """Publish the five outputs, cheapest (the frequencies) first.

        Published as CDR from :mod:`cable_buoy_ros.cdr`, the bytes the offline
        replay writes for the same analysis (and 50x cheaper than rclpy messages).
        """
        outputs = cdr.analysis_outputs([analysis], [stamp_ns], self._frame_id,
                                       [system.buoy.diameter])[0]
        for publisher, data in zip(self._analysis_publishers, outputs):
            publisher.publish(data)

    def _publish_diagnostics(self) -> None:
        now = self._now_ns()
        status = self.monitor.status(now)
        self._pub_diagnostics.publish(cdr.diagnostic_array(
            now, int(status.level), DIAGNOSTIC_NAME, status.message, self._frame_id,
            status.values))

    def _now_ns(self) -> int:
        return self.get_clock().now().nanoseconds


def main(args=None) -> int:
    """Entry point: spin until SIGINT/SIGTERM; 0 on a clean exit, 1 on a bad configuration."""
    rclpy.init(args=args)
    node = None
    code = 0
    try:
        node = MooringMonitorNode()
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except ConfigurationError as exc:
        get_logger(NODE_NAME).fatal(str(exc))
        code = 1
    except Exception:
        # SIGINT/SIGTERM shut the context down asynchronously; a callback that was
        # publishing at that moment fails with "context is invalid".  That is a
        # normal exit; anything while the context is still valid is a real error.
        if rclpy.ok():
            raise
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return code


if __name__ == "__main__":
    sys.exit(main())
