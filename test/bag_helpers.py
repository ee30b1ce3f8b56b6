"""Helpers of the bag-tool tests (test_bag_*.py): run the bag CLI, compare output bags."""

from __future__ import annotations

import argparse
import atexit
import json
import math
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

# The bag tests check the plumbing (replay = node, storages, chunks, failures), not the
# physics: config/table1.yaml with the taut model (1 ms per update instead of ~15) keeps
# them fast and a live node fed at 20x from ever coalescing.  Later sections win (rcl).
TAUT_PARAMS = Path(tempfile.mkdtemp(prefix="cable_buoy_taut_")) / "table1_taut.yaml"
atexit.register(shutil.rmtree, TAUT_PARAMS.parent, True)   # once the test run is over
TAUT_PARAMS.write_text((REPO / "config" / "table1.yaml").read_text()
                       + '\n/**:\n  ros__parameters:\n    modes.model: "taut"\n')

# The bag subcommands exactly as cable-buoy wires them (bag_cli.register), independent of
# whatever else cli.py registers.  Ctrl-C as from a terminal: a test command started in the
# background by a shell without job control inherits SIGINT ignored, and Python then never
# raises KeyboardInterrupt (the Ctrl-C tests send SIGINT).
CLI_RUNNER = (
    "import signal\n"
    "signal.signal(signal.SIGINT, signal.default_int_handler)\n"
    "import argparse, sys\n"
    "from cable_buoy_ros.tools import bag_cli\n"
    "class P(argparse.ArgumentParser):\n"
    "    def error(self, message):\n"
    "        print(f'{self.prog}: error: {message}', file=sys.stderr); sys.exit(2)\n"
    "p = P(prog='cable-buoy')\n"
    "bag_cli.register(p.add_subparsers(dest='command', required=True, parser_class=P))\n"
    "a = p.parse_args(sys.argv[1:])\n"
    "try:\n"
    "    sys.exit(a.run(a))\n"
    "except KeyboardInterrupt:\n"
    "    sys.exit(130)\n"
)


def cli_command(*args: str) -> list[str]:
    return [sys.executable, "-c", CLI_RUNNER, *map(str, args)]


def _with_repo_path(env: dict | None = None) -> dict:
    """``env`` (default: this process's) with the repository first on PYTHONPATH."""
    environment = dict(os.environ if env is None else env)
    environment["PYTHONPATH"] = os.pathsep.join(
        [str(REPO)] + [p for p in environment.get("PYTHONPATH", "").split(os.pathsep) if p])
    return environment


def run_cli(*args: str, env: dict | None = None, timeout: float = 300.0,
            cwd: str | Path | None = None) -> subprocess.CompletedProcess:
    return subprocess.run(cli_command(*args), env=_with_repo_path(env), cwd=cwd,
                          capture_output=True, text=True, timeout=timeout,
                          stdin=subprocess.DEVNULL)


# Many cable-buoy commands in one process, one after another, as if each were its own: its
# exit status, stdout and stderr (with the warnings a fresh process would print there --
# catch_warnings makes the interpreter forget those already shown -- and a traceback if one
# escapes).  A fresh process for each of a test's twenty error cases spent 20 s importing
# numpy and scipy.
CLI_BATCH_RUNNER = (
    "import contextlib, io, json, signal, sys, traceback, warnings\n"
    "signal.signal(signal.SIGINT, signal.default_int_handler)\n"
    "from cable_buoy_ros.tools import cli\n"
    "results = []\n"
    "for argv in json.load(sys.stdin):\n"
    "    out, err = io.StringIO(), io.StringIO()\n"
    "    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err), \\\n"
    "            warnings.catch_warnings():\n"
    "        try:\n"
    "            status = cli.main(argv)\n"
    "        except SystemExit as exit:\n"
    "            status = exit.code\n"
    "        except BaseException:\n"
    "            traceback.print_exc()\n"
    "            status = 1\n"
    "    results.append([0 if status is None else status, out.getvalue(), err.getvalue()])\n"
    "json.dump(results, sys.stdout)\n"
)


def run_cli_batch(*commands, timeout: float = 300.0) -> list[subprocess.CompletedProcess]:
    """Each of ``commands`` (argument lists of ``cable-buoy``) run by :data:`CLI_BATCH_RUNNER`
    in one process, in order: one CompletedProcess each."""
    commands = [[str(a) for a in command] for command in commands]
    batch = subprocess.run([sys.executable, "-c", CLI_BATCH_RUNNER], input=json.dumps(commands),
                           env=_with_repo_path(), capture_output=True, text=True,
                           timeout=timeout)
    assert batch.returncode == 0 and not batch.stderr, batch.stderr
    return [subprocess.CompletedProcess(command, status, out, err)
            for command, (status, out, err) in zip(commands, json.loads(batch.stdout))]


def parse_cli(*args: str):
    """argparse Namespace of the bag subcommands (in-process)."""
    from cable_buoy_ros.tools import bag_cli
    parser = argparse.ArgumentParser(prog="cable-buoy")
    bag_cli.register(parser.add_subparsers(dest="command", required=True))
    return parser.parse_args([str(a) for a in args])


