"""Fast path against the direct computation, per model, with MoorPy's equilibrium for scale.

For Table 1 and each model (taut, variable_tension, full): the time to prepare
the speed table over 0-2.5 m/s (pieces built, memory held), then the median
time of one update by ``analyze`` (direct) and by ``SpeedTable.analyze`` (fast)
over the same 400 random currents with speeds in each band around 0.5, 1 and
2 m/s, the ratio, how often the fast path declined (computed directly), and the
worst relative difference of the published frequencies.  These alternate a fast and a
direct update, so each fast one starts with caches the direct one has filled; the column
``in a row`` times the certified fast updates one after the other, as the node's
subscription takes a stream of currents (the figure for the node's 50 us goal).  MoorPy's static
equilibrium with current on the same system (the helper of bench_full.py) is
timed in the same run.  BLAS on one thread; the machine is shared, so read the
medians as such and compare ratios within a run.

    .venv/bin/python benchmarks/bench_fast.py [--currents 400]
"""

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ["PYTHONBREAKPOINT"] = "0"                      # moorpy calls breakpoint() on failures

import argparse  # noqa: E402
import math  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))
sys.path.insert(0, str(HERE))

from bench_full import _limit_blas, _moorpy_equilibrium  # noqa: E402
from cable_buoy_ros.physics import (AnalysisSettings, SpeedTable, SystemParameters,  # noqa: E402
                                    analyze)

MODELS = ("taut", "variable_tension", "full")
BANDS = ((0.5, 0.4, 0.6), (1.0, 0.9, 1.1), (2.0, 1.9, 2.1))


def _timed(function):
    start = time.perf_counter()
    result = function()
    return time.perf_counter() - start, result


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--currents", type=int, default=400)
    parser.add_argument("--top", type=float, default=2.5, help="table up to this speed [m/s]")
    args = parser.parse_args()
    _limit_blas()
    system = SystemParameters()
    rng = np.random.default_rng(0)
    moorpy = {}
    for speed, _, _ in BANDS:
        try:
            _moorpy_equilibrium(system, speed)
            runs = [_timed(lambda: _moorpy_equilibrium(system, speed))[0] for _ in range(5)]
            moorpy[speed] = float(np.median(runs))
        except Exception as error:            # moorpy's catenary fails at strong current
            print(f"MoorPy at {speed} m/s failed: {error}")
    print("\nMoorPy static equilibrium with current [ms]: " + ", ".join(
        f"{v:g} m/s {t * 1e3:.1f}" for v, t in moorpy.items()))
    for model in MODELS:
        settings = AnalysisSettings(model=model)
        seconds, table = _timed(lambda: SpeedTable(system, settings))
        build, _ = _timed(lambda: table.build(np.linspace(0.0, args.top, 200)))
        print(f"\n{model}: table 0-{args.top:g} m/s built in {seconds + build:.1f} s "
              f"({len(table.breakpoints)} count changes to 10 m/s), "
              f"{table.nbytes / 1e6:.2f} MB, {table.uncertified_width:.4f} m/s left direct")
        print("  V [m/s]   direct [ms]   fast [us]   in a row [us]   ratio   declined   "
              "worst rel. diff  MoorPy/fast")
        for speed, low, high in BANDS:
            speeds = rng.uniform(low, high, args.currents)
            headings = rng.uniform(-math.pi, math.pi, args.currents)
            currents = [(v * math.cos(h), v * math.sin(h)) for v, h in zip(speeds, headings)]
            for east, north in currents[:20]:
                table.analyze(east, north)
            fast_times, direct_times, worst, declined = [], [], 0.0, 0
            for east, north in currents:
                elapsed, fast = _timed(lambda: table.analyze(east, north))
                if fast is None:
                    declined += 1
                else:
                    fast_times.append(elapsed)
                elapsed, direct = _timed(lambda: analyze(system, east, north, settings))
                direct_times.append(elapsed)
                if fast is not None:
                    for a, b in ((fast.in_plane_hz, direct.in_plane_hz),
                                 (fast.out_of_plane_hz, direct.out_of_plane_hz)):
                        worst = max(worst, float(np.max(np.abs(a - b) / b)))
            certified = [c for c in currents if table.analyze(*c) is not None]
            in_a_row = []
            for east, north in certified * 5:
                start = time.perf_counter()
                table.analyze(east, north)
                in_a_row.append(time.perf_counter() - start)
            direct_median, fast_median = np.median(direct_times), np.median(fast_times)
            versus = (f"{moorpy[speed] / fast_median:9.0f}x" if speed in moorpy else "      -")
            print(f"  {speed:7.1f}   {direct_median * 1e3:11.2f}   {fast_median * 1e6:9.1f}   "
                  f"{np.median(in_a_row) * 1e6:13.1f}   {direct_median / fast_median:5.0f}x   "
                  f"{declined:4d}/{args.currents}   {worst:15.1e}  {versus}")


if __name__ == "__main__":
    main()
