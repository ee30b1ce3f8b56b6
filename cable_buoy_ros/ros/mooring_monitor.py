"""ROS 2 node ``mooring_monitor``: equilibrium, natural frequencies and VIV screen live.

Run::

    ros2 run cable_buoy_ros mooring_monitor --ros-args --params-file config/table1.yaml
    python -m cable_buoy_ros.ros.mooring_monitor --ros-args --params-file config/table1.yaml

The node is a thin adapter: :class:`cable_buoy_ros.monitor.monitor.Monitor` decides
everything (validation, deadband, hysteresis, staleness, diagnostic content)
and :func:`cable_buoy_ros.ros.messages.current_from_cdr` reads the current and
:mod:`cable_buoy_ros.monitor.cdr` serializes the outputs, as in the offline replay (the
same bytes); this module wires them to topics,
parameters, timers and the executor.  A second thread prepares the fast path
of the parameters in use (:class:`cable_buoy_ros.monitor.fast_path.FastPathAnalyzer`),
whose table answers a current in the callback that received it; until the
table covers a speed, that speed is computed directly on a worker thread, and a
parameter change drops the table and starts a new one.

Topics (relative to the node's namespace; ``~`` = ``<ns>/mooring_monitor``)

===================================  =================================  ==========================
topic                                type                               QoS
===================================  =================================  ==========================
``current`` (sub)                    geometry_msgs/TwistStamped         best effort, volatile,
                                                                        keep last 1
``buoy_parameters`` (sub)            std_msgs/String (YAML mapping)     reliable, volatile, 10
``~/in_plane_frequencies``           std_msgs/Float64MultiArray [Hz]    reliable, transient local,
``~/out_of_plane_frequencies``       std_msgs/Float64MultiArray [Hz]    keep last 1 (latched)
``~/equilibrium``                    std_msgs/Float64MultiArray         "
``~/cable_shape``                    nav_msgs/Path                      "
``~/markers``                        visualization_msgs/MarkerArray     "
``~/in_plane_damping_ratios``        std_msgs/Float64MultiArray         "
``~/out_of_plane_damping_ratios``    std_msgs/Float64MultiArray         "
``/diagnostics``                     diagnostic_msgs/DiagnosticArray    "
===================================  =================================  ==========================

Coalescing and responsiveness: the ``current`` subscription keeps only the
newest sample in the middleware (keep last 1).  Its callback answers the
current at once where the fast path's table does (tens of microseconds), and
otherwise hands the monitor's analysis request to a worker thread.  The worker
keeps one pending request, the newest (a newer current or a parameter change
replaces it), and posts each result back through a guard condition, where the
monitor publishes it or drops it if the parameters changed meanwhile or a
newer current has been answered since.  So a storm costs neither memory nor
stale work, and the executor -- parameter services, the diagnostics timer -- is
never blocked by an analysis, however long (``modes.count`` at its maximum).

Parameters: every model input of :data:`cable_buoy_ros.physics.PARAMETER_SPECS`
and every option of :data:`cable_buoy_ros.monitor.monitor.OPTION_SPECS`
(descriptor with description, unit, range).  Numbers are declared with dynamic
typing and converted by the monitor's specs (an integer where a float is meant,
``6.0`` for an integer), so a params file, ``-p`` and ``ros2 param set`` accept
and reject exactly what the CLI does.  A set is validated in the on-set
callback (rejected with the physics core's one-line reason: the caller of
``ros2 param set`` sees it) and applied in the post-set callback.  An accepted
``buoy_parameters`` message is mirrored into the ROS parameters so ``ros2
param get`` always shows the model in use.

Rejections: a rejected parameter-service set is answered to its caller with the
reason (and logged); rejected topic inputs (``current``, ``buoy_parameters``),
which have no reply channel, turn the diagnostics to ERROR with the reason
until the next accepted input of that kind.  The last good outputs stay
latched in every case.

Stamps: analysis outputs carry the stamp of the current they were computed for
(also when a parameter change re-analyses it); an unstamped current (stamp 0)
gets the node clock at reception.  Diagnostics carry the node clock, which is
also what staleness is measured on, so ``use_sim_time`` works throughout (switched at
run time too: a clock change or a jump back restarts the age of the last current).
The latched ``/diagnostics`` publisher is compatible with the usual volatile
subscribers (diagnostic_aggregator, rqt).

Startup with an invalid configuration (a bad value, an unknown name, a system
that cannot be analysed) logs one FATAL line and exits with status 1.  SIGINT /
SIGTERM exit cleanly with status 0.
"""

