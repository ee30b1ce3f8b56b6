"""Shared ROS 2 process-level test fixtures (real DDS, no mocks).

Every test that touches ROS gets its own DDS domain and talks to real
processes over localhost, so tests cannot see each other's traffic and a
test run cannot see another engineer's.

Fixtures and helpers
--------------------
``ros_domain`` (fixture) -> int
    A fresh ``ROS_DOMAIN_ID`` for this test, also exported (monkeypatch) in
    ``os.environ`` together with ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``.
    Ids are ``CABLE_BUOY_DOMAIN_BASE`` (env var, default 10) plus a per-run
    counter, wrapping below 230.  Give concurrent test runs different bases
    (e.g. ``export CABLE_BUOY_DOMAIN_BASE=20``); domains above 101 may collide
    with Linux ephemeral ports, so keep runs' ranges small.
``ros`` (fixture) -> :class:`RosHarness`
    An rclpy node ``test_probe`` in its own ``rclpy.Context`` (domain id
    passed through ``rclpy.init(domain_id=...)``), with its own executor,
    spun only inside the harness's waiting helpers (single-threaded, no
    background thread): ``publisher``, ``subscribe`` (an :class:`Inbox`),
    ``spin_until(predicate, timeout)``, ``wait_for_subscribers``,
    ``set_parameters`` / ``get_parameters`` through the node's real
    parameter services, ``diagnostics`` helpers.
``monitor_io`` (fixture) -> :class:`MonitorIO`
    Subscriptions to every output of the node and publishers for its inputs,
    with waits keyed on the input stamp (``wait_equilibrium``,
    ``wait_analysis_status``) and ``late_join`` (a new subscription's latched
    message).
``launch_node`` (fixture) -> callable
    ``launch_node(*ros_args, params=None, wait=True, node=...)`` starts the
    ``mooring_monitor`` node as a real subprocess, ``--ros-args
    --params-file config/table1.yaml`` plus ``-p name:=value`` for each
    ``params`` item and any extra ``ros_args``, and (``wait=True``) waits until
    its diagnostics arrive and its parameter services answer.  Returns a
    :class:`NodeProcess`.  At teardown every node still running is stopped
    with SIGINT and must exit with status 0 and no ``Traceback`` on stderr.
:func:`node_command`, :func:`node_environment`
    The command line and environment used, for tests that run a process
    themselves (bag tools, benchmarks).

The node runs as ``<venv>/bin/mooring_monitor`` if that console script
exists, else ``python -m cable_buoy_ros.ros.mooring_monitor``; the repository is
put first on ``PYTHONPATH`` so the tree under test is what runs.
"""

from __future__ import annotations

import itertools
import math
import os
from pathlib import Path
import signal
import subprocess
import sys
import tempfile
import time
from typing import Any, Callable

import pytest

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

PARAMS_FILE = REPO / "config" / "table1.yaml"

# Fast DDS (rmw_fastrtps_cpp, Jazzy: Fast DDS 2.14) reads its default participant profile from
# this variable when its first participant is made: in this process (the probes) and, through
# node_environment, in every node and bag tool the tests start.  A profile of the user's wins.
os.environ.setdefault("FASTRTPS_DEFAULT_PROFILES_FILE",
                      str(REPO / "test" / "data" / "fast_discovery.xml"))

# The tests compute in-process as the node, CLI and replay do: with one BLAS thread (their
# default, blas_threads).  Threaded OpenBLAS on a busy 2-core machine is 10-100x slower.
from cable_buoy_ros.monitor.threads import limit_blas_threads  # noqa: E402
limit_blas_threads()


def table1(**changes):
    """SystemParameters and AnalysisSettings of config/table1.yaml with dotted-name changes."""
    from cable_buoy_ros.tools.cli import load_model
    from cable_buoy_ros.physics import settings_from_mapping, system_from_mapping
    system, settings = load_model(PARAMS_FILE)
    return system_from_mapping(changes, system), settings_from_mapping(changes, settings)


