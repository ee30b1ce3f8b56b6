"""cable_buoy_ros.monitor.cdr against rclpy: serialised bytes and decoded values.

The reference is ``rclpy.serialization.serialize_message`` of the
:mod:`cable_buoy_ros.ros.messages` builders (and ``deserialize_message`` for the
decoder).  Fast CDR leaves alignment padding uninitialised, so rclpy's bytes
there vary from call to call; :func:`assert_same_cdr` locates the padding
independently, by walking the rclpy message with its type description, and
requires every other byte to be identical and cdr's padding to be zero.
"""

from __future__ import annotations

import struct
from types import SimpleNamespace

import numpy as np
import pytest

from monitor_steps import update_current
from rclpy.serialization import deserialize_message, serialize_message
from rosidl_parser.definition import (AbstractString, BasicType, NamespacedType,
                                      UnboundedSequence)

from conftest import table1
from cable_buoy_ros.monitor import cdr
import rclpy_messages as messages
from cable_buoy_ros.ros import messages as ros_messages
from cable_buoy_ros import physics
from cable_buoy_ros.monitor.monitor import Monitor

S = 1_000_000_000

FRAME_IDS = ["", "a", "ab", "abc", "abcd", "anchor", "abcdefg", "abcdefgh", "abcdefghi",
             "bojé", "浮标"]
STAMPS = [0, 1, 999_999_999, 12 * S + 5, 1_700_000_000 * S + 999_999_999,
          (2**31 - 1) * S + 999_999_999, -1, -(2**31) * S]
TEXTS = ["", "x", "OK", "abc", "mooring_monitor", "température 4 °C", "浮标", "wave 🌊",
         "tab\tnewline\n", "x" * 300]


# --------------------------------------------------------------- reference
_PRIMITIVE_SIZES = {"boolean": 1, "octet": 1, "char": 1, "int8": 1, "uint8": 1,
                    "int16": 2, "uint16": 2, "int32": 4, "uint32": 4, "float": 4,
                    "int64": 8, "uint64": 8, "double": 8}


class _PaddingWalk:
    """Size and alignment padding of a message's CDR body, from its rosidl type description."""

    def __init__(self) -> None:
        self.offset = 0
        self.padding: list[int] = []

    def align(self, size: int) -> None:
        while self.offset % size:
            self.padding.append(self.offset)
            self.offset += 1

    def primitive(self, size: int) -> None:
        self.align(size)
        self.offset += size

    def value(self, slot_type, value) -> None:
        if isinstance(slot_type, BasicType):
            self.primitive(_PRIMITIVE_SIZES[slot_type.typename])
        elif isinstance(slot_type, AbstractString):
            self.primitive(4)
            self.offset += len(value.encode().split(b"\0")[0]) + 1
        elif isinstance(slot_type, NamespacedType):
            self.message(value)
        elif isinstance(slot_type, UnboundedSequence):
            self.primitive(4)
            if isinstance(slot_type.value_type, BasicType):
                # Fast CDR aligns a primitive array even when it is empty
                self.align(_PRIMITIVE_SIZES[slot_type.value_type.typename])
            for item in value:
                self.value(slot_type.value_type, item)
        else:
            raise NotImplementedError(slot_type)

    def message(self, msg) -> None:
        for name, slot_type in zip(msg.get_fields_and_field_types(), msg.SLOT_TYPES):
            self.value(slot_type, getattr(msg, name))


def assert_same_cdr(encoded: bytes, msg) -> None:
    """``encoded`` is rclpy's serialisation of ``msg``, with zeros for padding."""
    reference = serialize_message(msg)
    walk = _PaddingWalk()
    walk.message(msg)
    assert 4 + walk.offset == len(reference)
    assert len(encoded) == len(reference)
    data = np.frombuffer(encoded, np.uint8)
    padding = np.zeros(len(reference), bool)
    padding[4 + np.asarray(walk.padding, dtype=int)] = True
    differ = np.flatnonzero((data != np.frombuffer(reference, np.uint8)) & ~padding)
    assert differ.size == 0, f"bytes {differ[:8].tolist()} of {len(encoded)} differ"
    assert not data[padding].any(), "padding is not zero"
    # and rclpy reads it back as the same message
    again = serialize_message(deserialize_message(encoded, type(msg)))
    same = np.frombuffer(again, np.uint8) == np.frombuffer(reference, np.uint8)
    assert (same | padding).all()