from __future__ import annotations

import contextlib
import faulthandler
import math
import os
import signal
import sys
import threading
import time

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import TwistStamped
from nav_msgs.msg import Path
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
from rclpy.clock import JumpThreshold
from rclpy.duration import Duration
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.logging import get_logger
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Float64MultiArray, String
from visualization_msgs.msg import MarkerArray

from cable_buoy_ros.monitor import cdr
from cable_buoy_ros.monitor.fast_path import FastPathAnalyzer
from cable_buoy_ros.monitor.monitor import (OPTION_SPECS, AnalysisOutput, AnalysisRequest,
                                            Monitor, Step, check_node_parameters)
from cable_buoy_ros.monitor.threads import limit_blas_threads
from cable_buoy_ros.physics import PARAMETER_SPECS, InfeasibleSystemError, ParameterError
from cable_buoy_ros.ros import messages

__all__ = ["NODE_NAME", "CURRENT_QOS", "PARAMETERS_QOS", "LATCHED_QOS",
           "MooringMonitorNode", "main"]

NODE_NAME = "mooring_monitor"
LOG_PERIODS = {"viv": 10.0, "rejected": 5.0, "failed": 5.0, "undecodable": 5.0}
"""Seconds between throttled log lines of one kind (VIV warning, rejected current, ...)."""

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

SPECS = {**PARAMETER_SPECS, **OPTION_SPECS}


class ConfigurationError(Exception):
    """The startup configuration is unusable (one-line reason)."""


def _descriptor(spec) -> tuple[object, ParameterDescriptor]:
    """Default value and descriptor of a ParameterSpec (dynamic typing: the spec converts)."""
    unit = f" [{spec.unit}]" if spec.unit and spec.unit != "1" else ""
    d = ParameterDescriptor(description=f"{spec.description}{unit}; {spec.range_text()}",
                            additional_constraints=spec.range_text(), dynamic_typing=True)
    if spec.kind == "float" and math.isfinite(spec.minimum) and math.isfinite(spec.maximum):
        d.floating_point_range = [FloatingPointRange(
            from_value=float(spec.minimum), to_value=float(spec.maximum), step=0.0)]
    elif spec.kind == "int":
        d.integer_range = [IntegerRange(from_value=int(spec.minimum),
                                        to_value=int(spec.maximum), step=1)]
    return spec.default, d


class _AnalysisWorker:
    """One thread computing the monitor's analysis requests, the newest pending one first.

    ``submit`` replaces a request not yet started (a newer current, or parameters that
    made it stale); results go to ``done`` and wake the executor through ``notify``.
    """

    def __init__(self, compute, notify) -> None:
        self._compute, self._notify = compute, notify
        self._lock = threading.Condition()
        self._pending: AnalysisRequest | None = None
        self._stopped = False
        self.done: list = []
        self._thread = threading.Thread(target=self._run, name="analysis", daemon=True)
        self._thread.start()

    def submit(self, request: AnalysisRequest) -> None:
        with self._lock:
            self._pending = request
            self._lock.notify()

    def cancel(self) -> None:
        """Drop the pending request (a newer one was answered without the worker)."""
        with self._lock:
            self._pending = None

    def take_done(self) -> list:
        with self._lock:
            done, self.done = self.done, []
        return done

    def stop(self) -> None:
        with self._lock:
            self._stopped = True
            self._lock.notify()
        self._thread.join(timeout=STOP_WAIT)  # an analysis in progress cannot be stopped

    def running(self) -> bool:
        return self._thread.is_alive()

    def _run(self) -> None:
        while True:
            with self._lock:
                while self._pending is None and not self._stopped:
                    self._lock.wait()
                if self._stopped:
                    return
                request, self._pending = self._pending, None
            result = self._compute(request)
            with self._lock:
                if self._stopped:
                    return
                self.done.append((request, result))
            self._notify()


STOP_WAIT = 2.0
"""Seconds the shutdown waits for each computing thread (see main: one still computing
then does not delay the exit)."""

SWITCH_INTERVAL = 0.0002
"""Seconds a thread holds the GIL before CPython hands it to a waiting one (default 0.005)."""

SHUTDOWN_CHECK_PERIOD = 1.0
"""Seconds the executor waits at most before it looks again whether the context is shut
down (see spin_until_shutdown)."""


