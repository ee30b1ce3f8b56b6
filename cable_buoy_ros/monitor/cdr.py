"""CDR bytes of the monitor's messages without rclpy message objects (offline replay).

The offline replay writes tens of thousands of messages per second; building
rclpy messages and serialising them costs about 1.5 ms per analysis.  This
module writes the same serialised bytes directly: every encoder returns what
``rclpy.serialization.serialize_message`` returns for the same message built with
rclpy (``test/rclpy_messages.py``, the test oracle, builds them from the functions
below), and :func:`decode_twist_stamped` reads what
``deserialize_message(data, TwistStamped)`` reads.

Wire format: plain little-endian CDR (encapsulation ``00 01 00 00``) as Fast
CDR writes it for ROS 2 (XCDR1 alignment: every primitive aligned to its size,
measured from the first byte after the 4-byte encapsulation header; strings
are a uint32 byte count including a NUL terminator, then the UTF-8 bytes and
the NUL; sequences are a uint32 element count, then the elements).  One
difference is deliberate: Fast CDR leaves alignment padding uninitialised (the
bytes rclpy returns there are whatever the buffer held), this module writes
zeros.  Every other byte is identical.

The numbers the outputs carry beyond the physics results (the cable's
tangent quaternions, its tension colours, the label text, the equilibrium
values) are computed here, once: the node publishes these bytes too (through
rclpy's serialized publishing), so the node and the replay give identical floats by
construction.  This module does not import rclpy.

Encoders batched over N messages build each message layout once (cached on
what fixes it: frame id, point and mode counts), copy its template into an
``(N, row)`` byte array and fill the variable fields through strided numpy
views.  Template rows start 8 bytes before the CDR body (4 unused bytes, then
the encapsulation header), so that an 8-byte-aligned CDR field is an element
of the row's float64 view and a 4-byte-aligned one of its 4-byte views.
"""

from __future__ import annotations

import functools
import math
import struct
from dataclasses import dataclass
from typing import NamedTuple, Sequence

import numpy as np

__all__ = [
    "EQUILIBRIUM_FIELDS",
    "EQUILIBRIUM_LABEL",
    "AnalysisCdr",
    "equilibrium_values",
    "compass_bearing",
    "equilibrium_from_message",
    "equilibrium_stamp_ns",
    "direction_quaternions",
    "tangent_quaternions",
    "tension_at_points",
    "tension_color_map",
    "tension_colors",
    "marker_label_text",
    "decode_twist_stamped",
    "frequencies",
    "equilibrium",
    "paths",
    "marker_arrays",
    "diagnostic_array",
    "analysis_outputs",
    "ANALYSIS_TOPICS",
    "DIAGNOSTICS_TOPIC",
    "encode",
    "first_output",
]

EQUILIBRIUM_FIELDS: tuple[str, ...] = (
    "stamp_sec",               # stamp of the input current: integer seconds ...
    "stamp_nanosec",           # ... and nanoseconds (exact in a float64)
    "current_east",            # m/s
    "current_north",           # m/s
    "speed",                   # m/s
    "heading",                 # rad, ENU: atan2(north, east), counter-clockwise from east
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
    "bearing",                 # deg, compass: clockwise from north, where the current goes
    "cable_weight_fraction",   # m_e g L / (B - W) = 1 / R_w (0: neutral, < 0: buoyant cable)
)
"""Order of ``~/equilibrium`` data; also its ``layout.dim[0].label`` (comma-joined)."""

EQUILIBRIUM_LABEL = ",".join(EQUILIBRIUM_FIELDS)

IN_PLANE_LABEL = "in_plane_hz"
OUT_OF_PLANE_LABEL = "out_of_plane_hz"
IN_PLANE_DAMPING_LABEL = "in_plane_damping_ratio"
OUT_OF_PLANE_DAMPING_LABEL = "out_of_plane_damping_ratio"
DEFAULT_LINE_WIDTH = 0.05  # m, the cable LINE_STRIP

_NS = 1_000_000_000
_INT32_MIN, _INT32_MAX = -2**31, 2**31 - 1

# visualization_msgs/Marker constants
_LINE_STRIP, _SPHERE, _TEXT_VIEW_FACING, _ADD = 4, 2, 9, 0
_WHITE = (1.0, 1.0, 1.0, 1.0)
_BUOY_COLOR = (1.0, 0.55, 0.0, 1.0)

# CDR body offset 0 is at this offset of a template row (see the module docstring).
_ROW_LEAD = 8
_BATCH_SIZE = 128   # messages encoded together (see _batches)


class AnalysisCdr(NamedTuple):
    """The serialised analysis outputs of one update, in publication order."""

    in_plane: bytes
    out_of_plane: bytes
    equilibrium: bytes
    cable_shape: bytes
    markers: bytes
    in_plane_damping: bytes
    out_of_plane_damping: bytes


