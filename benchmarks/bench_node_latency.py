"""End-to-end latency of mooring_monitor: current published -> in-plane frequencies received.

The node runs as its own process (``python -m cable_buoy_ros.ros.mooring_monitor
--ros-args --params-file config/table1.yaml -p modes.model:=<model>``); this
process publishes one current at a time (sensor-data QoS, each one beyond the
deadband of the previous) and times until the node's
``~/in_plane_frequencies`` for it arrives (reliable, transient local), for
each frequency model.  The next current is sent once the node is idle again
(its last output, ``~/out_of_plane_damping_ratios``, arrived), unless ``--back-to-back``.  The
first ``--warmup`` changes are discarded.  The node prepares its fast path
(``physics.SpeedTable``) in the background; the timing starts once its status says
the fast path answered every current of a round of the 21 speeds used and has
no piece left to prepare (so the figures are those of a prepared node; ``--no-prepare`` times from the start).

For scale, ``relay`` in the same run is a bare rclpy node that subscribes to the
current and publishes one Float64MultiArray on ``~/in_plane_frequencies`` and one on
``~/out_of_plane_damping_ratios`` per current: the floor of any rclpy node on this
path.

    .venv/bin/python benchmarks/bench_node_latency.py [--changes 500] [--domain 97]

Prints median, p90, p99 and max per model.  Uses ROS_DOMAIN_ID ``--domain``
(default: $CABLE_BUOY_DOMAIN_BASE + 77, or 87) with localhost-only discovery.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path
import signal
import statistics
import subprocess
import sys
import time

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

MODELS = ("taut", "variable_tension", "full")

RELAY = """
import rclpy
from geometry_msgs.msg import TwistStamped
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from std_msgs.msg import Float64MultiArray
rclpy.init()
node = rclpy.create_node("mooring_monitor")
latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
first = node.create_publisher(Float64MultiArray, "~/in_plane_frequencies", latched)
last = node.create_publisher(Float64MultiArray, "~/out_of_plane_damping_ratios", latched)
def relay(msg):
    out = Float64MultiArray(data=[msg.twist.linear.x] * 6)
    first.publish(out)
    last.publish(out)
node.create_subscription(TwistStamped, "current", relay, qos_profile_sensor_data)
try:
    rclpy.spin(node)
except KeyboardInterrupt:
    pass