class _TablePreparer:
    """A thread building the fast path's table (FastPathAnalyzer.prepare_step), a piece at
    a time, whenever the parameters in use have one to build."""

    def __init__(self, analyzer: FastPathAnalyzer) -> None:
        self._analyzer = analyzer
        self._stopped = False
        self._thread = threading.Thread(target=self._run, name="fast path", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        self._stopped = True
        self._analyzer.cancel()         # a piece in progress stops at its next sample
        self._thread.join(timeout=STOP_WAIT)

    def running(self) -> bool:
        return self._thread.is_alive()

    def _run(self) -> None:
        # lowest CPU priority (Linux schedules threads by their own nice value): preparing
        # must not slow the analyses, on this core or another
        with contextlib.suppress(AttributeError, OSError):
            os.setpriority(os.PRIO_PROCESS, threading.get_native_id(), 19)
        while not self._stopped:
            if not self._analyzer.wait_for_work(timeout=1.0):
                continue
            if not self._stopped:
                self._analyzer.prepare_step()


class MooringMonitorNode(Node):
    """The ``mooring_monitor`` node (see the module docstring)."""

    def __init__(self, **kwargs) -> None:
        super().__init__(NODE_NAME, automatically_declare_parameters_from_overrides=True,
                         **kwargs)
        self._mirroring = False
        self._rejection_logged: str | None = None   # by _pre_set_parameters, this set
        self._last_log: dict[str, float] = {}
        values = self._declare_all()
        try:
            split = check_node_parameters(values)
            self.fast_path = FastPathAnalyzer()
            self.monitor = Monitor(split.model, split.options, node_name=self.get_name(),
                                   namespace=self.get_namespace(), start_ns=self._now_ns(),
                                   analyze=self.fast_path)
        except (ParameterError, InfeasibleSystemError) as exc:
            raise ConfigurationError(f"invalid configuration: {exc}") from None
        limit_blas_threads(self.monitor.blas_threads)
        self.fast_path.enabled = self.monitor.fast_path
        self.fast_path.table_store = self.monitor.table_store

        self._output_publishers = {
            topic: self.create_publisher(msg_type, "~/" + topic, LATCHED_QOS)
            for topic, msg_type in zip(cdr.ANALYSIS_TOPICS, (
                Float64MultiArray, Float64MultiArray, Float64MultiArray, Path, MarkerArray,
                Float64MultiArray, Float64MultiArray))}
        self._output_publishers[cdr.DIAGNOSTICS_TOPIC] = self.create_publisher(
            DiagnosticArray, cdr.DIAGNOSTICS_TOPIC, LATCHED_QOS)

        self._done_guard = self.create_guard_condition(self._process_analyses)
        self._worker = _AnalysisWorker(self.monitor.compute, self._done_guard.trigger)
        self._preparer = _TablePreparer(self.fast_path)
        # raw: decoded by messages.current_from_cdr, as the offline replay decodes a bag
        self.create_subscription(TwistStamped, "current", self._on_current, CURRENT_QOS,
                                 raw=True)
        self.create_subscription(String, "buoy_parameters", self._on_buoy_parameters,
                                 PARAMETERS_QOS)
        self._timer = self.create_timer(self.monitor.diagnostic_period, self._on_tick)
        # the staleness counts on the node clock: kept right when use_sim_time switches it
        # or a /clock goes back (held, or the jumps are not reported)
        self._clock_jumps = self.get_clock().create_jump_callback(
            JumpThreshold(min_forward=None, min_backward=Duration(nanoseconds=-1),
                          on_clock_change=True),
            post_callback=self._on_clock_jump)

        self.add_pre_set_parameters_callback(self._pre_set_parameters)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.add_post_set_parameters_callback(self._post_set_parameters)
        self._on_tick()
        self.get_logger().info(
            f"ready: model {self.monitor.settings.model}, {self.monitor.settings.mode_count} "
            f"modes, R_w = {self.monitor.system.weight_ratio:.4g}, mooring "
            f"'{self.monitor.mooring_id}', frame '{self.monitor.frame_id}'")

    def destroy_node(self) -> None:
        self._clock_jumps.unregister()
        self._worker.stop()
        self._preparer.stop()
        super().destroy_node()

    def computing(self) -> bool:
        """Whether a computing thread is still running (after :meth:`destroy_node`: an
        analysis or a table sample that outlasted the wait)."""
        return self._worker.running() or self._preparer.running()

    # ------------------------------------------------------------ parameters
    def _declare_all(self) -> dict:
        """Declare every parameter with its descriptor; return name -> value.

        The node is created with ``automatically_declare_parameters_from_overrides``, so
        every name of the params file and ``-p`` is a parameter at first (public rclpy
        API): the known ones are re-declared with their descriptors, and any other name
        is returned too, so that a typo in a params file is a start-up error.
        """
        given = {name: p.value for name, p in self.get_parameters_by_prefix("").items()}
        for name, spec in SPECS.items():
            default, descriptor = _descriptor(spec)
            value = default
            if name in given:
                self.undeclare_parameter(name)
                try:  # the spec's reason, before rclpy's descriptor check words it otherwise
                    value = spec.validate(given[name])
                except ParameterError as exc:
                    raise ConfigurationError(f"invalid configuration: {exc}") from None
            self.declare_parameter(name, value, descriptor, ignore_override=True)
        return {**given, **{name: self.get_parameter(name).value for name in SPECS}}

    def _pre_set_parameters(self, parameters: list[Parameter]) -> list[Parameter]:
        """Convert numbers to the spec's type (``ros2 param set ... cable.length 40``), and
        log the first value its spec refuses: one out of its descriptor's range is rejected
        by rclpy before :meth:`_on_set_parameters` sees it (which then logs nothing)."""
        converted = []
        self._rejection_logged = None
        for p in parameters:
            spec = SPECS.get(p.name)
            try:
                value = spec.validate(p.value) if spec is not None else p.value
            except ParameterError as exc:
                value = p.value  # rejected, by rclpy's descriptor or by _on_set_parameters
                if self._rejection_logged is None:
                    self._rejection_logged = str(exc)
                    self.get_logger().warn(f"parameter set rejected: {exc}")
            converted.append(Parameter(p.name, value=value) if value is not p.value and
                             type(value) is not type(p.value) else p)
        return converted

    def _on_set_parameters(self, parameters: list[Parameter]) -> SetParametersResult:
        """Validate only (no side effects); the physics core gives the reason."""
        if self._mirroring:
            return SetParametersResult(successful=True)
        try:
            self.monitor.check_parameter_set({p.name: p.value for p in parameters
                                              if p.name in SPECS})
        except (ParameterError, InfeasibleSystemError) as exc:
            if str(exc) != self._rejection_logged:
                self.get_logger().warn(f"parameter set rejected: {exc}")
            return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    def _post_set_parameters(self, parameters: list[Parameter]) -> None:
        if self._mirroring:
            return
        period = self.monitor.diagnostic_period
        self._carry_out(self.monitor.on_parameter_set(
            {p.name: p.value for p in parameters if p.name in SPECS}, self._now_ns()))
        limit_blas_threads(self.monitor.blas_threads)
        self.fast_path.enabled = self.monitor.fast_path
        self.fast_path.table_store = self.monitor.table_store
        if self.monitor.diagnostic_period != period:
            self._timer.cancel()
            self.destroy_timer(self._timer)
            self._timer = self.create_timer(self.monitor.diagnostic_period, self._on_tick)

    # ---------------------------------------------------------------- inputs
    def _on_current(self, msg: bytes) -> None:
        """A current (CDR): answered here from the fast path's table, or by the worker."""
        now_ns = self._now_ns()
        try:
            east, north, stamp_ns = messages.current_from_cdr(msg)
        except ValueError as exc:  # not from a ROS 2 middleware: rclpy cannot read it either
            if self._throttle("undecodable"):
                self.get_logger().error(f"current message unreadable: {exc}")
            return
        step = self.monitor.on_current(east, north, stamp_ns, now_ns)
        request = step.request
        if request is not None:
            answer = self.fast_path.from_table(request.system, *request.current,
                                               request.settings)
            if answer is not None:
                self._worker.cancel()
                step = self.monitor.settle(step, now_ns, answer)
        self._carry_out(step)

    def _on_buoy_parameters(self, msg: String) -> None:
        self._carry_out(self.monitor.on_parameters_message(msg.data, self._now_ns()))

    def _process_analyses(self) -> None:
        for request, result in self._worker.take_done():
            self._carry_out(self.monitor.on_analysis(request, result, self._now_ns()))

    def _on_tick(self) -> None:
        self._carry_out(self.monitor.on_tick(self._now_ns()))

    def _on_clock_jump(self, jump) -> None:
        self._carry_out(self.monitor.on_clock_change(self._now_ns()))

    # --------------------------------------------------------------- outputs
    def _carry_out(self, step: Step) -> None:
        """Publish a step's publications in order, log its lines, mirror, queue its analysis.

        A step that starts with an analysis publishes its ``~/in_plane_frequencies`` before
        encoding the rest (about half a millisecond of the latency to it)."""
        publications = step.publications
        early = bool(publications) and isinstance(publications[0], AnalysisOutput)
        if early:
            topic, data = cdr.first_output(publications[0])
            self._output_publishers[topic].publish(data)
        for index, encoded in enumerate(cdr.encode(publications)):
            for topic, data in encoded[1:] if early and index == 0 else encoded:
                self._output_publishers[topic].publish(data)
        for line in step.logs:
            if line.key is None or self._throttle(line.key, line.force):
                self._log(line.severity, line.text)
        if step.mirror:
            self._mirror(step.mirror)
        if step.request is not None:
            self._worker.submit(step.request)

    def _log(self, severity: str, text: str) -> None:
        # one call site per severity: rclpy refuses a severity change at one call site
        logger = self.get_logger()
        if severity == "info":
            logger.info(text)
        elif severity == "warn":
            logger.warning(text)
        else:
            logger.error(text)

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

    def _throttle(self, key: str, force: bool = False) -> bool:
        """True at most once per ``LOG_PERIODS[key]`` seconds (wall clock), or when forced.

        Throttling here, not with the logger's ``throttle_duration_sec``: an rclpy log
        call costs ~1 ms (caller lookup) even when it is throttled away.
        """
        now = time.monotonic()
        if force or now - self._last_log.get(key, -math.inf) >= LOG_PERIODS[key]:
            self._last_log[key] = now
            return True
        return False

    def _now_ns(self) -> int:
        return self.get_clock().now().nanoseconds


def spin_until_shutdown(executor) -> None:
    """Spin ``executor`` until its context is shut down, no wait longer than
    :data:`SHUTDOWN_CHECK_PERIOD`.

    rclpy's signal thread wakes the executors first and shuts the contexts down after
    (rclpy 7.1.6), without calling the contexts' on-shutdown callbacks: a wait begun in
    between ends only when something else wakes it.  On simulated time nothing does once
    /clock stops -- no timer fires -- and a node hung there after SIGINT (the live bag
    test's teardown).
    """
    while executor.context.ok():
        executor.spin_once(timeout_sec=SHUTDOWN_CHECK_PERIOD)


def main(args=None) -> int:
    """Entry point: spin until SIGINT/SIGTERM; 0 on a clean exit, 1 on a bad configuration."""
    # SIGINT without KeyboardInterrupt: rclpy's handler, installed by init in front of this
    # one, shuts the context down, which ends the spinning (ExternalShutdownException, or
    # the context found shut down after a wait) as SIGTERM does.  A KeyboardInterrupt would
    # land in whatever Python frame runs -- a finaliser in the middle of a callback prints a
    # traceback and is ignored.  A SIGINT ignored by the parent (a background job) stays
    # ignored.  Until init has installed rclpy's handlers, the ones here note a SIGINT or a
    # SIGTERM, which then ends the node as after (one during init was lost: the node went
    # on, fresh68); afterwards rclpy calls them behind its own, and they note it again.
    early_signals: list[int] = []
    if signal.getsignal(signal.SIGINT) is signal.default_int_handler:
        signal.signal(signal.SIGINT, lambda signum, frame: early_signals.append(signum))
    if signal.getsignal(signal.SIGTERM) is signal.SIG_DFL:
        signal.signal(signal.SIGTERM, lambda signum, frame: early_signals.append(signum))
    # a node that seems hung: ``kill -USR1 PID`` prints every thread's Python stack to stderr
    faulthandler.register(signal.SIGUSR1, all_threads=True)
    faulthandler.enable(all_threads=True)   # and on a crash (SIGSEGV, SIGABRT, ...)
    rclpy.init(args=args)
    # The fast path's preparing thread is pure Python much of the time; with CPython's
    # default 5 ms switch interval the executor would wait up to that long at every one of
    # its many GIL acquisitions while it runs (a status published late enough to be STALE).
    sys.setswitchinterval(SWITCH_INTERVAL)
    executor = SingleThreadedExecutor()
    node = None
    code = 0
    try:
        if not early_signals:
            node = MooringMonitorNode()
            executor.add_node(node)
            spin_until_shutdown(executor)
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
        executor.shutdown()
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    if node is not None and node.computing():
        # A thread still in numpy/scipy (a 1000-mode analysis takes seconds) while the
        # interpreter finalizes can crash the exit (SIGSEGV, fresh36): everything is shut
        # down, so leave without finalizing.
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(code)
    return code


if __name__ == "__main__":
    sys.exit(main())