# ------------------------------------------------------------- output values
def equilibrium_values(analysis, stamp_ns: int) -> tuple[float, ...]:
    """The ``~/equilibrium`` data in :data:`EQUILIBRIUM_FIELDS` order.

    Parameters
    ----------
    analysis : cable_buoy_ros.physics.Analysis
    stamp_ns : int
        Stamp of the input current [ns].

    Returns
    -------
    tuple of float
    """
    eq = analysis.equilibrium
    cf = analysis.closed_form
    modal = analysis.modal
    buoy = analysis.buoy_position_enu
    load = analysis.anchor_load_enu
    sec, nanosec = divmod(int(stamp_ns), _NS)
    return (
        float(sec), float(nanosec),
        float(analysis.current_east), float(analysis.current_north),
        float(analysis.speed), float(analysis.heading),
        float(eq.tension_at_buoy), float(eq.tension_at_anchor),
        float(eq.angle_at_buoy), float(eq.angle_at_anchor),
        float(buoy[0]), float(buoy[1]), float(buoy[2]),
        float(load[0]), float(load[1]), float(load[2]),
        float(analysis.weight_ratio), float(modal.mass_ratio),
        float(modal.lambda_over_pi), float(modal.strain),
        float(cf.angle_deviation), float(cf.tension_deviation),
        1.0 if cf.valid else 0.0,
        compass_bearing(analysis.current_east, analysis.current_north),
        float(analysis.system.cable_weight_fraction),
    )


def compass_bearing(east: float, north: float) -> float:
    """Compass bearing [deg] of a current given ENU: clockwise from north, the direction it
    flows towards (the oceanographers' convention), in [0, 360)."""
    return math.degrees(math.atan2(east, north)) % 360.0


def equilibrium_from_message(msg) -> dict[str, float]:
    """An ``~/equilibrium`` Float64MultiArray (rclpy or rosbags object): field name -> value.

    Decoded by the names in its dimension label, so fields appended later are read too;
    ValueError names what is missing.
    """
    if not msg.layout.dim:
        raise ValueError("equilibrium message has no layout dimension")
    names = msg.layout.dim[0].label.split(",")
    offset = msg.layout.data_offset
    data = list(msg.data)
    if len(data) < offset + len(names):
        raise ValueError("equilibrium message has fewer values than labels")
    return {name: float(data[offset + i]) for i, name in enumerate(names)}


def equilibrium_stamp_ns(values: dict) -> int:
    """Input stamp [ns] of an equilibrium decoded by :func:`equilibrium_from_message`."""
    return int(values["stamp_sec"]) * 1_000_000_000 + int(values["stamp_nanosec"])


def direction_quaternions(directions) -> np.ndarray:
    """Orientations whose rotated x axis is each direction (yaw then pitch, no roll).

    Parameters
    ----------
    directions : array_like, shape (..., 3)
        Need not be unit vectors; a zero vector gives the identity.

    Returns
    -------
    ndarray, shape (..., 4)
        Quaternions ``(x, y, z, w)``, the geometry_msgs/Quaternion field order.
    """
    directions = np.asarray(directions, dtype=float)
    # Contiguous components: numpy picks its (SIMD) ufunc loop by memory layout, and the
    # same loop for every caller is what makes the floats identical between callers.
    dx, dy, dz = (directions[..., k].copy() for k in range(3))
    horizontal = np.hypot(dx, dy)
    half_yaw = np.arctan2(dy, dx) / 2
    half_pitch = -np.arctan2(dz, horizontal) / 2
    cy, sy = np.cos(half_yaw), np.sin(half_yaw)
    cp, sp = np.cos(half_pitch), np.sin(half_pitch)
    quaternions = np.stack([-sy * sp, cy * sp, sy * cp, cy * cp], axis=-1)
    quaternions[(horizontal == 0.0) & (dz == 0.0)] = (0.0, 0.0, 0.0, 1.0)
    return quaternions


def tangent_quaternions(points) -> np.ndarray:
    """:func:`direction_quaternions` of the cable tangent at each point.

    The tangent is ``np.gradient`` along the points, ``(1, 0, 0)`` for a
    single point.

    Parameters
    ----------
    points : array_like, shape (..., P, 3)
        Cable points, anchor first.

    Returns
    -------
    ndarray, shape (..., P, 4)
    """
    points = np.asarray(points, dtype=float)
    if points.shape[-2] < 2:
        tangents = np.zeros(points.shape)
        tangents[..., 0] = 1.0
    else:
        tangents = np.gradient(points, axis=-2)
    return direction_quaternions(tangents)


def tension_at_points(tension, count: int) -> np.ndarray:
    """The equilibrium tension at ``count`` points evenly spaced in arc length.

    The solution's own points are returned as they are; another sampling is
    interpolated linearly on the normalised arc length.
    """
    tension = np.asarray(tension, dtype=float).ravel()
    if len(tension) == count:
        return tension
    source = np.linspace(0.0, 1.0, len(tension))
    return np.interp(np.linspace(0.0, 1.0, count), source, tension)


def tension_color_map(fraction) -> np.ndarray:
    """RGBA colours from blue (fraction 0, lowest tension) to red (1, highest).

    Parameters
    ----------
    fraction : array_like, shape (...)
        Clipped to [0, 1] (NaN stays NaN).

    Returns
    -------
    ndarray, shape (..., 4)
        ``(r, g, b, a)`` as float64; the messages carry them as float32.
    """
    f = np.clip(np.asarray(fraction, dtype=float), 0.0, 1.0)
    return np.stack([f, 0.2 * (1.0 - np.abs(2.0 * f - 1.0)), 1.0 - f, np.ones_like(f)],
                    axis=-1)


