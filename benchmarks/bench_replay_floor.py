"""Lower bound of the offline replay's cost per message in CPython (why 20 000 msg/s is missed).

    python benchmarks/bench_replay_floor.py [--repeat 7]

``bench_replay.py`` measures the replay itself (about 150-180 us per message
with the output bag).  This script measures what the same output would cost
at the least: every step done by the cheapest CPython/numpy means, on the
real data (Table 1, taut model, the currents of the sample record, the real
status text and message sizes), with no Python object per message beyond the
bytes written:

* physics: the vectorised equilibrium, its closed-form comparison, the
  modes and the windowed shedding screen of ``analyze_batch`` for blocks of
  currents, without the Analysis objects (the screen's own small result
  objects, about 4 us per current, are left in);
* status text: the status's numbers formatted by one %-template per message;
* diagnostics CDR: ``cdr.diagnostic_array`` (table lookups and one join);
* analysis outputs: the ``cdr`` encoders on arrays gathered beforehand
  (what a replay without Analysis objects would hand them);
* writing: packing the mcap headers of the 7 records per message (5 outputs,
  diagnostics, the copied input) and joining them, without indexes or I/O;
* reading: unpacking one record header and slicing its data;
* decoding the current, and the deadband test.

The sum is a floor: the replay cannot be faster than it in pure Python on
this machine, whatever its structure.  Prints microseconds per message
(best of ``--repeat`` runs) and the rate the floor allows against the goal.
"""

from __future__ import annotations

import argparse
import math
import re
import struct
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from cable_buoy_ros import cdr, physics  # noqa: E402
from cable_buoy_ros.monitor import Monitor  # noqa: E402
from cable_buoy_ros.physics.analysis import BATCH_BLOCK, _taut_modes  # noqa: E402
from cable_buoy_ros.physics.equilibrium import compare_closed_form, solve_equilibrium  # noqa: E402
from cable_buoy_ros.replay import config_from_params_file  # noqa: E402
from cable_buoy_ros.sample_record import SampleRecordConfig, generate_current  # noqa: E402

GOAL = 20_000.0   # messages/s, taut
MESSAGES = 4096
RECORDS_PER_MESSAGE = 7
NUMBER = re.compile(r"-?\d+(?:\.\d+)?(?:e[-+]\d+)?")


