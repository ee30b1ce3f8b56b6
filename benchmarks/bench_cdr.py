"""Per-message cost of cable_buoy_ros.monitor.cdr against rclpy (test/rclpy_messages.py + serialize_message).

    python benchmarks/bench_cdr.py

Prints microseconds per message (best of several timeit repeats) for the batched
analysis outputs of 1000 Table 1 analyses (all seven messages together), the
diagnostics message of a real monitor status (36 key/values, 1.4 kB of text)
and the TwistStamped decoder, each next to the rclpy path it replaces.  The
analysis outputs are broken down into the encoders (on arrays gathered
beforehand) and the rest: reading the Analysis objects, whose ``shape_enu`` and
``anchor_load_enu`` are physics properties computed anew on every access.
"""

import sys
import timeit
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from geometry_msgs.msg import TwistStamped  # noqa: E402
from rclpy.serialization import deserialize_message, serialize_message  # noqa: E402

from cable_buoy_ros import physics  # noqa: E402
from cable_buoy_ros.monitor import cdr  # noqa: E402
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "test"))
import rclpy_messages as messages  # noqa: E402
from cable_buoy_ros.tools.cli import load_model  # noqa: E402
from cable_buoy_ros.monitor.monitor import Monitor  # noqa: E402
from cable_buoy_ros.ros.messages import current_from_twist  # noqa: E402

GOALS_US = {"analysis_outputs": 15.0, "diagnostic_array": 10.0, "decode_twist_stamped": 2.0}
BATCH = 1000
DISTINCT = 100   # analyses computed; the batch repeats them (the encoders do not care)


def best_us(function, number: int, per_call: int = 1, repeat: int = 7) -> float:
    """Best time of ``function`` over ``repeat`` runs, in microseconds per message."""
    return min(timeit.repeat(function, number=number, repeat=repeat)) / (number * per_call) * 1e6


def report(name: str, fast_us: float, rclpy_us: float) -> None:
    goal = GOALS_US[name]
    verdict = "met" if fast_us <= goal else "MISSED"
    print(f"{name:30s} cdr {fast_us:7.2f} us   rclpy {rclpy_us:8.1f} us   "
          f"speedup {rclpy_us / fast_us:4.0f}x   goal <= {goal:g} us: {verdict}")


def detail(name: str, us: float) -> None:
    print(f"  {name:40s} {us:7.2f} us")


# ------------------------------------------------------------ analysis outputs
system, settings = load_model(REPO / "config" / "table1.yaml")
rng = np.random.default_rng(0)
speeds, headings = rng.uniform(0.0, 2.0, DISTINCT), rng.uniform(-np.pi, np.pi, DISTINCT)
distinct = [physics.analyze(system, float(v * np.cos(h)), float(v * np.sin(h)), settings)
            for v, h in zip(speeds, headings)]
analyses = [distinct[k % DISTINCT] for k in range(BATCH)]
stamps = [1_700_000_000_000_000_000 + 1_000_000_000 * k for k in range(BATCH)]
diameters = [system.buoy.diameter] * BATCH
print(f"{BATCH} analyses: {len(analyses[0].shape_enu)} cable points, "
      f"{len(analyses[0].in_plane_hz)} modes, model {settings.model}")

total = best_us(lambda: cdr.analysis_outputs(analyses, stamps, "anchor", diameters), 1, BATCH)
sample = analyses[:20]
rclpy_total = best_us(
    lambda: [serialize_message(msg) for a, s in zip(sample, stamps)
             for msg in vars(messages.analysis_outputs(a, s, "anchor", 0.6)).values()],
    1, len(sample), repeat=3)
report("analysis_outputs", total, rclpy_total)

shapes = np.array([a.shape_enu for a in analyses])
tension = np.array([a.equilibrium.tension for a in analyses])
in_plane = np.array([a.in_plane_hz for a in analyses])
values = [cdr.equilibrium_values(a, s) for a, s in zip(analyses, stamps)]
encoders = {
    "frequencies (in-plane and out-of-plane)": lambda: (
        cdr.frequencies(in_plane, cdr.IN_PLANE_LABEL),
        cdr.frequencies(in_plane, cdr.OUT_OF_PLANE_LABEL)),
    "equilibrium": lambda: cdr.equilibrium(values),
    "paths": lambda: cdr.paths(stamps, shapes, "anchor"),
    "marker_arrays": lambda: cdr.marker_arrays(
        stamps, shapes, tension, diameters, shapes[:, -1], tension[:, -1], tension[:, 0],
        in_plane[:, 0].tolist(), "anchor"),
}
encoding = 0.0
for name, function in encoders.items():
    us = best_us(function, 1, BATCH)
    encoding += us
    detail(name, us)
detail("reading the analyses (the rest)", total - encoding)
detail("  of which Analysis.shape_enu", best_us(lambda: [a.shape_enu for a in analyses], 1, BATCH))
detail("  of which Analysis.anchor_load_enu",
       best_us(lambda: [a.anchor_load_enu for a in analyses], 1, BATCH))

# ----------------------------------------------------------------- diagnostics
monitor = Monitor(start_ns=0)
monitor.on_current(1.0, 0.3, 5_000_000_000, 5_000_000_000)
status = monitor.status(5_100_000_000)
name = "mooring_monitor: cable-buoy mooring"
print(f"diagnostics: {len(status.values)} key/values, "
      f"{sum(len(k) + len(v) for k, v in status.values)} characters")
report("diagnostic_array",
       best_us(lambda: cdr.diagnostic_array(5_100_000_000, status.level, name, status.message,
                                            "anchor", status.values), 2000),
       best_us(lambda: serialize_message(messages.diagnostic_array(status, 5_100_000_000, name,
                                                                   "anchor")), 200))

# --------------------------------------------------------------------- decoder
twist = TwistStamped()
twist.header.frame_id = "current_meter"
twist.header.stamp.sec, twist.header.stamp.nanosec = 1_700_000_000, 5
twist.twist.linear.x, twist.twist.linear.y = 0.8, -0.3
data = serialize_message(twist)
report("decode_twist_stamped",
       best_us(lambda: cdr.decode_twist_stamped(data), 100_000),
       best_us(lambda: current_from_twist(deserialize_message(data, TwistStamped)),
               10_000))
