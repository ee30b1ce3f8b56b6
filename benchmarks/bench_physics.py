"""Physics-core benchmark: one monitor update per model, the batched update, and a sweep.

One update = numerical equilibrium + closed-form comparison + the 10 lowest
in-plane and out-of-plane frequencies + the vortex-shedding screen for
Table 1 at V = 1 m/s.  The batch is ``analyze_batch`` (taut) on currents
drawn uniformly from 0.2..1.5 m/s, reported per current.  Prints medians
and 99th percentiles; the machine is shared, so read them as such.

    .venv/bin/python benchmarks/bench_physics.py [--runs 1000] [--batch-runs 15]
"""

import argparse
import statistics
import time

import numpy as np

from cable_buoy_ros.physics import (AnalysisSettings, SystemParameters, analyze, analyze_batch,
                                    sweep_currents)


def _timings(function, runs):
    function()                                   # warm caches (quadrature nodes, root tables)
    samples = []
    for _ in range(runs):
        start = time.perf_counter()
        function()
        samples.append(time.perf_counter() - start)
    return np.array(samples)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=1000)
    parser.add_argument("--batch-runs", type=int, default=15)
    parser.add_argument("--sweep-size", type=int, default=10000)
    args = parser.parse_args()
    system = SystemParameters()
    medians = {}
    for model in ("taut", "variable_tension"):
        settings = AnalysisSettings(model=model, mode_count=10)
        samples = _timings(lambda: analyze(system, 1.0, 0.0, settings), args.runs)
        medians[model] = statistics.median(samples)
        result = analyze(system, 1.0, 0.0, settings)
        modes = max(max(item.band_modes, default=0) for item in result.shedding)
        print(f"update {model:17s} median {1e3 * medians[model]:7.3f} ms   "
              f"p99 {1e3 * np.percentile(samples, 99):7.3f} ms   ({args.runs} runs, "
              f"screen reaches mode {modes})")
    print(f"ratio variable_tension / taut: {medians['variable_tension'] / medians['taut']:.1f}")
    taut = AnalysisSettings(model="taut", mode_count=10)
    rng = np.random.default_rng(0)
    for size in (1000, 4096):
        speed = rng.uniform(0.2, 1.5, size)
        heading = rng.uniform(-np.pi, np.pi, size)
        east, north = speed * np.cos(heading), speed * np.sin(heading)
        samples = _timings(lambda: analyze_batch(system, east, north, taut), args.batch_runs)
        median = statistics.median(samples)
        print(f"analyze_batch taut, {size} currents 0.2-1.5 m/s: median {1e3 * median:.1f} ms "
              f"= {1e6 * median / size:.2f} us per current ({args.batch_runs} runs, "
              f"{medians['taut'] / (median / size):.0f}x faster than analyze each)")
    speeds = np.linspace(0.0, 2.0, args.sweep_size)
    samples = _timings(lambda: sweep_currents(system, speeds, mode_count=10), 5)
    sweep = statistics.median(samples)
    print(f"sweep of {args.sweep_size} speeds (equilibrium + 10 + 10 taut frequencies): "
          f"median {1e3 * sweep:.1f} ms = {1e6 * sweep / args.sweep_size:.2f} us per speed")


if __name__ == "__main__":
    main()