"""


def _node_env(domain: int) -> dict:
    env = dict(os.environ)
    env.update(ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               PYTHONUNBUFFERED="1")
    env["PYTHONPATH"] = os.pathsep.join([str(REPO)] + [p for p in env.get("PYTHONPATH", "")
                                                       .split(os.pathsep) if p])
    return env


def _percentile(values: list[float], q: float) -> float:
    ordered = sorted(values)
    index = min(len(ordered) - 1, max(0, int(round(q / 100.0 * (len(ordered) - 1)))))
    return ordered[index]


def measure(model: str, changes: int, warmup: int, domain: int,
            back_to_back: bool = False, prepare: bool = True) -> list[float]:
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import TwistStamped
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
    from std_msgs.msg import Float64MultiArray

    if model == "relay":
        command = [sys.executable, "-c", RELAY]
        prepare = False
    else:
        command = [sys.executable, "-m", "cable_buoy_ros.ros.mooring_monitor", "--ros-args",
                   "--params-file", str(REPO / "config" / "table1.yaml"),
                   "-p", f"modes.model:={model}", "-p", "stale_timeout:=600.0",
                   "--log-level", "warn"]
    node_process = subprocess.Popen(command, env=_node_env(domain), cwd=str(REPO),
                                    stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=domain)
    node = rclpy.create_node("latency_probe", context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    received: list[float] = []
    node.create_subscription(
        Float64MultiArray, "/mooring_monitor/in_plane_frequencies",
        lambda msg: received.append(time.perf_counter()),
        QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                   durability=DurabilityPolicy.TRANSIENT_LOCAL))
    finished: list[float] = []
    node.create_subscription(
        Float64MultiArray, "/mooring_monitor/out_of_plane_damping_ratios",
        lambda msg: finished.append(time.perf_counter()),
        QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                   durability=DurabilityPolicy.TRANSIENT_LOCAL))
    answers: list[int] = []
    preparing: list[bool] = []

    def on_diagnostics(msg):
        for status in msg.status:
            for pair in status.values:
                if pair.key == "fast path answers":
                    answers.append(int(pair.value.split("/")[0]))
                elif pair.key == "fast path pieces":
                    preparing.append(pair.value.endswith("preparing"))
    node.create_subscription(DiagnosticArray, "/diagnostics", on_diagnostics,
                             QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
    publisher = node.create_publisher(TwistStamped, "/current", qos_profile_sensor_data)
    try:
        deadline = time.monotonic() + 60.0
        while publisher.get_subscription_count() < 1 or \
                node.count_publishers("/mooring_monitor/in_plane_frequencies") < 1:
            if node_process.poll() is not None or time.monotonic() > deadline:
                raise RuntimeError("node did not start:\n" + node_process.stderr.read().decode())
            executor.spin_once(timeout_sec=0.05)
        latencies = []
        msg = TwistStamped()

        def send(i):
            # 0.2 .. 1.2 m/s, consecutive values 0.05 m/s or more apart (deadband 0.005)
            msg.twist.linear.x = 0.2 + 0.05 * ((i * 8) % 21)
            msg.twist.linear.y = 0.01 * (i % 3)
            stamp = (i + 1) * 1_000_000
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp, 1_000_000_000)
            publisher.publish(msg)

        sent_count = 0
        deadline = time.monotonic() + 900.0
        while prepare:
            # a round of the 21 speeds, one every 50 ms, then a status to read
            before = answers[-1] if answers else 0
            for _ in range(21):
                send(sent_count)
                sent_count += 1
                end = time.perf_counter() + 0.05
                while time.perf_counter() < end:
                    executor.spin_once(timeout_sec=0.01)
            end = time.perf_counter() + 1.5          # diagnostic_updater.period + slack
            count = len(answers)
            while len(answers) == count and time.perf_counter() < end:
                executor.spin_once(timeout_sec=0.05)
            if answers and answers[-1] - before >= 21 and not preparing[-1]:
                break
            if time.monotonic() > deadline:
                raise RuntimeError("the fast path was not ready after 900 s")
        for i in range(sent_count, sent_count + changes + warmup):
            before, finished_before = len(received), len(finished)
            sent = time.perf_counter()
            send(i)
            limit = sent + 5.0
            while len(received) == before:
                if time.perf_counter() > limit:   # best effort: a lost sample, send the next
                    break
                executor.spin_once(timeout_sec=0.01)
            else:
                if i >= sent_count + warmup:
                    latencies.append(received[before] - sent)
            # the damping ratios are the last of an analysis's outputs: the node is idle
            while not back_to_back and len(finished) == finished_before and \
                    time.perf_counter() < limit:
                executor.spin_once(timeout_sec=0.01)
        return latencies
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=context)
        node_process.send_signal(signal.SIGINT)
        try:
            node_process.wait(timeout=15)
        except subprocess.TimeoutExpired:
            node_process.kill()
            node_process.wait()


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--changes", type=int, default=500, help="timed changes per model")
    parser.add_argument("--warmup", type=int, default=20, help="discarded first changes")
    default_domain = int(os.environ.get("CABLE_BUOY_DOMAIN_BASE", "10")) + 77
    parser.add_argument("--domain", type=int, default=default_domain, help="ROS_DOMAIN_ID")
    parser.add_argument("--models", nargs="+", default=["relay", *MODELS],
                        choices=["relay", *MODELS])
    parser.add_argument("--no-prepare", action="store_true",
                        help="time from the start, while the fast path is being prepared")
    parser.add_argument("--back-to-back", action="store_true",
                        help="send the next current as soon as the frequencies arrive, not "
                             "when the node is idle again (includes the previous update's tail)")
    args = parser.parse_args(argv)
    print(f"mooring_monitor latency, current published -> ~/in_plane_frequencies received "
          f"({args.changes} changes per model, {os.cpu_count()} CPUs)")
    print(f"{'model':<18}{'n':>6}{'median ms':>12}{'p90 ms':>10}{'p99 ms':>10}{'max ms':>10}")
    for model in args.models:
        latencies = [1e3 * v for v in measure(model, args.changes, args.warmup, args.domain,
                                               args.back_to_back, not args.no_prepare)]
        if not latencies:
            print(f"{model:<18}{0:>6}  no samples")
            continue
        print(f"{model:<18}{len(latencies):>6}{statistics.median(latencies):>12.2f}"
              f"{_percentile(latencies, 90):>10.2f}{_percentile(latencies, 99):>10.2f}"
              f"{max(latencies):>10.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
