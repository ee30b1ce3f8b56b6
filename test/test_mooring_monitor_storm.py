"""mooring_monitor under an input storm, and its exit on SIGINT / SIGTERM.

The storm comes from a separate publisher process (>= 1 kHz for 10 s); this
process watches the node's memory, its outputs and a parameter change made
in the middle of the storm.
"""

from __future__ import annotations

import signal
import subprocess
import sys
import time

import pytest

from cable_buoy_ros.monitor.cdr import equilibrium_from_message, equilibrium_stamp_ns
from conftest import NodeProcess, node_command, node_environment

S = 1_000_000_000
STORM_RATE = 1200.0       # Hz: comfortably >= 1 kHz
STORM_SECONDS = 10.0
LAST_EAST = 0.77          # the storm's last current, outside the range of the others
RSS_GROWTH_LIMIT_KIB = 16 * 1024
PARAMETER_LATENCY_LIMIT = 1.0   # s

# A separate process: publishes TwistStamped currents on /current at RATE for SECONDS
# (east in [0.3, 0.5], stamps 1 ms apart), then one last current east = LAST, and prints
# "DONE <count> <elapsed> <last stamp ns>".
STORM_SCRIPT = r"""
import sys, time
import rclpy
from geometry_msgs.msg import TwistStamped
from rclpy.qos import qos_profile_sensor_data

rate, seconds, last_east = float(sys.argv[1]), float(sys.argv[2]), float(sys.argv[3])
rclpy.init()
node = rclpy.create_node("storm")
pub = node.create_publisher(TwistStamped, "/current", qos_profile_sensor_data)
deadline = time.monotonic() + 30.0
while pub.get_subscription_count() < 1:
    if time.monotonic() > deadline:
        sys.exit("no subscriber")
    time.sleep(0.01)
print("START", flush=True)
msg = TwistStamped()
base = 2_000_000 * 1_000_000_000
count = int(rate * seconds)
start = time.perf_counter()
for i in range(count + 1):
    stamp = base + i * 1_000_000
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp, 1_000_000_000)
    msg.twist.linear.x = last_east if i == count else 0.3 + 0.2 * ((i * 7919) % 1000) / 1000.0
    pub.publish(msg)
    target = start + (i + 1) / rate
    while True:
        remaining = target - time.perf_counter()
        if remaining <= 0:
            break
        if remaining > 0.002:
            time.sleep(remaining - 0.001)
elapsed = time.perf_counter() - start
print("DONE", count + 1, elapsed, stamp, flush=True)
node.destroy_node()
rclpy.try_shutdown()
"""


def start_storm(ros_domain, tmp_path, rate=STORM_RATE, seconds=STORM_SECONDS):
    out = open(tmp_path / "storm.out", "w+")
    process = subprocess.Popen(
        [sys.executable, "-c", STORM_SCRIPT, str(rate), str(seconds), str(LAST_EAST)],
        env=node_environment(ros_domain), stdout=out, stderr=subprocess.STDOUT)
    return process, out


def storm_output(out) -> str:
    out.flush()
    out.seek(0)
    return out.read()


