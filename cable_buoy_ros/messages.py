"""Conversions between ROS messages and the monitor's plain data (no physics here).

Outputs (all built from one :class:`~cable_buoy_ros.physics.Analysis`):

``~/in_plane_frequencies``, ``~/out_of_plane_frequencies`` (std_msgs/Float64MultiArray)
    ``data[i]`` = natural frequency of mode ``i + 1`` [Hz], ascending;
    ``layout.dim[0]``: label ``"in_plane_hz"`` / ``"out_of_plane_hz"``, size =
    stride = mode count, ``data_offset`` 0.
``~/equilibrium`` (std_msgs/Float64MultiArray)
    fixed layout :data:`EQUILIBRIUM_FIELDS` (SI units, angles in rad, ENU
    relative to the anchor); ``layout.dim[0].label`` is the comma-separated
    field names, size = stride = ``len(EQUILIBRIUM_FIELDS)``.  Fields are only
    ever appended, so index by name (``label.split(",")``).  Float64MultiArray
    has no header, so the first two fields are the stamp of the input current
    (``stamp_sec``, ``stamp_nanosec``; see :func:`equilibrium_stamp_ns`).
``~/cable_shape`` (nav_msgs/Path)
    cable points anchor -> buoy in ``frame_id``; each pose's x axis is the
    cable tangent (towards the buoy).
``~/markers`` (visualization_msgs/MarkerArray)
    ns ``cable`` id 0 LINE_STRIP coloured by tension (blue = lowest, red =
    highest tension of this equilibrium), ns ``buoy`` id 0 SPHERE of the buoy
    diameter, ns ``label`` id 0 TEXT_VIEW_FACING with tensions and f1.
``/diagnostics`` (diagnostic_msgs/DiagnosticArray)
    one DiagnosticStatus from :class:`cable_buoy_ros.monitor.Status`.

Every stamped output carries the stamp of the input current its analysis is
for (``stamp_ns`` arguments); the node stamps diagnostics with its clock.

Input: :func:`current_from_twist` (TwistStamped -> east, north, stamp); the
``buoy_parameters`` YAML is parsed by
:func:`cable_buoy_ros.params_file.parameters_from_yaml` (through
:meth:`cable_buoy_ros.monitor.Monitor.update_parameters_message`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import Point, Pose, PoseStamped, Quaternion
from nav_msgs.msg import Path
from std_msgs.msg import ColorRGBA, Float64MultiArray, Header, MultiArrayDimension
from visualization_msgs.msg import Marker, MarkerArray

__all__ = [
    "EQUILIBRIUM_FIELDS",
    "EQUILIBRIUM_LABEL",
    "MessageError",
    "Outputs",
    "stamp_to_ns",
    "ns_to_stamp",
    "current_from_twist",
    "frequencies_message",
    "equilibrium_values",
    "equilibrium_message",
    "equilibrium_from_message",
    "equilibrium_stamp_ns",
    "path_message",
    "marker_array",
    "diagnostic_status",
    "diagnostic_array",
    "analysis_outputs",
    "tangent_quaternion",
]

EQUILIBRIUM_FIELDS: tuple[str, ...] = (
    "stamp_sec",               # stamp of the input current: integer seconds ...
    "stamp_nanosec",           # ... and nanoseconds (exact in a float64)
    "current_east",            # m/s
    "current_north",           # m/s
    "speed",                   # m/s
    "heading",                 # rad, ENU: atan2(north, east)
    "tension_buoy",            # N, P at S = L
    "tension_anchor",          # N, P at S = 0
    "angle_buoy",              # rad from horizontal
    "angle_anchor",            # rad from horizontal
    "buoy_east",               # m, buoy relative to the anchor
    "buoy_north",              # m
    "buoy_up",                 # m
    "anchor_load_east",        # N, force of the cable on the anchor
    "anchor_load_north",       # N
    "anchor_load_up",          # N
    "weight_ratio",            # R_w = (B - W) / (m_e g L)
    "mass_ratio",              # z1 = M' / (m' L)
    "lambda_over_pi",          # lambda / pi (Irvine parameter)
    "strain",                  # eps = P / EA at the buoy
    "closed_form_angle_deviation",    # max relative, fraction
    "closed_form_tension_deviation",  # max relative, fraction
    "closed_form_valid",       # 1.0 valid, 0.0 not
)
"""Order of ``~/equilibrium`` data; also its ``layout.dim[0].label`` (comma-joined)."""

EQUILIBRIUM_LABEL = ",".join(EQUILIBRIUM_FIELDS)

_NS = 1_000_000_000


class MessageError(ValueError):
    """An input message cannot be converted (one-line reason)."""


@dataclass(frozen=True)
class Outputs:
    """The five analysis outputs of one update, ready to publish."""

    in_plane: Float64MultiArray
    out_of_plane: Float64MultiArray
    equilibrium: Float64MultiArray
    cable_shape: Path
    markers: MarkerArray


# ------------------------------------------------------------------ time
def stamp_to_ns(stamp: Time) -> int:
    return int(stamp.sec) * _NS + int(stamp.nanosec)


def ns_to_stamp(ns: int) -> Time:
    ns = int(ns)
    sec, nanosec = divmod(ns, _NS)
    return Time(sec=int(sec), nanosec=int(nanosec))


def _header(frame_id: str, stamp_ns: int) -> Header:
    return Header(stamp=ns_to_stamp(stamp_ns), frame_id=frame_id)


# ---------------------------------------------------------------- inputs
def current_from_twist(msg) -> tuple[float, float, int]:
    """TwistStamped -> (east, north, stamp_ns): twist.linear.x/y are east/north [m/s].

    Values are passed through unvalidated (NaN included): the monitor decides.
    """
    return float(msg.twist.linear.x), float(msg.twist.linear.y), stamp_to_ns(msg.header.stamp)


# --------------------------------------------------------------- outputs
def frequencies_message(hz, label: str) -> Float64MultiArray:
    """Float64MultiArray of mode frequencies [Hz], mode 1 first, one labelled dimension."""
    data = [float(v) for v in np.asarray(hz, dtype=float).ravel()]
    msg = Float64MultiArray()
    msg.layout.dim = [MultiArrayDimension(label=label, size=len(data), stride=len(data))]
    msg.layout.data_offset = 0
    msg.data = data
    return msg


def equilibrium_values(analysis, stamp_ns: int) -> tuple[float, ...]:
    """The ``~/equilibrium`` data in :data:`EQUILIBRIUM_FIELDS` order."""
    eq = analysis.equilibrium
    cf = analysis.closed_form
    modal = analysis.modal
    buoy = np.asarray(analysis.buoy_position_enu, dtype=float)
    load = np.asarray(analysis.anchor_load_enu, dtype=float)
    values = {
        "stamp_sec": float(int(stamp_ns) // _NS),
        "stamp_nanosec": float(int(stamp_ns) % _NS),
        "current_east": analysis.current_east,
        "current_north": analysis.current_north,
        "speed": analysis.speed,
        "heading": analysis.heading,
        "tension_buoy": eq.tension_at_buoy,
        "tension_anchor": eq.tension_at_anchor,
        "angle_buoy": eq.angle_at_buoy,
        "angle_anchor": eq.angle_at_anchor,
        "buoy_east": buoy[0],
        "buoy_north": buoy[1],
        "buoy_up": buoy[2],
        "anchor_load_east": load[0],
        "anchor_load_north": load[1],
        "anchor_load_up": load[2],
        "weight_ratio": analysis.weight_ratio,
        "mass_ratio": modal.mass_ratio,
        "lambda_over_pi": modal.lambda_over_pi,
        "strain": modal.strain,
        "closed_form_angle_deviation": cf.angle_deviation,
        "closed_form_tension_deviation": cf.tension_deviation,
        "closed_form_valid": 1.0 if cf.valid else 0.0,
    }
    return tuple(float(np.asarray(values[name], dtype=float).reshape(-1)[0])
                 for name in EQUILIBRIUM_FIELDS)


def equilibrium_message(analysis, stamp_ns: int) -> Float64MultiArray:
    data = list(equilibrium_values(analysis, stamp_ns))
    msg = Float64MultiArray()
    msg.layout.dim = [MultiArrayDimension(label=EQUILIBRIUM_LABEL, size=len(data),
                                          stride=len(data))]
    msg.layout.data_offset = 0
    msg.data = data
    return msg


def equilibrium_from_message(msg: Float64MultiArray) -> dict[str, float]:
    """Inverse of :func:`equilibrium_message`: field name -> value, by the label."""
    if not msg.layout.dim:
        raise MessageError("equilibrium message has no layout dimension")
    names = msg.layout.dim[0].label.split(",")
    offset = msg.layout.data_offset
    data = list(msg.data)
    if len(data) < offset + len(names):
        raise MessageError("equilibrium message has fewer values than labels")
    return {name: float(data[offset + i]) for i, name in enumerate(names)}


def equilibrium_stamp_ns(values: dict) -> int:
    """Input stamp [ns] of an equilibrium message decoded by :func:`equilibrium_from_message`."""
    return int(values["stamp_sec"]) * _NS + int(values["stamp_nanosec"])


def tangent_quaternion(direction) -> Quaternion:
    """Quaternion whose rotated x axis is ``direction`` (yaw then pitch, no roll)."""
    dx, dy, dz = (float(v) for v in direction)
    horizontal = math.hypot(dx, dy)
    if horizontal == 0.0 and dz == 0.0:
        return Quaternion(w=1.0)
    yaw = math.atan2(dy, dx)
    pitch = -math.atan2(dz, horizontal)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    return Quaternion(x=-sy * sp, y=cy * sp, z=sy * cp, w=cy * cp)


def _tangents(points: np.ndarray) -> np.ndarray:
    if len(points) < 2:
        return np.tile([1.0, 0.0, 0.0], (len(points), 1))
    return np.gradient(points, axis=0)


def path_message(analysis, frame_id: str, stamp_ns: int) -> Path:
    """nav_msgs/Path of the cable (anchor first) in ``frame_id``."""
    points = np.asarray(analysis.shape_enu, dtype=float).reshape(-1, 3)
    tangents = _tangents(points)
    header = _header(frame_id, stamp_ns)
    msg = Path(header=header)
    poses = []
    for p, t in zip(points, tangents):
        pose = Pose()
        pose.position = Point(x=float(p[0]), y=float(p[1]), z=float(p[2]))
        pose.orientation = tangent_quaternion(t)
        poses.append(PoseStamped(header=header, pose=pose))
    msg.poses = poses
    return msg


def _tension_at_points(analysis, count: int) -> np.ndarray:
    tension = np.asarray(analysis.equilibrium.tension, dtype=float).ravel()
    if len(tension) == count:
        return tension
    # the shape may be sampled differently from the solution: interpolate on arc length
    source = np.linspace(0.0, 1.0, len(tension))
    return np.interp(np.linspace(0.0, 1.0, count), source, tension)


def tension_color(fraction: float) -> ColorRGBA:
    """Blue (0, lowest tension) -> red (1, highest)."""
    f = min(max(float(fraction), 0.0), 1.0)
    return ColorRGBA(r=f, g=0.2 * (1.0 - abs(2.0 * f - 1.0)), b=1.0 - f, a=1.0)


def marker_array(analysis, frame_id: str, stamp_ns: int, buoy_diameter: float,
                 line_width: float = 0.05) -> MarkerArray:
    """Cable LINE_STRIP coloured by tension, buoy SPHERE and a text label."""
    header = _header(frame_id, stamp_ns)
    points = np.asarray(analysis.shape_enu, dtype=float).reshape(-1, 3)
    tension = _tension_at_points(analysis, len(points))
    low, high = (float(tension.min()), float(tension.max())) if len(tension) else (0.0, 0.0)
    span = high - low

    cable = Marker(header=header, ns="cable", id=0, type=Marker.LINE_STRIP, action=Marker.ADD)
    cable.pose.orientation.w = 1.0
    cable.scale.x = float(line_width)
    cable.points = [Point(x=float(p[0]), y=float(p[1]), z=float(p[2])) for p in points]
    cable.colors = [tension_color((t - low) / span if span > 0.0 else 0.5) for t in tension]
    cable.color = ColorRGBA(r=1.0, g=1.0, b=1.0, a=1.0)

    buoy_enu = np.asarray(analysis.buoy_position_enu, dtype=float)
    buoy = Marker(header=header, ns="buoy", id=0, type=Marker.SPHERE, action=Marker.ADD)
    buoy.pose.position = Point(x=float(buoy_enu[0]), y=float(buoy_enu[1]), z=float(buoy_enu[2]))
    buoy.pose.orientation.w = 1.0
    buoy.scale.x = buoy.scale.y = buoy.scale.z = float(buoy_diameter)
    buoy.color = ColorRGBA(r=1.0, g=0.55, b=0.0, a=1.0)

    eq = analysis.equilibrium
    label = Marker(header=header, ns="label", id=0, type=Marker.TEXT_VIEW_FACING,
                   action=Marker.ADD)
    label.pose.position = Point(x=float(buoy_enu[0]), y=float(buoy_enu[1]),
                                z=float(buoy_enu[2]) + float(buoy_diameter) + 0.5)
    label.pose.orientation.w = 1.0
    label.scale.z = max(float(buoy_diameter), 0.3)
    label.color = ColorRGBA(r=1.0, g=1.0, b=1.0, a=1.0)
    in_plane = np.asarray(analysis.in_plane_hz, dtype=float)
    f1 = f"{in_plane[0]:.3f} Hz" if len(in_plane) else "n/a"
    label.text = (f"T buoy {float(eq.tension_at_buoy):.0f} N, anchor "
                  f"{float(eq.tension_at_anchor):.0f} N, f1 {f1}")
    return MarkerArray(markers=[cable, buoy, label])


def diagnostic_status(status, name: str, hardware_id: str) -> DiagnosticStatus:
    """DiagnosticStatus from a :class:`cable_buoy_ros.monitor.Status`."""
    return DiagnosticStatus(
        level=bytes([int(status.level)]), name=name, message=status.message,
        hardware_id=hardware_id,
        values=[KeyValue(key=str(k), value=str(v)) for k, v in status.values])


def diagnostic_array(status, stamp_ns: int, name: str, hardware_id: str) -> DiagnosticArray:
    return DiagnosticArray(header=_header("", stamp_ns),
                           status=[diagnostic_status(status, name, hardware_id)])


def analysis_outputs(analysis, stamp_ns: int, frame_id: str, buoy_diameter: float) -> Outputs:
    """All analysis outputs of one update (what the node and the replay publish)."""
    return Outputs(
        in_plane=frequencies_message(analysis.in_plane_hz, "in_plane_hz"),
        out_of_plane=frequencies_message(analysis.out_of_plane_hz, "out_of_plane_hz"),
        equilibrium=equilibrium_message(analysis, stamp_ns),
        cable_shape=path_message(analysis, frame_id, stamp_ns),
        markers=marker_array(analysis, frame_id, stamp_ns, buoy_diameter),
    )