def volume_for_weight_ratio(ratio: float, system=None) -> float:
    """Buoy volume giving R_w = ratio (eq 21 solved for V_B), default the Table 1 system."""
    s = system or table1()[0]
    return (ratio * s.cable_wet_weight_per_length * s.cable.length + s.buoy.mass * s.gravity) \
        / (s.water_density * s.gravity)


def worst_differences(title: str, width: int):
    """``(record, report)`` for a test module: ``record(name, value)`` keeps the largest
    value per name, and ``report`` (assign it to a module name: an autouse module fixture)
    prints them under ``title`` after the module's tests."""
    worst: dict[str, float] = {}

    def record(name: str, value) -> None:
        worst[name] = max(worst.get(name, 0.0), float(value))

    @pytest.fixture(scope="module", autouse=True)
    def report():
        yield
        print(f"\n{title}")
        for name, value in sorted(worst.items()):
            print(f"  {name:<{width}s} {value:.2e}")

    return record, report

NODE_NAME = "mooring_monitor"
DOMAIN_LIMIT = 230
STARTUP_TIMEOUT = 30.0
STOP_TIMEOUT = 15.0

_domain_counter = itertools.count()


def allocate_domain_id() -> int:
    """Next domain id of this test run: base + counter, wrapped below DOMAIN_LIMIT."""
    base = int(os.environ.get("CABLE_BUOY_DOMAIN_BASE", "10"))
    if not 0 <= base < DOMAIN_LIMIT:
        raise ValueError(f"CABLE_BUOY_DOMAIN_BASE = {base} must be in [0, {DOMAIN_LIMIT})")
    return base + next(_domain_counter) % (DOMAIN_LIMIT - base)


def node_command(*ros_args: str, params: dict | None = None,
                 params_file: Path | str | None = PARAMS_FILE) -> list[str]:
    """Command line of the node with ``--ros-args`` (params file, ``-p`` items, extras)."""
    script = Path(sys.executable).parent / NODE_NAME
    if script.is_file() and os.access(script, os.X_OK):
        command = [str(script)]
    else:
        command = [sys.executable, "-m", "cable_buoy_ros.ros.mooring_monitor"]
    command.append("--ros-args")
    if params_file is not None:
        command += ["--params-file", str(params_file)]
    for name, value in (params or {}).items():
        command += ["-p", f"{name}:={_ros_arg_value(value)}"]
    command += list(ros_args)
    return command


def _ros_arg_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value) if math.isfinite(value) else str(value)
    return str(value)


def node_environment(domain_id: int) -> dict[str, str]:
    """Environment for a ROS subprocess in ``domain_id``, localhost discovery only."""
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(domain_id)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env.pop("ROS_STATIC_PEERS", None)
    env["PYTHONPATH"] = os.pathsep.join(
        [str(REPO)] + [p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p])
    env["PYTHONUNBUFFERED"] = "1"
    env.setdefault("RCUTILS_COLORIZED_OUTPUT", "0")
    return env