def test_storm_bounded_memory_latest_current_and_responsive_parameters(
        ros, ros_domain, launch_node, tmp_path):
    from rcl_interfaces.srv import SetParameters
    from rclpy.parameter import Parameter
    from std_msgs.msg import Float64MultiArray

    from conftest import latched_qos

    node = launch_node()
    in_plane = ros.subscribe(Float64MultiArray, "/mooring_monitor/in_plane_frequencies",
                             latched_qos())
    equilibrium = ros.subscribe(Float64MultiArray, "/mooring_monitor/equilibrium",
                                latched_qos())
    storm, out = start_storm(ros_domain, tmp_path)
    try:
        ros.spin_until(lambda: "START" in storm_output(out) or storm.poll() is not None, 30,
                       "the storm to start")
        assert storm.poll() is None, storm_output(out)
        started = time.monotonic()
        ros.spin_until(lambda: len(equilibrium) > 0, 10, "outputs during the storm")

        client = ros._client(SetParameters, "/mooring_monitor/set_parameters")
        ros.spin_until(client.service_is_ready, 10, "parameter service")
        rss: list[tuple[float, int]] = []
        future = None
        requested = applied = None
        next_sample = time.monotonic()
        while storm.poll() is None:
            now = time.monotonic()
            if now >= next_sample:
                rss.append((now - started, node.rss_kib()))
                next_sample = now + 0.25
            if future is None and now - started > STORM_SECONDS / 2:
                request = SetParameters.Request(
                    parameters=[Parameter("modes.count", value=3).to_parameter_msg()])
                future = client.call_async(request)
                requested = time.monotonic()
            if requested is not None and applied is None and in_plane.latest is not None \
                    and len(in_plane.latest.data) == 3:
                applied = time.monotonic()
            ros.spin_once(0.01)
            in_plane.messages[:-1] = []      # keep the probe's own memory flat
            equilibrium.messages[:-1] = []
        text = storm_output(out)
        assert storm.returncode == 0, text
        count, elapsed, last_stamp = text.split("DONE", 1)[1].split()
        count, elapsed, last_stamp = int(count), float(elapsed), int(last_stamp)
    finally:
        if storm.poll() is None:
            storm.kill()
        storm.wait()
        out.close()

    # the storm was a storm: >= 1 kHz for >= 10 s
    assert elapsed >= STORM_SECONDS * 0.99 and count / elapsed >= 1000.0, (count, elapsed)

    # a parameter change in the middle of it was applied within a bounded time
    assert future is not None and future.done() and future.result().results[0].successful
    assert applied is not None, "modes.count = 3 never showed in the outputs during the storm"
    assert applied - requested < PARAMETER_LATENCY_LIMIT, applied - requested

    # memory: no growth beyond a bound once warmed up (first 2 s)
    warm = [kib for t, kib in rss if t >= 2.0]
    assert len(warm) >= 20
    assert max(warm) - warm[0] < RSS_GROWTH_LIMIT_KIB, (warm[0], max(warm))

    # after the storm the outputs are those of the LAST current (no stale work queued)
    def last_analysed():
        latest = equilibrium.latest
        if latest is None:
            return False
        values = equilibrium_from_message(latest)
        return equilibrium_stamp_ns(values) == last_stamp and values["current_east"] == LAST_EAST
    # (within 2 s: a queue of stale currents would take minutes to drain at ms per analysis)
    ros.spin_until(last_analysed, 2, "the analysis of the storm's last current")
    assert len(in_plane.latest.data) == 3
    # and nothing older arrives afterwards
    ros.spin_for(0.5)
    assert last_analysed()
    from diagnostic_msgs.msg import DiagnosticArray
    from conftest import status_of, values_of
    diagnostics = ros.subscribe(DiagnosticArray, "/diagnostics")
    ros.spin_until(lambda: len(diagnostics) > 0, 10, "diagnostics")
    analyses = values_of(status_of(diagnostics.latest))["analyses"]
    print(f"storm: {count} currents in {elapsed:.2f} s ({count / elapsed:.0f} Hz), "
          f"{analyses} analyses; parameter applied after {1e3 * (applied - requested):.1f} ms; "
          f"RSS {warm[0]} -> {max(warm)} KiB")


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_clean_exit_on_signal_while_busy(ros, ros_domain, monitor_io, launch_node, tmp_path,
                                         sig):
    node = launch_node()
    monitor_io.send_current(0.4, 0.0, 1 * S)
    monitor_io.wait_outputs(1 * S)
    storm, out = start_storm(ros_domain, tmp_path, rate=1000.0, seconds=5.0)
    try:
        ros.spin_until(lambda: "START" in storm_output(out), 30, "the storm to start")
        ros.spin_until(lambda: monitor_io.count() > 5, 10, "analyses of the storm")
        code = node.stop(sig)
    finally:
        storm.kill()
        storm.wait()
        out.close()
    output = node.output()
    assert code == 0, output[-3000:]
    assert "Traceback" not in output, output[-3000:]


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_a_signal_while_the_node_imports_is_a_clean_exit(ros_domain, tmp_path, sig):
    """SIGINT or SIGTERM 0.3 s after ``ros2 run`` (its console script), while numpy, scipy
    and rclpy import (about 2 s here): exit 0 and no traceback, as once it runs (it was a
    KeyboardInterrupt traceback from inside an import, status -2, or status -15)."""
    process = NodeProcess(node_command(), node_environment(ros_domain), tmp_path)
    try:
        time.sleep(0.3)            # deliberately early: the point is the import
        assert process.stop(sig) == 0, process.output()
        assert "Traceback" not in process.output(), process.output()
    finally:
        process.close()


def test_sigusr1_prints_every_threads_stack_and_the_node_goes_on(ros, monitor_io,
                                                                  launch_node):
    """``kill -USR1``: the stacks of the node's threads on stderr (its executor, the analysis
    worker, the fast path's preparer), and the node still answers; SIGINT then exits 0."""
    node = launch_node()
    node.process.send_signal(signal.SIGUSR1)
    ros.spin_until(lambda: node.stderr().count("(most recent call first)") >= 3, 10,
                   "the threads' stacks")
    stacks = node.stderr()
    assert "mooring_monitor.py" in stacks and "_run" in stacks, stacks[-3000:]
    assert node.running()
    monitor_io.send_current(0.4, 0.0, 1 * S)
    monitor_io.wait_outputs(1 * S)
    assert node.stop(signal.SIGINT) == 0


def test_spinning_ends_when_the_context_is_shut_down_without_waking_the_executor(ros_domain):
    """At SIGINT rclpy's signal thread wakes the executors, then shuts the contexts down from
    C++, calling none of their on-shutdown callbacks (executor.wake).  An executor back in its
    wait by then, with no timer due (simulated time, /clock stopped), must still stop: within
    SHUTDOWN_CHECK_PERIOD.  ``rclpy.spin`` would wait for ever (the test then fails)."""
    import threading

    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions

    from cable_buoy_ros.ros.mooring_monitor import SHUTDOWN_CHECK_PERIOD, spin_until_shutdown

    context = rclpy.Context()
    rclpy.init(context=context, domain_id=ros_domain,
               signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node("idle_monitor", context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    spun = threading.Event()
    woken = node.create_guard_condition(spun.set)
    errors = []

    def spin():
        try:
            spin_until_shutdown(executor)
        except Exception as exc:   # a wait set made on the shut-down context: also an end
            errors.append(exc)

    spinner = threading.Thread(target=spin, daemon=True)
    spinner.start()
    try:
        woken.trigger()
        assert spun.wait(10.0), "the executor ran no callback"
        time.sleep(0.2)            # long enough for it to be back in its wait, no timer due
        handle = context._Context__context   # the C++ context, as rclpy's signal thread has it
        with handle:
            handle.shutdown()
        started = time.monotonic()
        spinner.join(timeout=SHUTDOWN_CHECK_PERIOD + 5.0)
        assert not spinner.is_alive(), "the executor still waits after the context's shutdown"
        assert time.monotonic() - started <= SHUTDOWN_CHECK_PERIOD + 1.0
        assert not errors or not context.ok(), errors
    finally:
        executor.shutdown(timeout_sec=1.0)
        node.destroy_node()
        context.try_shutdown()