def best_us(function, count: int, repeat: int) -> float:
    """Best of ``repeat`` runs of ``function()``, in microseconds per item of ``count``."""
    best = math.inf
    for _ in range(repeat):
        start = time.perf_counter()
        function()
        best = min(best, time.perf_counter() - start)
    return best / count * 1e6


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=7)
    args = parser.parse_args(argv)

    config = config_from_params_file(REPO / "config" / "table1.yaml")
    config.parameters["modes.model"] = "taut"
    monitor = Monitor(config.parameters, config.options)
    system, settings = monitor.system, monitor.settings
    record = generate_current(SampleRecordConfig(hours=MESSAGES / 3600.0))
    east, north = record.east[:MESSAGES], record.north[:MESSAGES]
    speeds = np.hypot(east, north)

    # the real outputs of these currents: statuses and message sizes
    statuses, stamps = [], []
    for k, (e, n) in enumerate(zip(east.tolist(), north.tolist())):
        monitor.update_current(e, n, (k + 1) * 10**9)
        statuses.append(monitor.status((k + 1) * 10**9))
        stamps.append((k + 1) * 10**9)
    analyses = physics.analyze_batch(system, east, north, settings)
    outputs = cdr.analysis_outputs(analyses[-1:], stamps[-1:], "anchor",
                                   [system.buoy.diameter])[0]
    diagnostics = [cdr.diagnostic_array(s, int(st.level), "mooring_monitor: cable-buoy analysis",
                                        st.message, "anchor", st.values)
                   for s, st in zip(stamps, statuses)]
    current_cdr = record_current_cdr(east[0], north[0], stamps[0])
    sizes = [len(b) for b in outputs] + [len(diagnostics[-1]), len(current_cdr)]
    numbers = len(NUMBER.findall(" ".join(v for _, v in statuses[-1].values)
                                 + " " + statuses[-1].message))
    print(f"{MESSAGES} currents of the sample record (taut, Table 1); per message "
          f"{RECORDS_PER_MESSAGE} records of {sum(sizes)} bytes, a status of "
          f"{len(statuses[-1].values)} key/values with {numbers} numbers")

    steps: dict[str, float] = {}
    blocks = [speeds[i:i + BATCH_BLOCK] for i in range(0, MESSAGES, BATCH_BLOCK)]

    def physics_numerics():
        for block in blocks:
            equilibrium = solve_equilibrium(system, block)
            compare_closed_form(system, equilibrium)
            _taut_modes(system, settings, equilibrium)
    steps["physics (analyze_batch without Analysis objects)"] = best_us(
        physics_numerics, MESSAGES, args.repeat)

    template = " ".join(["%.6g"] * numbers)
    values = np.random.default_rng(0).uniform(0.0, 100.0, (MESSAGES, numbers)).tolist()
    steps["status text (one template per message)"] = best_us(
        lambda: [template % tuple(row) for row in values], MESSAGES, args.repeat)

    steps["diagnostics CDR (cdr.diagnostic_array)"] = best_us(
        lambda: [cdr.diagnostic_array(s, int(st.level), "mooring_monitor: cable-buoy analysis",
                                      st.message, "anchor", st.values)
                 for s, st in zip(stamps, statuses)], MESSAGES, args.repeat)

    shapes = np.array([a.shape_enu for a in analyses])
    tension = np.array([a.equilibrium.tension for a in analyses])
    in_plane = np.array([a.in_plane_hz for a in analyses])
    out_of_plane = np.array([a.out_of_plane_hz for a in analyses])
    values = [cdr.equilibrium_values(a, s) for a, s in zip(analyses, stamps)]
    diameters = np.full(MESSAGES, system.buoy.diameter)
    first_in_plane = in_plane[:, 0].tolist()

    def encode():
        cdr.frequencies(in_plane, cdr.IN_PLANE_LABEL)
        cdr.frequencies(out_of_plane, cdr.OUT_OF_PLANE_LABEL)
        cdr.equilibrium(values)
        cdr.paths(stamps, shapes, "anchor")
        cdr.marker_arrays(stamps, shapes, tension, diameters, shapes[:, -1], tension[:, -1],
                          tension[:, 0], first_in_plane, "anchor")
    steps["analysis outputs (cdr encoders on arrays)"] = best_us(encode, MESSAGES, args.repeat)

    header = struct.Struct("<BQHIQQ")   # mcap Message record: opcode, length, channel, ...
    payloads = [bytes(size) for size in sizes]

    def frame():
        pieces = []
        for stamp in stamps:
            for channel, data in enumerate(payloads):
                pieces.append(header.pack(0x05, 22 + len(data), channel, 0, stamp, stamp))
                pieces.append(data)
        return b"".join(pieces)
    steps["writing (record headers and join, no I/O)"] = best_us(frame, MESSAGES, args.repeat)

    chunk = b"".join(header.pack(0x05, 22 + len(current_cdr), 0, 0, s, s) + current_cdr
                     for s in stamps)

    def read():
        position, end, unpack = 0, len(chunk), header.unpack_from
        while position < end:
            _, length, _, _, _, _ = unpack(chunk, position)
            chunk[position + 31:position + 9 + length]
            position += 9 + length
    steps["reading (one record)"] = best_us(read, MESSAGES, args.repeat)

    steps["decoding the current (cdr.decode_twist_stamped)"] = best_us(
        lambda: [cdr.decode_twist_stamped(current_cdr) for _ in stamps], MESSAGES, args.repeat)

    pairs = list(zip(east.tolist(), north.tolist()))

    def deadband():
        last_e, last_n = pairs[0]
        for e, n in pairs:
            if math.hypot(e - last_e, n - last_n) > 0.005:
                last_e, last_n = e, n
    steps["deadband decision"] = best_us(deadband, MESSAGES, args.repeat)

    for name, us in steps.items():
        print(f"  {name:52s} {us:7.2f} us")
    total = sum(steps.values())
    ceiling = 1e6 / total
    verdict = "allows" if ceiling >= GOAL else "does not allow"
    print(f"  {'floor per message':52s} {total:7.2f} us -> at most {ceiling:,.0f} msg/s, "
          f"which {verdict} the {GOAL:,.0f} msg/s goal")
    return 0


def record_current_cdr(east: float, north: float, stamp_ns: int) -> bytes:
    """A current as the sample bag stores it (geometry_msgs/TwistStamped CDR)."""
    from rclpy.serialization import serialize_message
    from cable_buoy_ros.sample_bag import current_message
    return serialize_message(current_message(stamp_ns, float(east), float(north)))


if __name__ == "__main__":
    sys.exit(main())