def fake_analysis(points, tension, buoy, in_plane_hz):
    """What messages.path_message / marker_array read from an Analysis."""
    tension = np.asarray(tension, dtype=float)
    return SimpleNamespace(
        shape_enu=np.asarray(points, dtype=float), buoy_position_enu=np.asarray(buoy),
        in_plane_hz=np.asarray(in_plane_hz, dtype=float),
        equilibrium=SimpleNamespace(tension=tension, tension_at_buoy=tension[-1],
                                    tension_at_anchor=tension[0]))


def random_points(rng, count: int, point_count: int) -> np.ndarray:
    points = rng.normal(scale=20.0, size=(count, point_count, 3))
    if point_count >= 3:
        points[0, 1] = points[0, 0]           # a zero tangent at the anchor ...
        points[0, 2] = points[0, 0]
        points[1 % count, :, :2] = 0.0        # ... and a vertical cable
    return points


@pytest.fixture(scope="module")
def analyses():
    """Table 1 analyses: both frequency models, several currents and mode counts."""
    out = []
    for model, modes, currents in [("variable_tension", 6, [(0.0, 0.0), (1.0, 0.3), (-0.4, 1.9)]),
                                   ("taut", 6, [(0.5, -0.5), (2.0, 0.0)]),
                                   ("taut", 1, [(0.7, 0.1)]),
                                   ("taut", 7, [(0.0, -1.2), (1.5, 1.5)])]:
        system, settings = table1(**{"modes.model": model, "modes.count": modes})
        out += [physics.analyze(system, east, north, settings) for east, north in currents]
    return out


# ------------------------------------------------------------- encoders
@pytest.mark.parametrize("mode_count", [0, 1, 6, 7])
def test_frequencies(mode_count):
    rng = np.random.default_rng(mode_count)
    for label in FRAME_IDS + [cdr.IN_PLANE_LABEL, cdr.OUT_OF_PLANE_LABEL]:
        hz = rng.exponential(3.0, size=(4, mode_count))
        if mode_count:
            hz[1, 0] = np.nan
            hz[2, -1] = -0.0
            hz[3, 0] = np.inf
        for row, encoded in zip(hz, cdr.frequencies(hz, label), strict=True):
            assert_same_cdr(encoded, messages.frequencies_message(row, label))


def test_equilibrium_of_real_analyses(analyses):
    stamps = STAMPS[:len(analyses)]
    values = [messages.equilibrium_values(a, s) for a, s in zip(analyses, stamps)]
    for a, s, encoded in zip(analyses, stamps, cdr.equilibrium(values), strict=True):
        assert_same_cdr(encoded, messages.equilibrium_message(a, s))


def test_equilibrium_of_random_values():
    # equilibrium_message is frequencies_message's layout with EQUILIBRIUM_LABEL
    values = np.random.default_rng(1).normal(size=(5, len(cdr.EQUILIBRIUM_FIELDS)))
    values[0, :3] = (np.nan, -0.0, -np.inf)
    for row, encoded in zip(values, cdr.equilibrium(values), strict=True):
        assert_same_cdr(encoded, messages.frequencies_message(row, cdr.EQUILIBRIUM_LABEL))
    assert cdr.equilibrium([]) == []


@pytest.mark.parametrize("point_count", [1, 2, 3, 33])
def test_paths(point_count):
    rng = np.random.default_rng(point_count)
    for frame_id in FRAME_IDS:
        points = random_points(rng, len(STAMPS), point_count)
        encoded = cdr.paths(STAMPS, points, frame_id)
        for stamp, shape, data in zip(STAMPS, points, encoded, strict=True):
            assert_same_cdr(data, messages.path_message(SimpleNamespace(shape_enu=shape),
                                                        frame_id, stamp))


def test_path_orientations_are_the_messages_quaternions_in_large_batches():
    # one batch of many cables (the replay's case) against one message per cable
    points = random_points(np.random.default_rng(7), 300, 33)
    encoded = cdr.paths([5] * len(points), points, "anchor")
    for k in range(0, 300, 37):
        assert_same_cdr(encoded[k], messages.path_message(
            SimpleNamespace(shape_enu=points[k]), "anchor", 5))


