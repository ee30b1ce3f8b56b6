"""cable_buoy_ros: onboard mooring monitoring for a subsurface buoy on a taut cable (ROS 2 Jazzy).

Layers: :mod:`cable_buoy_ros.physics` (pure numpy/scipy core), adapters (the
``mooring_monitor`` node, message conversion, bag tools, params files) and thin
entry points (console scripts and the ``cable-buoy`` CLI).
"""

__version__ = "0.1.0"