def tension_colors(tension) -> np.ndarray:
    """Colours of cable points by tension, scaled between the lowest and highest.

    Parameters
    ----------
    tension : array_like, shape (..., P)
        Tension at the points of each cable [N].

    Returns
    -------
    ndarray, shape (..., P, 4)
        :func:`tension_color_map` of ``(T - min) / (max - min)`` per cable;
        0.5 (the middle colour) for a cable of uniform tension.
    """
    tension = np.asarray(tension, dtype=float)
    if tension.shape[-1] == 0:
        return np.zeros(tension.shape + (4,))
    low = tension.min(axis=-1, keepdims=True)
    span = tension.max(axis=-1, keepdims=True) - low
    fraction = np.divide(tension - low, span, out=np.full(tension.shape, 0.5),
                         where=span > 0.0)
    return tension_color_map(fraction)


def marker_label_text(tension_at_buoy: float, tension_at_anchor: float,
                      first_in_plane_hz: float | None) -> str:
    """Text of the ``label`` marker; ``first_in_plane_hz`` None when there are no modes."""
    f1 = "n/a" if first_in_plane_hz is None else f"{float(first_in_plane_hz):.3f} Hz"
    return (f"T buoy {float(tension_at_buoy):.0f} N, anchor "
            f"{float(tension_at_anchor):.0f} N, f1 {f1}")


# ------------------------------------------------------------------- strings
def _string_bytes(text: str) -> bytes:
    """The bytes rclpy puts into a CDR string field for ``text`` (without the NUL).

    rclpy encodes to UTF-8 (a lone surrogate raises UnicodeEncodeError, as
    there) and copies a C string, so the text ends at its first NUL.
    """
    data = text.encode()
    nul = data.find(b"\0")
    return data if nul < 0 else data[:nul]


# Record of a string at a 4-aligned offset: uint32 length, bytes, NUL, zeros to the next
# multiple of 4.  Indexed by the byte count (without the NUL): length prefixes up to
# _PREFIXED_LENGTHS bytes, and the NUL plus padding by count % 4.
_PREFIXED_LENGTHS = 4096
_LENGTH_PREFIX = tuple(struct.pack("<I", n + 1) for n in range(_PREFIXED_LENGTHS))
_NUL_AND_PADDING = tuple(b"\0" * (1 + (-(n + 1) & 3)) for n in range(4))


def _aligned_record(data: bytes) -> bytes:
    n = len(data)
    prefix = _LENGTH_PREFIX[n] if n < _PREFIXED_LENGTHS else struct.pack("<I", n + 1)
    return prefix + data + _NUL_AND_PADDING[n & 3]


# ------------------------------------------------------------------ layouts
class _LayoutWriter:
    """Writes one message layout with placeholder values and records its variable fields.

    ``origin`` is the CDR body offset of the first byte written (alignment is
    relative to the body start).  Writing methods return the field's slot: its
    index in the row view of the field's size (see the module docstring).
    """

    def __init__(self, origin: int = 0) -> None:
        self.origin = origin
        self.body = bytearray()

    @property
    def offset(self) -> int:
        return self.origin + len(self.body)

    def _primitive(self, fmt: str, value) -> int:
        size = struct.calcsize(fmt)
        self.body += bytes(-self.offset % size)
        slot = (_ROW_LEAD + self.offset) // size
        self.body += struct.pack("<" + fmt, value)
        return slot

    def octet(self, value: int = 0) -> int:
        return self._primitive("B", value)

    def int32(self, value: int = 0) -> int:
        return self._primitive("i", value)

    def uint32(self, value: int = 0) -> int:
        return self._primitive("I", value)

    def float32s(self, *values: float) -> list[int]:
        return [self._primitive("f", v) for v in values]

    def float64s(self, *values: float) -> list[int]:
        return [self._primitive("d", v) for v in values]

    def float64_sequence(self, count: int) -> list[int]:
        """sequence<float64> of ``count`` zeros.

        Fast CDR aligns the elements even when there are none: an empty
        sequence after an offset of 4 mod 8 ends with 4 bytes of padding.
        """
        self.uint32(count)
        self.body += bytes(-self.offset % 8)
        return self.float64s(*([0.0] * count))

    def string(self, text: str) -> None:
        data = _string_bytes(text)
        self.uint32(len(data) + 1)
        self.body += data + b"\0"

    def header(self, frame_id: str) -> int:
        """std_msgs/Header with a zero stamp; returns the slot of ``stamp.sec``."""
        sec_slot = self.int32()
        self.uint32()   # nanosec, the next slot
        self.string(frame_id)
        return sec_slot

    def pose(self) -> list[int]:
        """geometry_msgs/Pose at the origin, identity orientation.

        Returns the slots of position x, y, z and orientation x, y, z, w.
        """
        return self.float64s(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0)