def test_marker_arrays_in_large_batches(analyses):
    # more cables than one internal batch, against one message per cable
    count = 300
    analysis = [analyses[k % len(analyses)] for k in range(count)]
    points = np.array([a.shape_enu for a in analysis])
    tension = np.array([a.equilibrium.tension for a in analysis])
    stamps = [S * k for k in range(count)]
    diameters = np.linspace(0.1, 1.0, count)
    encoded = cdr.marker_arrays(stamps, points, tension, diameters, points[:, -1],
                                tension[:, -1], tension[:, 0],
                                [a.in_plane_hz[0] for a in analysis], "anchor")
    for k in range(0, count, 23):
        assert_same_cdr(encoded[k], messages.marker_array(analysis[k], "anchor", stamps[k],
                                                          diameters[k]))


@pytest.mark.parametrize("point_count", [1, 2, 33])
def test_marker_arrays(point_count):
    rng = np.random.default_rng(100 + point_count)
    count = len(STAMPS)
    texts = set()
    for frame_id in FRAME_IDS:
        points = random_points(rng, count, point_count)
        # tensions over many magnitudes (label texts of every length mod 4), one cable of
        # uniform tension, one NaN, and solutions sampled differently from the shape
        scale = 10.0 ** rng.integers(0, 9, size=(count, 1))
        solution_points = [point_count if i % 2 else 10 + i for i in range(count)]
        tensions = [rng.uniform(0.5, 1.5, size=n) * s for n, s in zip(solution_points, scale)]
        tensions[2][:] = 800.0
        tensions[3][-1] = np.nan
        buoys = rng.normal(size=(count, 3)) * 30.0
        diameters = rng.uniform(0.05, 2.0, size=count)
        first_hz = [None if i == 4 else float(rng.exponential(1.0)) for i in range(count)]
        fakes = [fake_analysis(p, t, b, [] if f is None else [f, 2 * f])
                 for p, t, b, f in zip(points, tensions, buoys, first_hz)]
        encoded = cdr.marker_arrays(
            STAMPS, points, np.stack([cdr.tension_at_points(t, point_count) for t in tensions]),
            diameters, buoys, [t[-1] for t in tensions], [t[0] for t in tensions], first_hz,
            frame_id, line_width=0.07)
        for fake, stamp, diameter, data in zip(fakes, STAMPS, diameters, encoded, strict=True):
            msg = messages.marker_array(fake, frame_id, stamp, diameter, line_width=0.07)
            assert_same_cdr(data, msg)
            texts.add(msg.markers[2].text)
    assert {len(text) % 4 for text in texts} == {0, 1, 2, 3}
    assert any(text.endswith("f1 n/a") for text in texts)
    assert any(text.endswith(" Hz") for text in texts)


def random_text(rng) -> str:
    alphabet = "abcdefghijk lmnop_:.,;-0123456789éü°日本🌊"
    return "".join(rng.choice(list(alphabet), size=int(rng.integers(0, 40))))


def test_diagnostic_arrays():
    rng = np.random.default_rng(3)
    for k in range(60):
        values = tuple((random_text(rng), random_text(rng))
                       for _ in range(int(rng.integers(0, 8))))
        if k % 7 == 0:
            values += (("key", TEXTS[k % len(TEXTS)]),)
        status = SimpleNamespace(level=int(rng.choice([0, 1, 2, 3, 255])),
                                 message=TEXTS[k % len(TEXTS)], values=values)
        name, hardware_id = random_text(rng), FRAME_IDS[k % len(FRAME_IDS)]
        stamp = STAMPS[k % len(STAMPS)]
        assert_same_cdr(cdr.diagnostic_array(stamp, status.level, name, status.message,
                                             hardware_id, status.values),
                        messages.diagnostic_array(status, stamp, name, hardware_id))


def test_diagnostic_array_of_the_monitor_status():
    monitor = Monitor(start_ns=0)
    statuses = [monitor.status(0)]
    update_current(monitor, 1.0, 0.3, 5 * S, 5 * S)
    statuses.append(monitor.status(5 * S + 100))
    update_current(monitor, float("nan"), 0.3, 6 * S, 6 * S)
    statuses.append(monitor.status(6 * S))
    for status in statuses:
        assert_same_cdr(cdr.diagnostic_array(7 * S, status.level, "mooring_monitor: mooring",
                                             status.message, "anchor", status.values),
                        messages.diagnostic_array(status, 7 * S, "mooring_monitor: mooring",
                                                  "anchor"))


