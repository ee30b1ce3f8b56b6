"""cable_buoy_ros: onboard mooring monitoring for a subsurface buoy on a taut cable (ROS 2 Jazzy).

Layers: :mod:`cable_buoy_ros.physics` (pure numpy/scipy core), adapters (the
``mooring_monitor`` node, message conversion, bag tools, params files) and thin
entry points (console scripts and the ``cable-buoy`` CLI).
"""

import os

# The eigenproblems here are at most a few hundred square: BLAS threads only add jitter
# (a 5 ms update became 150 ms at p99 on a loaded 2-core computer). Set before numpy loads;
# an explicit setting in the environment wins.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

__version__ = "0.1.0"