@dataclass(frozen=True)
class _Layout:
    """A message layout: its template row and the slots of its variable fields.

    ``stamp_slots`` are the 4-byte slots of the ``sec`` field of every stamp
    the builder sets (``nanosec`` is the next slot); ``float64`` / ``float32``
    / ``uint32`` map field names to slot arrays.
    """

    row: np.ndarray
    size: int
    stamp_slots: np.ndarray
    float64: dict
    float32: dict
    uint32: dict

    @classmethod
    def build(cls, writer: _LayoutWriter, stamp_slots=(), float64=None, float32=None,
              uint32=None) -> "_Layout":
        size = 4 + len(writer.body)
        row = np.zeros(-(-(_ROW_LEAD + len(writer.body)) // 8) * 8, dtype=np.uint8)
        row[4:6] = (0, 1)   # encapsulation CDR_LE, options 0
        row[_ROW_LEAD:_ROW_LEAD + len(writer.body)] = np.frombuffer(writer.body, np.uint8)

        def slots(fields):
            return {name: np.asarray(s, dtype=np.intp) for name, s in (fields or {}).items()}

        return cls(row, size, np.asarray(stamp_slots, dtype=np.intp), slots(float64),
                   slots(float32), slots(uint32))

    def rows(self, stamps: np.ndarray) -> np.ndarray:
        """Copies of the template, one per row of :func:`_stamps` output ``stamps``."""
        rows = np.tile(self.row, (len(stamps), 1))
        rows.view("<i4")[:, self.stamp_slots] = stamps[:, :1]
        rows.view("<u4")[:, self.stamp_slots + 1] = stamps[:, 1:]
        return rows

    def messages(self, rows: np.ndarray) -> list[bytes]:
        """The serialised message of each row."""
        blob = rows.tobytes()
        width, size = rows.shape[1], self.size
        return [blob[start:start + size] for start in range(4, len(blob), width)]


def _stamps(stamps_ns, count: int) -> np.ndarray:
    """builtin_interfaces/Time (sec, nanosec) of each stamp, shape (count, 2), int64.

    Raises ValueError for a count that does not match or seconds outside int32.
    """
    stamps = np.asarray(stamps_ns, dtype=np.int64).reshape(-1)
    if len(stamps) != count:
        raise ValueError(f"{len(stamps)} stamps for {count} messages")
    time = np.stack(np.divmod(stamps, _NS), axis=-1)
    if count and (time[:, 0].min() < _INT32_MIN or time[:, 0].max() > _INT32_MAX):
        raise ValueError("stamp seconds out of the int32 range of builtin_interfaces/Time")
    return time


def _batches(count: int):
    """Slices of at most _BATCH_SIZE messages: the temporaries of one batch stay in the
    CPU caches (a batch of 1000 cables takes twice as long as eight of 125)."""
    return [slice(start, start + _BATCH_SIZE) for start in range(0, count, _BATCH_SIZE)]


def _float_rows(values, count: int, width: int, name: str) -> np.ndarray:
    array = np.asarray(values, dtype=float)
    if count == 0 and array.size == 0:
        return array.reshape(0, width)
    if array.shape != (count, width):
        raise ValueError(f"{name} has shape {array.shape}, expected {(count, width)}")
    return array


@functools.lru_cache(maxsize=64)
def _float64_array_layout(label: str, count: int) -> _Layout:
    """std_msgs/Float64MultiArray: one dimension ``label`` of size = stride = ``count``."""
    w = _LayoutWriter()
    w.uint32(1)             # layout.dim: one MultiArrayDimension
    w.string(label)
    w.uint32(count)         # size
    w.uint32(count)         # stride
    w.uint32(0)             # layout.data_offset
    data = w.float64_sequence(count)
    return _Layout.build(w, float64={"data": data})


@functools.lru_cache(maxsize=64)
def _path_layout(frame_id: str, point_count: int) -> _Layout:
    """nav_msgs/Path of ``point_count`` poses, each stamped like the path."""
    w = _LayoutWriter()
    stamps = [w.header(frame_id)]
    w.uint32(point_count)
    poses = []
    for _ in range(point_count):
        stamps.append(w.header(frame_id))
        poses.append(w.pose())
    return _Layout.build(w, stamps, float64={"poses": np.reshape(poses, (point_count, 7))})


def _marker_start(w: _LayoutWriter, frame_id: str, ns: str, marker_type: int, color) -> dict:
    """visualization_msgs/Marker fields up to ``frame_locked``; the slots it may fill."""
    stamp = w.header(frame_id)
    w.string(ns)
    w.int32(0)              # id
    w.int32(marker_type)
    w.int32(_ADD)
    pose = w.pose()
    scale_slots = w.float64s(0.0, 0.0, 0.0)
    w.float32s(*color)
    w.int32(0)              # lifetime.sec
    w.uint32(0)             # lifetime.nanosec
    w.octet(0)              # frame_locked
    return {"stamp": stamp, "position": pose[:3], "scale": scale_slots}


def _marker_media(w: _LayoutWriter) -> None:
    """Marker fields texture_resource .. uv_coordinates, all empty."""
    w.string("")            # texture_resource
    w.header("")            # texture: sensor_msgs/CompressedImage, unstamped
    w.string("")            # texture.format
    w.uint32(0)             # texture.data
    w.uint32(0)             # uv_coordinates


def _marker_end(w: _LayoutWriter) -> None:
    """Marker fields after ``text``, all empty."""
    w.string("")            # mesh_resource
    w.string("")            # mesh_file.filename
    w.uint32(0)             # mesh_file.data
    w.octet(0)              # mesh_use_embedded_materials


@dataclass(frozen=True)
class _MarkerArrayLayout:
    """MarkerArray up to the label text (``prefix``), and what follows the text.

    ``suffixes[k]`` follows a text of ``k`` (mod 4) bytes: its NUL, the
    padding that the text's length leaves, and the fields after it.
    """

    prefix: _Layout
    suffixes: tuple[bytes, bytes, bytes, bytes]


@functools.lru_cache(maxsize=64)
def _marker_array_layout(frame_id: str, point_count: int) -> _MarkerArrayLayout:
    w = _LayoutWriter()
    w.uint32(3)
    cable = _marker_start(w, frame_id, "cable", _LINE_STRIP, _WHITE)
    w.uint32(point_count)
    points = [w.float64s(0.0, 0.0, 0.0) for _ in range(point_count)]
    w.uint32(point_count)
    colors = [w.float32s(0.0, 0.0, 0.0, 0.0) for _ in range(point_count)]
    _marker_media(w)
    w.string("")            # text
    _marker_end(w)
    buoy = _marker_start(w, frame_id, "buoy", _SPHERE, _BUOY_COLOR)
    w.uint32(0)             # points
    w.uint32(0)             # colors
    _marker_media(w)
    w.string("")
    _marker_end(w)
    label = _marker_start(w, frame_id, "label", _TEXT_VIEW_FACING, _WHITE)
    w.uint32(0)
    w.uint32(0)
    _marker_media(w)
    text_length = w.uint32(0)
    prefix = _Layout.build(
        w, [cable["stamp"], buoy["stamp"], label["stamp"]],
        float64={"cable_scale": cable["scale"][:1],
                 "points": np.reshape(points, (point_count, 3)),
                 "buoy_position": buoy["position"], "buoy_scale": buoy["scale"],
                 "label_position": label["position"], "label_scale": label["scale"][2:]},
        float32={"colors": np.reshape(colors, (point_count, 4))},
        uint32={"text_length": [text_length]})
    suffixes = []
    for remainder in range(4):
        tail = _LayoutWriter(origin=w.offset + remainder + 1)
        _marker_end(tail)
        suffixes.append(b"\0" + bytes(tail.body))
    return _MarkerArrayLayout(prefix, tuple(suffixes))


# ------------------------------------------------------------------- decoder
_TWIST_CODECS = {  # encapsulation kind -> (sec, nanosec, frame_id length), (linear x, y)
    0: (struct.Struct(">iII"), struct.Struct(">dd")),   # CDR_BE
    1: (struct.Struct("<iII"), struct.Struct("<dd")),   # CDR_LE
}
_TWIST_SIZE = 48  # geometry_msgs/Twist: six float64


def decode_twist_stamped(data: bytes) -> tuple[float, float, int]:
    """(twist.linear.x, twist.linear.y, header stamp [ns]) of a geometry_msgs/TwistStamped.

    What ``messages.current_from_twist(deserialize_message(data, TwistStamped))``
    returns: east and north [m/s] and the stamp of the current.

    Parameters
    ----------
    data : bytes-like
        Serialised message: a 4-byte encapsulation header (``00 01``
        little-endian or ``00 00`` big-endian plain CDR; the options bytes are
        ignored, as by Fast CDR), then the CDR body.  Trailing bytes are
        ignored; the frame id is skipped, not decoded.

    Returns
    -------
    tuple of (float, float, int)

    Raises
    ------
    ValueError
        Data too short for the message, a frame id length beyond the data, or
        an encapsulation other than plain CDR.
    """
    size = len(data)
    if size < 16:
        raise ValueError(f"TwistStamped CDR of {size} bytes is too short for its header")
    codecs = _TWIST_CODECS.get(data[1]) if data[0] == 0 else None
    if codecs is None:
        raise ValueError(f"unsupported CDR encapsulation {bytes(data[:2]).hex(' ')} "
                         "(expected plain CDR, 00 01 or 00 00)")
    head, linear_xy = codecs
    sec, nanosec, frame_id_length = head.unpack_from(data, 4)
    if frame_id_length > size - 16:
        raise ValueError(f"TwistStamped frame_id length {frame_id_length} exceeds the "
                         f"{size - 16} bytes left")
    # The float64 twist is 8-aligned relative to the body (byte 4 of the data).
    twist = 4 + ((12 + frame_id_length + 7) & ~7)
    if size < twist + _TWIST_SIZE:
        raise ValueError(f"TwistStamped CDR of {size} bytes ends inside the twist "
                         f"({twist + _TWIST_SIZE} needed)")
    east, north = linear_xy.unpack_from(data, twist)
    return east, north, sec * _NS + nanosec


# ------------------------------------------------------------------ encoders
def _float64_multi_arrays(data: np.ndarray, label: str) -> list[bytes]:
    """std_msgs/Float64MultiArray of each row of ``data`` (N, M), one dimension ``label``."""
    layout = _float64_array_layout(label, data.shape[1])
    rows = np.tile(layout.row, (len(data), 1))
    rows.view("<f8")[:, layout.float64["data"]] = data
    return layout.messages(rows)


def frequencies(hz, label: str) -> list[bytes]:
    """std_msgs/Float64MultiArray of mode frequencies, one message per row of ``hz``.

    Parameters
    ----------
    hz : array_like, shape (N, M)
        Frequencies [Hz], mode 1 first; ``M`` may be 0.
    label : str
        ``layout.dim[0].label`` (``"in_plane_hz"`` or ``"out_of_plane_hz"``).

    Returns
    -------
    list of bytes
        ``serialize_message(messages.frequencies_message(hz[i], label))``.
    """
    hz = np.asarray(hz, dtype=float)
    if hz.ndim != 2:
        raise ValueError(f"hz has shape {hz.shape}, expected (N, M)")
    return _float64_multi_arrays(hz, label)


def equilibrium(values) -> list[bytes]:
    """std_msgs/Float64MultiArray ``~/equilibrium``, one message per row of ``values``.

    Parameters
    ----------
    values : array_like, shape (N, len(EQUILIBRIUM_FIELDS))
        Rows of :func:`equilibrium_values`.

    Returns
    -------
    list of bytes
        ``serialize_message(messages.equilibrium_message(analysis, stamp_ns))``.
    """
    values = np.asarray(values, dtype=float)
    return _float64_multi_arrays(
        _float_rows(values, len(values), len(EQUILIBRIUM_FIELDS), "values"), EQUILIBRIUM_LABEL)


def _check_points(points) -> np.ndarray:
    points = np.asarray(points, dtype=float)
    if points.ndim != 3 or points.shape[2] != 3:
        raise ValueError(f"points have shape {points.shape}, expected (N, P, 3)")
    return points


def paths(stamps_ns, points, frame_id: str) -> list[bytes]:
    """nav_msgs/Path ``~/cable_shape``, one message per cable.

    Parameters
    ----------
    stamps_ns : array_like of int, shape (N,)
        Header stamps [ns].
    points : array_like, shape (N, P, 3)
        Cable points, anchor first, in ``frame_id``.
    frame_id : str

    Returns
    -------
    list of bytes
        ``serialize_message(messages.path_message(analysis, frame_id, stamp))`` for
        an analysis whose ``shape_enu`` is ``points[i]``.

    Raises
    ------
    ValueError
        Shapes that do not match, or a stamp beyond the int32 seconds of
        builtin_interfaces/Time.
    """
    points = _check_points(points)
    count, point_count = points.shape[:2]
    stamps = _stamps(stamps_ns, count)
    layout = _path_layout(frame_id, point_count)
    encoded = []
    for batch in _batches(count):
        rows = layout.rows(stamps[batch])
        poses = np.concatenate([points[batch], tangent_quaternions(points[batch])], axis=-1)
        rows.view("<f8")[:, layout.float64["poses"]] = poses
        encoded += layout.messages(rows)
    return encoded


def marker_arrays(stamps_ns, points, tension, buoy_diameter, buoy_position, tension_at_buoy,
                  tension_at_anchor, first_in_plane_hz: Sequence[float | None], frame_id: str,
                  line_width: float = DEFAULT_LINE_WIDTH) -> list[bytes]:
    """visualization_msgs/MarkerArray ``~/markers``, one message per cable.

    Parameters
    ----------
    stamps_ns : array_like of int, shape (N,)
        Header stamps [ns].
    points : array_like, shape (N, P, 3)
        Cable points, anchor first, in ``frame_id``.
    tension : array_like, shape (N, P)
        Tension at the points (:func:`tension_at_points`) [N], for the colours.
    buoy_diameter : array_like, shape (N,)
        [m]
    buoy_position : array_like, shape (N, 3)
        Buoy relative to the anchor, in ``frame_id`` [m].
    tension_at_buoy, tension_at_anchor : array_like, shape (N,)
        For the label [N].
    first_in_plane_hz : sequence of float or None, length N
        Lowest in-plane frequency for the label [Hz], None if there is none.
    frame_id : str
    line_width : float
        Width of the cable LINE_STRIP [m].

    Returns
    -------
    list of bytes
        ``serialize_message(messages.marker_array(analysis, frame_id, stamp, diameter,
        line_width))``.

    Raises
    ------
    ValueError
        Shapes or lengths that do not match, or a stamp beyond the int32
        seconds of builtin_interfaces/Time.
    """
    points = _check_points(points)
    count, point_count = points.shape[:2]
    tension = _float_rows(tension, count, point_count, "tension")
    diameter = np.asarray(buoy_diameter, dtype=float).reshape(count)
    buoy = _float_rows(buoy_position, count, 3, "buoy_position")
    layout = _marker_array_layout(frame_id, point_count)
    texts = [marker_label_text(tb, ta, f1).encode() for tb, ta, f1 in
             zip(np.asarray(tension_at_buoy, float).reshape(count).tolist(),
                 np.asarray(tension_at_anchor, float).reshape(count).tolist(),
                 first_in_plane_hz, strict=True)]

    text_lengths = np.fromiter(map(len, texts), np.uint32, count) + 1
    stamps = _stamps(stamps_ns, count)
    prefix, suffixes = layout.prefix, layout.suffixes
    slots = prefix.float64
    encoded = []
    for batch in _batches(count):
        rows = prefix.rows(stamps[batch])
        f64 = rows.view("<f8")
        f64[:, slots["cable_scale"]] = float(line_width)
        f64[:, slots["points"]] = points[batch]
        f64[:, slots["buoy_position"]] = buoy[batch]
        f64[:, slots["buoy_scale"]] = diameter[batch, None]
        label_position = buoy[batch].copy()
        label_position[:, 2] = label_position[:, 2] + diameter[batch] + 0.5   # (z + d) + 0.5
        f64[:, slots["label_position"]] = label_position
        f64[:, slots["label_scale"]] = np.maximum(diameter[batch], 0.3)[:, None]
        rows.view("<f4")[:, prefix.float32["colors"]] = \
            tension_colors(tension[batch]).astype(np.float32)
        rows.view("<u4")[:, prefix.uint32["text_length"]] = text_lengths[batch, None]
        # each message: its prefix row, the text, and the suffix for the text's length
        blob = memoryview(rows.tobytes())
        encoded += [b"".join((blob[start:start + prefix.size], text, suffixes[len(text) & 3]))
                    for start, text in zip(range(4, len(blob), rows.shape[1]), texts[batch])]
    return encoded


# DiagnosticArray up to the status name: encapsulation, header (frame_id ""), one
# status, its level octet and the padding before the name.
_DIAGNOSTIC_HEAD = struct.Struct("<4siII1s3xIB3x")
_CDR_LE = b"\x00\x01\x00\x00"
_KEY_RECORDS: dict[str, bytes] = {}
_KEY_RECORDS_MAX = 1024   # bounded: keys come from a small fixed set, values are not cached


def _key_record(key: str) -> bytes:
    record = _aligned_record(_string_bytes(key))
    if len(_KEY_RECORDS) < _KEY_RECORDS_MAX:
        _KEY_RECORDS[key] = record
    return record


def diagnostic_array(stamp_ns: int, level: int, name: str, message: str, hardware_id: str,
                     values: Sequence[tuple[str, str]]) -> bytes:
    """diagnostic_msgs/DiagnosticArray with one DiagnosticStatus and an empty frame id.

    Parameters
    ----------
    stamp_ns : int
        Header stamp [ns].
    level : int
        DiagnosticStatus level, 0..255 (OK, WARN, ERROR, STALE = 0..3).
    name, message, hardware_id : str
    values : sequence of (str, str)
        Key/value pairs, in order.

    Returns
    -------
    bytes
        ``serialize_message(messages.diagnostic_array(status, stamp_ns, name,
        hardware_id))`` for a status with this level, message and values.

    Raises
    ------
    ValueError
        A level outside 0..255, a stamp beyond the int32 seconds of
        builtin_interfaces/Time, or text that cannot be UTF-8 encoded (a lone
        surrogate: UnicodeEncodeError, as rclpy raises).
    """
    sec, nanosec = divmod(int(stamp_ns), _NS)
    if not _INT32_MIN <= sec <= _INT32_MAX:
        raise ValueError(f"stamp {stamp_ns} ns: seconds out of the int32 range of "
                         "builtin_interfaces/Time")
    level = int(level)
    if not 0 <= level <= 255:
        raise ValueError(f"diagnostic level {level} is not an octet")
    parts = [_DIAGNOSTIC_HEAD.pack(_CDR_LE, sec, nanosec, 1, b"", 1, level),
             _aligned_record(_string_bytes(name)), _aligned_record(_string_bytes(message)),
             _aligned_record(_string_bytes(hardware_id)), struct.pack("<I", len(values))]
    # The hot loop of a diagnostics message: cached key records, and the value records
    # assembled from table lookups (every record starts 4-aligned, so it does not depend
    # on where it is).
    key_records = _KEY_RECORDS
    length_prefix, nul_and_padding = _LENGTH_PREFIX, _NUL_AND_PADDING
    n = -1   # byte count of the last string, for the trailing padding
    for key, value in values:
        data = value.encode()
        n = len(data)
        if n < _PREFIXED_LENGTHS and "\0" not in value:
            parts += (key_records.get(key) or _key_record(key), length_prefix[n], data,
                      nul_and_padding[n & 3])
        else:
            data = _string_bytes(value)
            n = len(data)
            parts += (key_records.get(key) or _key_record(key), _aligned_record(data))
    # The message ends at the NUL of its last value, without the padding after it (the
    # last part is that value's record or its NUL and padding).
    trailing = -(n + 1) & 3 if values else 0
    if trailing:
        parts[-1] = parts[-1][:-trailing]
    return b"".join(parts)


def analysis_outputs(analyses: Sequence, stamps_ns: Sequence[int], frame_id: str,
                     buoy_diameters, line_width: float = DEFAULT_LINE_WIDTH
                     ) -> list[AnalysisCdr]:
    """The seven serialised outputs of each analysis, batched.

    Parameters
    ----------
    analyses : sequence of cable_buoy_ros.physics.Analysis
        Point and mode counts may differ between analyses (a parameter
        update); each layout is encoded as one batch.
    stamps_ns : sequence of int
        Stamp of each analysis's input current [ns].
    frame_id : str
        Frame of the cable shape and markers.
    buoy_diameters : float or sequence of float
        Buoy diameter of each analysis's system [m].
    line_width : float
        Width of the cable LINE_STRIP [m].

    Returns
    -------
    list of AnalysisCdr
        In the order of ``analyses``: ``serialize_message`` of each field of
        ``messages.analysis_outputs(analysis, stamp, frame_id, diameter)``.
    """
    count = len(analyses)
    if len(stamps_ns) != count:
        raise ValueError(f"{len(stamps_ns)} stamps for {count} analyses")
    diameters = np.broadcast_to(np.asarray(buoy_diameters, dtype=float), (count,))
    groups: dict[tuple[int, int, int], list[int]] = {}
    shapes = []
    for index, analysis in enumerate(analyses):
        shape = analysis.shape_enu
        shapes.append(shape)
        key = (len(shape), len(analysis.in_plane_hz), len(analysis.out_of_plane_hz))
        groups.setdefault(key, []).append(index)
    outputs: list[AnalysisCdr | None] = [None] * count
    for (point_count, _, _), members in groups.items():
        batch = [analyses[i] for i in members]
        stamps = [int(stamps_ns[i]) for i in members]
        # (np.array of a list of equal arrays is twice as fast as np.stack)
        points = np.array([shapes[i] for i in members], dtype=float)
        buoy = points[:, -1]
        eq_values = [equilibrium_values(a, stamp) for a, stamp in zip(batch, stamps)]
        tension = np.array([tension_at_points(a.equilibrium.tension, point_count)
                            for a in batch])
        in_plane = np.array([a.in_plane_hz for a in batch], dtype=float)
        out_of_plane = np.array([a.out_of_plane_hz for a in batch], dtype=float)
        in_plane_damping = np.array([a.in_plane_damping_ratio for a in batch], dtype=float)
        out_of_plane_damping = np.array([a.out_of_plane_damping_ratio for a in batch],
                                        dtype=float)
        first_in_plane = in_plane[:, 0].tolist() if in_plane.shape[1] else [None] * len(batch)
        encoded = zip(
            frequencies(in_plane, IN_PLANE_LABEL),
            frequencies(out_of_plane, OUT_OF_PLANE_LABEL),
            equilibrium(eq_values),
            paths(stamps, points, frame_id),
            marker_arrays(stamps, points, tension, diameters[members], buoy,
                          [v[6] for v in eq_values], [v[7] for v in eq_values],
                          first_in_plane, frame_id, line_width),
            frequencies(in_plane_damping, IN_PLANE_DAMPING_LABEL),
            frequencies(out_of_plane_damping, OUT_OF_PLANE_DAMPING_LABEL))
        for index, messages in zip(members, encoded):
            outputs[index] = AnalysisCdr(*messages)
    return outputs


ANALYSIS_TOPICS = ("in_plane_frequencies", "out_of_plane_frequencies", "equilibrium",
                   "cable_shape", "markers", "in_plane_damping_ratios",
                   "out_of_plane_damping_ratios")
"""The node's analysis outputs, relative to ``~`` (its fully qualified name), in order."""
DIAGNOSTICS_TOPIC = "/diagnostics"


def first_output(publication) -> tuple[str, bytes]:
    """``~/in_plane_frequencies`` of an ``AnalysisOutput`` alone, as :func:`encode` gives it
    first: the output a supervisor waits for, which the node publishes before it encodes
    the other six."""
    return ANALYSIS_TOPICS[0], frequencies([publication.analysis.in_plane_hz],
                                           IN_PLANE_LABEL)[0]


def encode(publications: Sequence) -> list[list[tuple[str, bytes]]]:
    """CDR of the monitor's publications (its :class:`~cable_buoy_ros.monitor.monitor.Step`),
    the one encoder of the node and the replay.

    Returns, aligned with ``publications``, the ``(topic, bytes)`` pairs each one
    publishes: an ``AnalysisOutput`` the seven :data:`ANALYSIS_TOPICS` (relative
    names), a ``DiagnosticsOutput`` one :data:`DIAGNOSTICS_TOPIC` message.  The
    analysis outputs of consecutive publications in one frame are encoded in one
    batch (:func:`analysis_outputs`).
    """
    encoded: list[list[tuple[str, bytes]] | None] = [None] * len(publications)
    run: list[int] = []

    def flush() -> None:
        outputs = analysis_outputs(
            [publications[i].analysis for i in run], [publications[i].stamp_ns for i in run],
            publications[run[0]].frame_id,
            [publications[i].analysis.system.buoy.diameter for i in run])
        for index, output in zip(run, outputs):
            encoded[index] = list(zip(ANALYSIS_TOPICS, output))
        run.clear()

    for index, publication in enumerate(publications):
        if hasattr(publication, "analysis"):
            if run and publications[run[0]].frame_id != publication.frame_id:
                flush()
            run.append(index)
            continue
        status = publication.status
        encoded[index] = [(DIAGNOSTICS_TOPIC, diagnostic_array(
            publication.stamp_ns, int(status.level), publication.name, status.message,
            publication.hardware_id, status.values))]
    if run:
        flush()
    return encoded