def test_strings_end_at_a_nul_as_in_rclpy():
    status = SimpleNamespace(level=1, message="before\0after",
                             values=(("k\0ey", "va\0lue"), ("x" * 5000, "y\0"), ("a", "\0")))
    assert_same_cdr(cdr.diagnostic_array(S, 1, "na\0me", status.message, "hw", status.values),
                    messages.diagnostic_array(status, S, "na\0me", "hw"))
    hz = np.ones((1, 2))
    assert_same_cdr(cdr.frequencies(hz, "lab\0el")[0], messages.frequencies_message(hz[0],
                                                                                   "lab\0el"))


def test_long_strings():
    status = SimpleNamespace(level=2, message="m" * 4097,
                             values=(("k" * 4095, "v" * 4096), ("last", "é" * 2999)))
    assert_same_cdr(cdr.diagnostic_array(S, 2, "n", status.message, "hw", status.values),
                    messages.diagnostic_array(status, S, "n", "hw"))


def test_unencodable_text_raises_like_rclpy():
    status = SimpleNamespace(level=0, message="ok", values=(("key", "\udc80"),))
    with pytest.raises(UnicodeEncodeError):
        serialize_message(messages.diagnostic_array(status, 0, "n", "hw"))
    with pytest.raises(UnicodeEncodeError):
        cdr.diagnostic_array(0, 0, "n", "ok", "hw", status.values)


def test_out_of_range_inputs_raise_value_error():
    too_late = 2**31 * S
    with pytest.raises(ValueError, match="int32"):
        cdr.diagnostic_array(too_late, 0, "n", "m", "hw", ())
    with pytest.raises(ValueError, match="octet"):
        cdr.diagnostic_array(0, 256, "n", "m", "hw", ())
    with pytest.raises(ValueError, match="int32"):
        cdr.paths([too_late], np.zeros((1, 2, 3)), "anchor")
    with pytest.raises(ValueError, match="stamps"):
        cdr.paths([0, 1], np.zeros((1, 2, 3)), "anchor")
    with pytest.raises(ValueError, match="shape"):
        cdr.frequencies(np.zeros(3), "hz")


def test_analysis_outputs_of_real_analyses(analyses):
    # mixed mode counts in one call: grouped by layout, returned in order
    stamps = [S * (k + 1) + 123 * k for k in range(len(analyses))]
    diameters = [0.6, 0.2, 1.1, 0.6, 0.3, 0.45, 0.6, 0.6][:len(analyses)]
    encoded = cdr.analysis_outputs(analyses, stamps, "anchor", diameters)
    assert len(encoded) == len(analyses)
    for analysis, stamp, diameter, outputs in zip(analyses, stamps, diameters, encoded):
        reference = messages.analysis_outputs(analysis, stamp, "anchor", diameter)
        for field in cdr.AnalysisCdr._fields:
            assert_same_cdr(getattr(outputs, field), getattr(reference, field))
    assert cdr.analysis_outputs([], [], "anchor", []) == []


def test_analysis_outputs_take_one_diameter_for_all(analyses):
    encoded = cdr.analysis_outputs(analyses[:2], [0, 1], "", 0.6)
    assert_same_cdr(encoded[1].markers, messages.marker_array(analyses[1], "", 1, 0.6))


def test_first_output_is_what_encode_publishes_first(analyses):
    from cable_buoy_ros.monitor.monitor import AnalysisOutput
    for analysis in analyses:
        publication = AnalysisOutput(analysis, 5 * S + 7, "anchor")
        topic, data = cdr.first_output(publication)
        assert topic == "in_plane_frequencies"
        assert (topic, data) == cdr.encode([publication])[0][0]
        assert_same_cdr(data, messages.frequencies_message(analysis.in_plane_hz,
                                                           "in_plane_hz"))


# -------------------------------------------------------------- decoder
def twist_message(rng, frame_id: str, stamp_ns: int):
    from geometry_msgs.msg import TwistStamped
    msg = TwistStamped()
    msg.header.frame_id = frame_id
    msg.header.stamp = ros_messages.ns_to_stamp(stamp_ns)
    for vector in (msg.twist.linear, msg.twist.angular):
        vector.x, vector.y, vector.z = (float(v) for v in rng.normal(size=3))
    return msg


def big_endian_twist(msg) -> bytes:
    """TwistStamped as big-endian plain CDR (encapsulation 00 00), encoded by hand."""
    frame_id = msg.header.frame_id.encode() + b"\0"
    body = struct.pack(">iII", msg.header.stamp.sec, msg.header.stamp.nanosec, len(frame_id))
    body += frame_id
    body += bytes(-len(body) % 8)
    twist = msg.twist
    body += struct.pack(">6d", twist.linear.x, twist.linear.y, twist.linear.z,
                        twist.angular.x, twist.angular.y, twist.angular.z)
    return b"\0\0\0\0" + body