class NodeProcess:
    """A running node subprocess; stdout/stderr go to files (no pipe can fill up)."""

    def __init__(self, command: list[str], env: dict[str, str], workdir: Path) -> None:
        self.command = command
        self._out = tempfile.NamedTemporaryFile("w+b", dir=workdir, prefix="node-",
                                                suffix=".out", delete=False)
        self._err = tempfile.NamedTemporaryFile("w+b", dir=workdir, prefix="node-",
                                                suffix=".err", delete=False)
        self.process = subprocess.Popen(command, env=env, cwd=str(REPO), stdin=subprocess.DEVNULL,
                                        stdout=self._out, stderr=self._err)
        self.returncode: int | None = None

    @property
    def pid(self) -> int:
        return self.process.pid

    def running(self) -> bool:
        return self.process.poll() is None

    def stdout(self) -> str:
        return Path(self._out.name).read_text(errors="replace")

    def stderr(self) -> str:
        return Path(self._err.name).read_text(errors="replace")

    def output(self) -> str:
        return self.stdout() + self.stderr()

    def rss_kib(self) -> int:
        """Resident set size of the node process [KiB] (Linux /proc)."""
        for line in Path(f"/proc/{self.pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
        raise RuntimeError("no VmRSS")

    def wait(self, timeout: float = STOP_TIMEOUT) -> int:
        self.returncode = self.process.wait(timeout=timeout)
        return self.returncode

    def stop(self, sig: int = signal.SIGINT, timeout: float = STOP_TIMEOUT) -> int:
        """Send ``sig`` and wait for the exit; kill (and fail, with the stacks of its threads
        that SIGUSR1 makes the node print) if it does not exit."""
        if self.running():
            self.process.send_signal(sig)
            try:
                self.process.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                self.process.send_signal(signal.SIGUSR1)
                time.sleep(1.0)
                self.process.kill()
                self.process.wait()
                raise AssertionError(f"node did not exit within {timeout} s of signal {sig} "
                                     f"(its threads' stacks at the end):\n"
                                     + self.output()[-8000:])
        self.returncode = self.process.returncode
        return self.returncode

    def close(self) -> None:
        if self.running():
            self.process.kill()
            self.process.wait()
        for f in (self._out, self._err):
            f.close()


class Inbox:
    """Messages received on one subscription, oldest first."""

    def __init__(self) -> None:
        self.messages: list = []

    def __call__(self, msg) -> None:
        self.messages.append(msg)

    def __len__(self) -> int:
        return len(self.messages)

    @property
    def latest(self):
        return self.messages[-1] if self.messages else None

    def clear(self) -> None:
        self.messages.clear()


class RosHarness:
    """An rclpy node in its own context and domain, spun only while waiting."""

    def __init__(self, domain_id: int, name: str = "test_probe") -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor

        self.domain_id = domain_id
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = rclpy.create_node(name, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._clients: dict = {}

    # ------------------------------------------------------------ plumbing
    def close(self) -> None:
        import rclpy

        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)

    def spin_once(self, timeout: float = 0.02) -> None:
        self.executor.spin_once(timeout_sec=timeout)

    def spin_for(self, seconds: float) -> None:
        """Spin for a fixed time (only to let *absent* messages not arrive)."""
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.spin_once(min(0.02, max(end - time.monotonic(), 0.0)))

    def spin_until(self, predicate: Callable[[], Any], timeout: float = 10.0,
                   message: str = "condition") -> Any:
        """Spin until ``predicate()`` is truthy; return its value or fail after ``timeout``."""
        end = time.monotonic() + timeout
        while True:
            value = predicate()
            if value:
                return value
            if time.monotonic() > end:
                raise AssertionError(f"timed out after {timeout} s waiting for {message}")
            self.spin_once()

    # ------------------------------------------------------------ topics
    def publisher(self, msg_type, topic: str, qos=None):
        from rclpy.qos import qos_profile_sensor_data

        return self.node.create_publisher(msg_type, topic, qos or qos_profile_sensor_data)

    def subscribe(self, msg_type, topic: str, qos=None) -> Inbox:
        """Subscribe (default: reliable, transient local, depth 1 = the node's outputs)."""
        inbox = Inbox()
        self.node.create_subscription(msg_type, topic, inbox, qos or latched_qos())
        return inbox

    def wait_for_subscribers(self, publisher, count: int = 1, timeout: float = 10.0) -> None:
        self.spin_until(lambda: publisher.get_subscription_count() >= count, timeout,
                        f"{count} subscriber(s) on {publisher.topic_name}")

    # ------------------------------------------------------------ parameters
    def _client(self, srv_type, name: str):
        key = (srv_type, name)
        if key not in self._clients:
            self._clients[key] = self.node.create_client(srv_type, name)
        return self._clients[key]

    def call(self, srv_type, name: str, request, timeout: float = 10.0):
        client = self._client(srv_type, name)
        self.spin_until(client.service_is_ready, timeout, f"service {name}")
        future = client.call_async(request)
        self.spin_until(future.done, timeout, f"response of {name}")
        return future.result()

    def set_parameters(self, values: dict, node: str = NODE_NAME, atomically: bool = False,
                       timeout: float = 10.0):
        """Set parameters through ``/<node>/set_parameters`` (what ``ros2 param set`` does).

        Returns the list of rcl_interfaces/SetParametersResult (one per value),
        or a single result with ``atomically=True``.
        """
        from rcl_interfaces.srv import SetParameters, SetParametersAtomically
        from rclpy.parameter import Parameter

        parameters = [Parameter(name, value=value).to_parameter_msg()
                      for name, value in values.items()]
        if atomically:
            response = self.call(SetParametersAtomically, f"/{node}/set_parameters_atomically",
                                 SetParametersAtomically.Request(parameters=parameters), timeout)
            return response.result
        response = self.call(SetParameters, f"/{node}/set_parameters",
                             SetParameters.Request(parameters=parameters), timeout)
        return list(response.results)

    def get_parameters(self, names: list[str], node: str = NODE_NAME,
                       timeout: float = 10.0) -> dict:
        """Values of ``names`` through ``/<node>/get_parameters`` (rcl ParameterValue msgs)."""
        from rcl_interfaces.srv import GetParameters

        response = self.call(GetParameters, f"/{node}/get_parameters",
                             GetParameters.Request(names=list(names)), timeout)
        return dict(zip(names, response.values))


def latched_qos(depth: int = 1):
    """The node's output QoS: reliable, transient local, keep last 1 (``depth``)."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    return QoSProfile(reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL,
                      history=HistoryPolicy.KEEP_LAST, depth=depth)


def parameter_value(msg) -> Any:
    """Python value of an rcl_interfaces/ParameterValue message."""
    from rclpy.parameter import parameter_value_to_python

    return parameter_value_to_python(msg)


def status_of(array, name_prefix: str = f"/{NODE_NAME}: "):
    """The DiagnosticStatus of the node in a DiagnosticArray (or None)."""
    for status in array.status:
        if status.name.startswith(name_prefix):
            return status
    return None


def level_of(status) -> int:
    level = status.level
    return level[0] if isinstance(level, (bytes, bytearray)) else int(level)


def values_of(status) -> dict[str, str]:
    return {kv.key: kv.value for kv in status.values}


# ---------------------------------------------------------------- fixtures
@pytest.fixture
def ros_domain(monkeypatch) -> int:
    domain_id = allocate_domain_id()
    monkeypatch.setenv("ROS_DOMAIN_ID", str(domain_id))
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    monkeypatch.delenv("ROS_STATIC_PEERS", raising=False)
    return domain_id


@pytest.fixture
def ros(ros_domain):
    harness = RosHarness(ros_domain)
    try:
        yield harness
    finally:
        harness.close()


@pytest.fixture
def params_file() -> Path:
    assert PARAMS_FILE.is_file(), f"{PARAMS_FILE} is missing"
    return PARAMS_FILE


@pytest.fixture
def launch_node(ros, ros_domain, tmp_path, params_file):
    """Factory that starts ``mooring_monitor`` subprocesses (see the module docstring)."""
    from diagnostic_msgs.msg import DiagnosticArray

    started: list[NodeProcess] = []

    def launch(*ros_args: str, params: dict | None = None, wait: bool = True,
               node: str = NODE_NAME, timeout: float = STARTUP_TIMEOUT) -> NodeProcess:
        process = NodeProcess(node_command(*ros_args, params=params, params_file=params_file),
                              node_environment(ros_domain), tmp_path)
        started.append(process)
        if wait:
            from rcl_interfaces.srv import GetParameters

            diagnostics = Inbox()
            subscription = ros.node.create_subscription(DiagnosticArray, "/diagnostics",
                                                        diagnostics, latched_qos())

            def ready():
                if not process.running():
                    raise AssertionError(f"node exited with {process.process.returncode}:\n"
                                         + process.output()[-3000:])
                return any(status_of(m, f"/{node.strip('/')}: ") is not None
                           for m in diagnostics.messages)

            try:
                ros.spin_until(ready, timeout, "the node's first diagnostics")
            finally:
                ros.node.destroy_subscription(subscription)
            client = ros._client(GetParameters, f"/{node}/get_parameters")
            ros.spin_until(client.service_is_ready, timeout, "the node's parameter services")
        return process

    yield launch

    problems = []
    for process in started:
        try:
            found = []
            if process.running():
                code = process.stop(signal.SIGINT)
                if code != 0:
                    found.append(f"exit status {code} after SIGINT")
            if "Traceback" in process.output():
                found.append("Traceback in the node's output")
            if found:
                problems += found + [process.output()[-4000:]]
        finally:
            process.close()
    assert not problems, "\n".join(problems)


class MonitorIO:
    """Publishers and subscriptions for every topic of one ``mooring_monitor`` node.

    ``inbox[name]`` collects ``in_plane``, ``out_of_plane``, ``equilibrium``,
    ``cable_shape``, ``markers`` and ``diagnostics`` (the node's own statuses
    only).  ``send_current`` publishes a TwistStamped (sensor-data QoS, after
    the node's subscription matched); ``send_parameters`` a YAML String.
    """

    TOPICS = {   # relative to the node's fully qualified name (/diagnostics is absolute)
        "in_plane": ("std_msgs.msg", "Float64MultiArray", "in_plane_frequencies"),
        "out_of_plane": ("std_msgs.msg", "Float64MultiArray", "out_of_plane_frequencies"),
        "equilibrium": ("std_msgs.msg", "Float64MultiArray", "equilibrium"),
        "cable_shape": ("nav_msgs.msg", "Path", "cable_shape"),
        "markers": ("visualization_msgs.msg", "MarkerArray", "markers"),
        "in_plane_damping": ("std_msgs.msg", "Float64MultiArray", "in_plane_damping_ratios"),
        "out_of_plane_damping": ("std_msgs.msg", "Float64MultiArray",
                                 "out_of_plane_damping_ratios"),
        "diagnostics": ("diagnostic_msgs.msg", "DiagnosticArray", "/diagnostics"),
    }

    def __init__(self, ros: RosHarness, namespace: str = "") -> None:
        from geometry_msgs.msg import TwistStamped
        from std_msgs.msg import String

        self.ros = ros
        node = f"{namespace}/{NODE_NAME}"
        self.status_name = f"{node}: "   # prefix of the node's diagnostic status name
        self.topics = {name: topic if topic.startswith("/") else f"{node}/{topic}"
                       for name, (_, _, topic) in self.TOPICS.items()}
        # deep reader history: every message is kept even if two arrive between spins
        self.inbox = {name: ros.subscribe(self.msg_type(name), topic, latched_qos(depth=100))
                      for name, topic in self.topics.items()}
        self.current_pub = ros.publisher(TwistStamped, f"{namespace}/current")
        self.parameters_pub = ros.publisher(String, f"{namespace}/buoy_parameters",
                                            _reliable_qos())

    @classmethod
    def msg_type(cls, name: str):
        import importlib

        module, type_name, _ = cls.TOPICS[name]
        return getattr(importlib.import_module(module), type_name)

    def send_current(self, east: float, north: float, stamp_ns: int, frame_id: str = "enu"):
        from geometry_msgs.msg import TwistStamped

        self.ros.wait_for_subscribers(self.current_pub)
        msg = TwistStamped()
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(int(stamp_ns), 1_000_000_000)
        msg.header.frame_id = frame_id
        msg.twist.linear.x = float(east)
        msg.twist.linear.y = float(north)
        self.current_pub.publish(msg)
        return msg

    def send_parameters(self, text: str) -> None:
        from std_msgs.msg import String

        self.ros.wait_for_subscribers(self.parameters_pub)
        self.parameters_pub.publish(String(data=text))

    def statuses(self) -> list:
        return [s for s in (status_of(m, self.status_name)
                            for m in self.inbox["diagnostics"].messages) if s]

    def wait_status(self, predicate: Callable, timeout: float = 10.0, message: str = "status"):
        """Wait for a diagnostic status of the node satisfying ``predicate`` (newest wins)."""
        def find():
            for status in reversed(self.statuses()):
                if predicate(status):
                    return status
            return None
        try:
            return self.ros.spin_until(find, timeout, message)
        except AssertionError:
            last = self.statuses()[-1:] or [None]
            raise AssertionError(f"timed out waiting for {message}; last status: "
                                 f"{_status_text(last[0])}") from None

    ANALYSIS_OUTPUTS = ("in_plane", "out_of_plane", "equilibrium", "cable_shape", "markers",
                        "in_plane_damping", "out_of_plane_damping")

    def count(self) -> int:
        """Number of analyses whose outputs were received so far (~/equilibrium messages)."""
        return len(self.inbox["equilibrium"])

    def wait_outputs(self, stamp_ns: int, timeout: float = 10.0, newer_than: int | None = None
                     ) -> dict:
        """Wait for all seven outputs of the analysis of the current stamped ``stamp_ns``.

        The node publishes one of each per analysis, so once the stamped ones
        carry ``stamp_ns`` and every topic has the same message count, the
        latest message of each topic belongs to that analysis.  With
        ``newer_than=n`` (a :meth:`count`) it must also be a new analysis: a
        parameter change re-analyses the same current, with the same stamp.
        Returns ``{name: message}``.
        """
        if newer_than is None:
            self.wait_equilibrium(stamp_ns, timeout)

        def complete():
            if newer_than is not None and self.count() <= newer_than:
                return False
            counts = {len(self.inbox[name]) for name in self.ANALYSIS_OUTPUTS}
            shape = self.inbox["cable_shape"].latest
            markers = self.inbox["markers"].latest
            return len(counts) == 1 and shape is not None and markers is not None and \
                _stamp_ns(shape.header.stamp) == stamp_ns and \
                all(_stamp_ns(m.header.stamp) == stamp_ns for m in markers.markers)
        self.ros.spin_until(complete, timeout, f"all outputs for stamp {stamp_ns}")
        return {name: self.inbox[name].latest for name in self.ANALYSIS_OUTPUTS}

    def wait_equilibrium(self, stamp_ns: int, timeout: float = 10.0):
        """Wait for the ~/equilibrium message computed for the current stamped ``stamp_ns``."""
        from cable_buoy_ros.monitor.cdr import equilibrium_from_message, equilibrium_stamp_ns

        def find():
            for msg in reversed(self.inbox["equilibrium"].messages):
                if equilibrium_stamp_ns(equilibrium_from_message(msg)) == stamp_ns:
                    return msg
            return None
        return self.ros.spin_until(find, timeout, f"equilibrium for stamp {stamp_ns}")

    def wait_analysis_status(self, stamp_ns: int, timeout: float = 10.0):
        """Wait for the status published after analysing the current stamped ``stamp_ns``."""
        text = f"{stamp_ns / 1e9:.9f}"
        return self.wait_status(lambda s: values_of(s).get("analysis stamp [s]") == text,
                                timeout, f"status of the analysis at {text} s")

    def late_join(self, name: str, timeout: float = 10.0):
        """A fresh subscription's first (latched) message on output ``name``."""
        inbox = self.ros.subscribe(self.msg_type(name), self.topics[name])
        self.ros.spin_until(lambda: len(inbox) > 0, timeout, f"latched {name}")
        return inbox.messages[0]


def _stamp_ns(stamp) -> int:
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def _status_text(status) -> str:
    if status is None:
        return "none"
    return f"level {level_of(status)}: {status.message}"


def _reliable_qos():
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    return QoSProfile(reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE,
                      history=HistoryPolicy.KEEP_LAST, depth=10)


@pytest.fixture
def monitor_io(ros) -> MonitorIO:
    """:class:`MonitorIO` on the ``ros`` harness (create it before launching the node)."""
    return MonitorIO(ros)