ANALYSIS_TOPICS = (
    "/mooring_monitor/in_plane_frequencies",
    "/mooring_monitor/out_of_plane_frequencies",
    "/mooring_monitor/equilibrium",
    "/mooring_monitor/cable_shape",
    "/mooring_monitor/markers",
    "/mooring_monitor/in_plane_damping_ratios",
    "/mooring_monitor/out_of_plane_damping_ratios",
)


def read_topics(path, topics) -> dict[str, list]:
    """topic -> [(bag timestamp, message)] in bag order."""
    from cable_buoy_ros.bags.bag_io import BagReader
    out = {t: [] for t in topics}
    with BagReader(path) as reader:
        present = [t for t in topics if t in reader.topics]
        for bag_msg, msg in reader.decoded(present):
            out[bag_msg.topic].append((bag_msg.timestamp, msg))
    return out


def stamp_ns(header) -> int:
    return header.stamp.sec * 1_000_000_000 + header.stamp.nanosec


def _close(a, b, what: str, rtol: float = 1e-9, atol: float = 1e-12) -> None:
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    assert a.shape == b.shape, f"{what}: shapes {a.shape} != {b.shape}"
    assert np.allclose(a, b, rtol=rtol, atol=atol, equal_nan=True), \
        f"{what}: max difference {np.nanmax(np.abs(a - b))}"


def _points(poses) -> np.ndarray:
    return np.array([[p.pose.position.x, p.pose.position.y, p.pose.position.z,
                      p.pose.orientation.x, p.pose.orientation.y, p.pose.orientation.z,
                      p.pose.orientation.w] for p in poses])


def compare_analysis_outputs(live: dict, offline: dict) -> int:
    """Assert the live recording's analysis outputs equal the offline replay's (same order,
    same stamps, values within float tolerance); return the number of analyses."""
    from cable_buoy_ros.monitor.cdr import equilibrium_from_message, equilibrium_stamp_ns

    n = len(offline["/mooring_monitor/equilibrium"])
    for topic in ANALYSIS_TOPICS:
        assert len(live[topic]) == n, f"{topic}: {len(live[topic])} live vs {n} offline"
    for k in range(n):
        for topic in ANALYSIS_TOPICS[:2]:
            _close(live[topic][k][1].data, offline[topic][k][1].data, f"{topic}[{k}]")
            assert live[topic][k][1].layout == offline[topic][k][1].layout
        le = equilibrium_from_message(live["/mooring_monitor/equilibrium"][k][1])
        oe = equilibrium_from_message(offline["/mooring_monitor/equilibrium"][k][1])
        assert equilibrium_stamp_ns(le) == equilibrium_stamp_ns(oe), f"equilibrium[{k}] stamp"
        assert list(le) == list(oe)
        _close(list(le.values()), list(oe.values()), f"equilibrium[{k}]")
        lp = live["/mooring_monitor/cable_shape"][k][1]
        op = offline["/mooring_monitor/cable_shape"][k][1]
        assert stamp_ns(lp.header) == stamp_ns(op.header) == equilibrium_stamp_ns(oe)
        assert lp.header.frame_id == op.header.frame_id
        _close(_points(lp.poses), _points(op.poses), f"cable_shape[{k}]")
        lm = live["/mooring_monitor/markers"][k][1].markers
        om = offline["/mooring_monitor/markers"][k][1].markers
        assert [(m.ns, m.id, m.type, m.text) for m in lm] == \
            [(m.ns, m.id, m.type, m.text) for m in om]
        for a, b in zip(lm, om):
            assert stamp_ns(a.header) == stamp_ns(b.header)
            _close([[p.x, p.y, p.z] for p in a.points], [[p.x, p.y, p.z] for p in b.points],
                   f"markers[{k}] points")
            _close([[c.r, c.g, c.b, c.a] for c in a.colors],
                   [[c.r, c.g, c.b, c.a] for c in b.colors], f"markers[{k}] colors")
    return n


TIME_DEPENDENT_KEYS = {"current age [s]"}


def status_key(array) -> tuple | None:
    """Hashable content of the node's status in a DiagnosticArray, minus what depends on
    the node clock's reading (header stamp, current age)."""
    for status in array.status:
        if status.name.startswith("/mooring_monitor: "):
            level = status.level[0] if isinstance(status.level, bytes) else int(status.level)
            values = tuple((kv.key, kv.value) for kv in status.values
                           if kv.key not in TIME_DEPENDENT_KEYS)
            return (status.name, status.hardware_id, level, status.message, values)
    return None


def headline_changes(arrays) -> list[tuple]:
    """(name, hardware_id, level, message) of the node's statuses, consecutive repeats
    dropped: what diagnostic_updater's rule publishes at once, whatever the timer did."""
    changes = []
    for array in arrays:
        key = status_key(array)
        if key is not None and (not changes or changes[-1] != key[:4]):
            changes.append(key[:4])
    return changes


def finite(values) -> bool:
    return all(math.isfinite(v) for v in values)