def rclpy_current(data: bytes):
    from geometry_msgs.msg import TwistStamped
    return ros_messages.current_from_twist(deserialize_message(data, TwistStamped))


def test_decode_twist_stamped_like_rclpy():
    rng = np.random.default_rng(11)
    for frame_id in FRAME_IDS:
        for stamp in STAMPS:
            msg = twist_message(rng, frame_id, stamp)
            little = serialize_message(msg)
            big = big_endian_twist(msg)
            expected = ros_messages.current_from_twist(msg)
            assert rclpy_current(little) == expected
            assert rclpy_current(big) == expected       # rclpy reads the hand-made bytes
            assert cdr.decode_twist_stamped(little) == expected
            assert cdr.decode_twist_stamped(big) == expected
            assert cdr.decode_twist_stamped(memoryview(big)) == expected
            assert cdr.decode_twist_stamped(little + b"trailing") == expected


def test_decode_twist_stamped_with_an_empty_frame_id_length():
    # a string length of 0 (no NUL at all) is accepted by Fast CDR: the twist follows
    data = (b"\x00\x01\x00\x00" + struct.pack("<iII", 7, 8, 0) + bytes(4)
            + struct.pack("<6d", 1.5, -2.5, 3.0, 4.0, 5.0, 6.0))
    assert cdr.decode_twist_stamped(data) == rclpy_current(data) == (1.5, -2.5, 7 * S + 8)


def test_decode_twist_stamped_nan_and_options_bytes():
    msg = twist_message(np.random.default_rng(0), "x", 5)
    msg.twist.linear.x = float("nan")
    data = bytearray(serialize_message(msg))
    data[2:4] = b"\x12\x34"       # options: ignored by Fast CDR too
    east, north, stamp = cdr.decode_twist_stamped(bytes(data))
    assert np.isnan(east) and (north, stamp) == rclpy_current(bytes(data))[1:]


@pytest.mark.parametrize("endian", ["little", "big"])
def test_decode_twist_stamped_rejects_every_truncation(endian):
    msg = twist_message(np.random.default_rng(5), "anchor", 12 * S)
    data = serialize_message(msg) if endian == "little" else big_endian_twist(msg)
    for length in range(len(data)):
        with pytest.raises(ValueError) as error:
            cdr.decode_twist_stamped(data[:length])
        assert "\n" not in str(error.value)
        with pytest.raises(Exception):
            rclpy_current(data[:length])


def test_decode_twist_stamped_rejects_malformed_data():
    data = serialize_message(twist_message(np.random.default_rng(6), "abc", 1))
    for kind in (b"\x00\x02", b"\x00\x03", b"\x00\x07", b"\x01\x01", b"\xff\xff"):
        with pytest.raises(ValueError, match="encapsulation"):
            cdr.decode_twist_stamped(kind + data[2:])
    for length, reason in ((5, "ends inside the twist"), (53, "frame_id length"),
                           (2**32 - 1, "frame_id length")):
        corrupt = data[:12] + struct.pack("<I", length) + data[16:]
        with pytest.raises(ValueError, match=reason):
            cdr.decode_twist_stamped(corrupt)
        with pytest.raises(Exception):
            rclpy_current(corrupt)


def test_current_from_cdr_reads_what_rclpy_reads_and_nothing_else():
    """The node's and the replay's reader: plain CDR by cdr, the encapsulation flags Fast
    CDR also accepts by rclpy, the same values either way; unreadable data: ValueError."""
    msg = twist_message(np.random.default_rng(8), "enu", 7)
    data = serialize_message(msg)
    expected = ros_messages.current_from_twist(msg)
    assert ros_messages.current_from_cdr(data) == expected
    assert ros_messages.current_from_cdr(big_endian_twist(msg)) == expected
    for kind in (b"\x00\x03", b"\x00\x07"):  # rejected by cdr, read by rclpy
        assert rclpy_current(kind + data[2:]) == expected
        assert ros_messages.current_from_cdr(kind + data[2:]) == expected
    for bad in (b"\x00\x11" + data[2:], data[:20], b""):
        with pytest.raises(ValueError):
            ros_messages.current_from_cdr(bad)
