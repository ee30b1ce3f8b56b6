"""Typed, streaming reading and atomic writing of rosbag2 bags (sqlite3 and mcap).

Storage goes through ``rosbags`` (no rosbag2 C++ needed); message payloads are
CDR, turned into real ROS message objects with ``rclpy.serialization``.  Bags
written here are ones ``ros2 bag play`` accepts: a directory with
``metadata.yaml`` (rosbag2 format version 9, as Jazzy writes), the storage file,
full type names (``geometry_msgs/msg/TwistStamped``), the message definitions
and RIHS01 type hashes, and the QoS profiles each topic was offered with.

Every failure to read a bag is a :class:`BagError` whose one-line message names
the bag, and for a corrupt or truncated storage file the topic and message
offset where reading stopped.  Writers never leave partial output behind: they
write into a hidden temporary directory next to the target and rename it into
place only when the bag is complete; on any exception (KeyboardInterrupt
included) the temporary directory is removed.
"""

from __future__ import annotations

import contextlib
import importlib
import importlib.metadata
import os
import shutil
import struct
import sys
import tempfile
from collections import Counter
from pathlib import Path
from typing import Any, Iterable, Iterator, Mapping, NamedTuple, Sequence

from rosbags.interfaces import (
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)
from rosbags.rosbag2 import CompressionFormat, CompressionMode, Reader, StoragePlugin, Writer
from rosbags.rosbag2.storage_mcap import McapWriter as _McapStorage
from rosbags.rosbag2.storage_sqlite3 import Sqlite3Writer as _Sqlite3Storage
from rosbags.typesys import Stores, get_typestore

ROSBAGS_VERSION = importlib.metadata.version("rosbags")
VERIFIED_ROSBAGS_VERSIONS = ("0.11.9",)
"""rosbags versions whose private writer state :meth:`BagWriter.write_many` was checked
against (test/test_bag_write_many.py); others are written through the public API."""

__all__ = [
    "BagError",
    "BagMessage",
    "BagReader",
    "BagWriter",
    "STORAGE_FORMATS",
    "atomic_path",
    "check_outputs",
    "fq_topic",
    "message_class",
    "qos_sensor_data",
    "qos_reliable",
    "qos_latched",
    "serialize",
    "deserialize",
]

STORAGE_FORMATS = ("sqlite3", "mcap")
_BAG_VERSION = 9  # rosbag2 metadata version written by Jazzy

_TIME_DEFAULT = QosTime(0, 0)  # RMW_DURATION_UNSPECIFIED: the middleware default (infinite)


class BagError(Exception):
    """A bag cannot be read or written.  ``str(err)`` is one line.

    Attributes: ``path`` (the bag), ``topic`` and ``offset`` (0-based index of
    the message in the bag's time-ordered stream) when the failure is at a
    message, ``timestamp`` (ns) of that message or of the last good one.
    """

    def __init__(self, message: str, *, path: str | os.PathLike | None = None,
                 topic: str | None = None, offset: int | None = None,
                 timestamp: int | None = None) -> None:
        self.reason = " ".join(str(message).split())
        self.path = None if path is None else str(path)
        self.topic = topic
        self.offset = offset
        self.timestamp = timestamp
        super().__init__(self._text())

    def _text(self) -> str:
        where = []
        if self.topic is not None:
            where.append(f"topic {self.topic}")
        if self.offset is not None:
            where.append(f"message offset {self.offset}")
        if self.timestamp is not None:
            where.append(f"t = {self.timestamp / 1e9:.9f} s")
        head = f"{self.path}: " if self.path else ""
        tail = f" ({', '.join(where)})" if where else ""
        return f"{head}{self.reason}{tail}"


def fq_topic(name: str) -> str:
    """Fully-qualified form of a topic name as bags store it (``current`` -> ``/current``)."""
    return name if name.startswith("/") else "/" + name


# -- QoS profiles (rosbags representation, as metadata.yaml stores them) -----------------------

def _qos(reliability: QosReliability, durability: QosDurability, depth: int) -> Qos:
    return Qos(QosHistory.KEEP_LAST, depth, reliability, durability, _TIME_DEFAULT,
               _TIME_DEFAULT, QosLiveliness.AUTOMATIC, _TIME_DEFAULT, False)


def qos_sensor_data() -> Qos:
    """rclpy's qos_profile_sensor_data: best effort, volatile, keep last 5."""
    return _qos(QosReliability.BEST_EFFORT, QosDurability.VOLATILE, 5)


def qos_reliable(depth: int = 10, transient_local: bool = False) -> Qos:
    return _qos(QosReliability.RELIABLE,
                QosDurability.TRANSIENT_LOCAL if transient_local else QosDurability.VOLATILE,
                depth)


def qos_latched() -> Qos:
    """The node's output QoS: reliable, transient local, depth 1."""
    return qos_reliable(1, transient_local=True)


# -- message types and CDR ---------------------------------------------------------------------

_CLASSES: dict[str, type] = {}


def message_class(msgtype: str) -> type:
    """ROS message class for ``pkg/msg/Name`` (raises BagError if not installed)."""
    cls = _CLASSES.get(msgtype)
    if cls is None:
        parts = msgtype.split("/")
        if len(parts) != 3 or parts[1] != "msg" or not all(parts):
            raise BagError(f"{msgtype!r} is not a ROS 2 message type name (pkg/msg/Name)")
        try:
            cls = getattr(importlib.import_module(f"{parts[0]}.msg"), parts[2])
        except (ImportError, AttributeError):
            raise BagError(f"message type {msgtype} is not installed") from None
        _CLASSES[msgtype] = cls
    return cls


def serialize(msg: Any) -> bytes:
    from rclpy.serialization import serialize_message
    return serialize_message(msg)


def deserialize(data: bytes, msgtype: str) -> Any:
    from rclpy.serialization import deserialize_message
    return deserialize_message(data, message_class(msgtype))


# -- reading -----------------------------------------------------------------------------------

class BagMessage(NamedTuple):
    """One message of a bag: fully-qualified topic, type, bag timestamp [ns], CDR bytes and
    its 0-based offset in the bag's time-ordered message stream.

    A named tuple rather than a dataclass: a replay makes one per message, and a
    tuple costs a fifth of a frozen dataclass to create.
    """

    topic: str
    msgtype: str
    timestamp: int
    data: bytes
    offset: int

    def decode(self, path: str | None = None) -> Any:
        """The ROS message object (BagError naming topic and offset if the CDR is bad)."""
        try:
            return deserialize(self.data, self.msgtype)
        except BagError:
            raise
        except Exception as exc:  # rclpy raises RCLError / RuntimeError on bad CDR
            raise BagError(f"corrupt message: cannot deserialize {self.msgtype}: {exc}",
                           path=path, topic=self.topic, offset=self.offset,
                           timestamp=self.timestamp) from None


_READ_ERRORS = (Exception,)  # storage backends raise sqlite/apsw/zstd/lz4/struct/OS errors


class BagReader:
    """Streaming reader of one rosbag2 bag (directory or single .db3/.mcap file).

    ``expected`` maps topic names to the message type they must have; a topic
    present with another type is an error (a wrong-typed bag).  Use as a
    context manager; :meth:`messages` yields :class:`BagMessage` one by one in
    timestamp order, so memory stays constant whatever the bag's length.
    """

    def __init__(self, path: str | os.PathLike,
                 expected: Mapping[str, str] | None = None) -> None:
        self.path = Path(path)
        self.expected = {fq_topic(k): v for k, v in (expected or {}).items()}
        self._reader: Reader | None = None

    # context management
    def __enter__(self) -> "BagReader":
        self.open()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def open(self) -> None:
        p = self.path
        if not p.exists():
            raise BagError("no such bag", path=p)
        if p.is_dir() and not (p / "metadata.yaml").exists():
            raise BagError("not a rosbag2 bag: directory has no metadata.yaml", path=p)
        try:
            reader = Reader(p)
            reader.open()
        except Exception as exc:
            try:
                found = diagnose_storage(p)
            except Exception:
                found = None
            if found is not None:
                raise found from None
            raise BagError(f"cannot open bag: {_describe(exc)}", path=p) from None
        self._reader = reader
        try:
            self._check_types()
        except BaseException:
            self.close()
            raise

    def close(self) -> None:
        reader, self._reader = self._reader, None
        if reader is not None:
            with contextlib.suppress(Exception):
                reader.close()

    def _check_types(self) -> None:
        types = self.topics
        for topic, msgtype in self.expected.items():
            found = types.get(topic)
            if found is not None and found != msgtype:
                raise BagError(f"topic {topic} has type {found}, expected {msgtype}",
                               path=self.path)

    @property
    def reader(self) -> Reader:
        if self._reader is None:
            raise BagError("bag is not open", path=self.path)
        return self._reader

    @property
    def topics(self) -> dict[str, str]:
        """Fully-qualified topic name -> message type."""
        out = {}
        for conn in self.reader.connections:
            out[fq_topic(conn.topic)] = conn.msgtype
        return out

    @property
    def connections(self):
        return self.reader.connections

    def message_count(self, topics: Iterable[str] | None = None) -> int:
        """Messages the bag's index promises (all topics, or the given ones)."""
        wanted = None if topics is None else {fq_topic(t) for t in topics}
        return sum(c.msgcount for c in self.reader.connections
                   if wanted is None or fq_topic(c.topic) in wanted)

    @property
    def start_time(self) -> int | None:
        return self.reader.start_time if self.reader.message_count else None

    @property
    def end_time(self) -> int | None:
        return self.reader.end_time - 1 if self.reader.message_count else None

    def offered_qos(self, topic: str) -> list[Qos]:
        topic = fq_topic(topic)
        for conn in self.reader.connections:
            if fq_topic(conn.topic) == topic:
                return list(getattr(conn.ext, "offered_qos_profiles", []) or [])
        return []

    def messages(self, topics: Iterable[str] | None = None, *,
                 check_count: bool = True) -> Iterator[BagMessage]:
        """Yield messages of the given topics (default all) in timestamp order.

        A storage error, or fewer readable messages than the bag's index
        promises (a truncated file), raises BagError naming the topic and
        offset of the last message read.
        """
        wanted = None if topics is None else {fq_topic(t) for t in topics}
        conns = [c for c in self.reader.connections
                 if wanted is None or fq_topic(c.topic) in wanted]
        promised = sum(c.msgcount for c in conns)
        if not conns:
            return
        offset = -1
        last_topic = None
        last_time = None
        iterator = self.reader.messages(connections=conns)
        while True:
            try:
                item = next(iterator)
            except StopIteration:
                break
            except Exception as exc:
                where = ""
                try:
                    found = diagnose_storage(self.path)
                except Exception:
                    found = None
                if found is not None:
                    where = f"; {found.reason}"
                if last_topic is None:
                    reason = "corrupt or truncated bag: no message is readable"
                else:
                    reason = (f"corrupt or truncated bag: reading failed after message "
                              f"offset {offset} (the last good one, on {last_topic})")
                raise BagError(f"{reason}: {_describe(exc)}{where}", path=self.path,
                               topic=last_topic, offset=offset + 1 if last_topic else 0,
                               timestamp=last_time) from None
            conn, timestamp, data = item
            offset += 1
            last_topic = fq_topic(conn.topic)
            last_time = timestamp
            yield BagMessage(last_topic, conn.msgtype, timestamp, bytes(data), offset)
        if check_count and promised and offset + 1 < promised:
            text = (f"corrupt or truncated bag: the index promises {promised} messages but "
                    f"only {offset + 1} are readable")
            try:
                found = diagnose_storage(self.path)
            except Exception:
                found = None
            if found is not None and found.topic is not None:
                raise BagError(f"{text}; {found.reason}", path=self.path, topic=found.topic,
                               offset=found.offset, timestamp=found.timestamp)
            raise BagError(text, path=self.path, topic=last_topic, offset=offset + 1,
                           timestamp=last_time)

    def decoded(self, topics: Iterable[str] | None = None) -> Iterator[tuple[BagMessage, Any]]:
        """Like :meth:`messages`, with each message also deserialized."""
        for m in self.messages(topics):
            yield m, m.decode(str(self.path))


def _storage_files(path: Path) -> list[Path]:
    if path.is_file():
        return [path]
    try:
        from ruamel.yaml import YAML
        meta = YAML(typ="safe").load((path / "metadata.yaml").read_text())
        names = meta["rosbag2_bagfile_information"]["relative_file_paths"]
        return [path / Path(str(n)).name for n in names]
    except Exception:
        return sorted(p for p in path.iterdir() if p.suffix in (".mcap", ".db3"))


def diagnose_storage(path: str | os.PathLike) -> BagError | None:
    """Find where a bag's storage file is truncated or corrupt, when rosbags cannot open it.

    For mcap, scans the records in file order and reports the topic and offset
    of the last complete message and the byte offset where the damage starts;
    for sqlite3, compares the file size with the page count in its header.
    Returns None when no damage is found.
    """
    path = Path(path)
    for f in _storage_files(path):
        if not f.exists():
            return BagError(f"storage file {f.name} is missing", path=path)
        if f.suffix == ".mcap":
            err = _diagnose_mcap(f, path)
        elif f.suffix == ".db3":
            err = _diagnose_sqlite(f, path)
        else:
            err = None
        if err is not None:
            return err
    return None


def _diagnose_sqlite(f: Path, bag: Path) -> BagError | None:
    import struct
    with f.open("rb") as bio:
        head = bio.read(100)
    size = f.stat().st_size
    if len(head) < 100 or not head.startswith(b"SQLite format 3\x00"):
        return BagError(f"storage file {f.name} is not an SQLite database "
                        f"({size} bytes, no SQLite header)", path=bag, offset=0)
    (page_size,) = struct.unpack(">H", head[16:18])
    page_size = 65536 if page_size == 1 else page_size
    (pages,) = struct.unpack(">I", head[28:32])
    expected = page_size * pages
    if pages and size < expected:
        return BagError(f"storage file {f.name} is truncated at byte {size} of {expected} "
                        f"(page {size // page_size + 1} of {pages} missing); no message can "
                        "be located in it", path=bag)
    return None


def _diagnose_mcap(f: Path, bag: Path) -> BagError | None:
    import struct
    import zlib

    data = f.read_bytes() if f.stat().st_size < 2**28 else None
    if data is None:  # huge file: only check the footer magic
        return None
    magic = b"\x89MCAP0\r\n"
    if not data.startswith(magic):
        return BagError(f"storage file {f.name} is not an MCAP file (bad magic)", path=bag,
                        offset=0)
    channels: dict[int, str] = {}
    state = {"count": 0, "topic": None, "time": None}

    def scan(buf: bytes, pos: int, end: int, base: int) -> tuple[int, str | None]:
        while pos < end:
            if end - pos < 9:
                return pos, "record header cut off"
            op = buf[pos]
            (length,) = struct.unpack_from("<Q", buf, pos + 1)
            body = pos + 9
            if body + length > end:
                return pos, f"record (opcode 0x{op:02x}) of {length} bytes cut off"
            if op == 0x04:  # channel: id u16, schema u16, topic str
                cid, _, tlen = struct.unpack_from("<HHI", buf, body)
                channels[cid] = buf[body + 8:body + 8 + tlen].decode(errors="replace")
            elif op == 0x05:  # message: channel u16, seq u32, log_time u64
                cid, _, log_time = struct.unpack_from("<HIQ", buf, body)
                state["count"] += 1
                state["topic"] = channels.get(cid, f"<channel {cid}>")
                state["time"] = log_time
            elif op == 0x06:  # chunk
                _, _, usize, crc, clen = struct.unpack_from("<QQQII", buf, body)
                comp = buf[body + 32:body + 32 + clen].decode(errors="replace")
                (rlen,) = struct.unpack_from("<Q", buf, body + 32 + clen)
                rstart = body + 40 + clen
                raw = buf[rstart:rstart + rlen]
                try:
                    if comp == "zstd":
                        if sys.version_info >= (3, 14):
                            from compression import zstd
                        else:
                            from backports import zstd
                        raw = zstd.decompress(raw)
                    elif comp == "lz4":
                        from lz4.frame import decompress
                        raw = decompress(raw)
                    elif comp:
                        return pos, f"chunk with unknown compression {comp!r}"
                except Exception as exc:
                    return pos, f"chunk cannot be decompressed ({_describe(exc)})"
                if len(raw) != usize or (crc and zlib.crc32(raw) != crc):
                    return pos, "chunk content does not match its size or checksum"
                inner, why = scan(raw, 0, len(raw), base + rstart)
                if why:
                    return base + rstart + inner, "inside a chunk: " + why
            elif op == 0x02 and body + length == end - len(magic):
                return end, None  # footer: done
            pos = body + length
        return pos, None

    pos, why = scan(data, len(magic), len(data), 0)
    if why is None and data.endswith(magic):
        return None
    reason = why or "footer missing"
    text = (f"storage file {f.name} is truncated or corrupt at byte {pos} of {len(data)}: "
            f"{reason}")
    if not state["count"]:
        return BagError(text + "; no complete message before it", path=bag)
    return BagError(f"{text}; {state['count']} complete messages before it, the last at",
                    path=bag, topic=state["topic"], offset=state["count"] - 1,
                    timestamp=state["time"])


def _describe(exc: BaseException) -> str:
    text = " ".join(str(exc).split()) or type(exc).__name__
    return text if len(text) <= 300 else text[:297] + "..."


# -- writing -----------------------------------------------------------------------------------

_TYPESTORE = None


def _typestore():
    global _TYPESTORE
    if _TYPESTORE is None:
        _TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
    return _TYPESTORE


def _new_temp_dir(target: Path) -> Path:
    target.parent.mkdir(parents=True, exist_ok=True)
    return Path(tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".partial",
                                 dir=target.parent))


class BagWriter:
    """Atomic rosbag2 writer.

    The bag is written to ``<dir>/.<name>.XXXX.partial/<name>`` and renamed
    to ``path`` by :meth:`close`; :meth:`abort` (called by ``__exit__`` on any
    exception, KeyboardInterrupt included) removes it, so ``path`` either does
    not exist or is a complete bag.  ``path`` must not exist unless
    ``overwrite`` (then it is replaced only on success).
    ``compress`` enables zstd chunk compression (mcap only).
    """

    def __init__(self, path: str | os.PathLike, storage: str = "sqlite3", *,
                 compress: bool = False, overwrite: bool = False) -> None:
        if storage not in STORAGE_FORMATS:
            raise BagError(f"unknown storage {storage!r}: must be one of "
                           f"{', '.join(STORAGE_FORMATS)}", path=path)
        if compress and storage != "mcap":
            raise BagError("compression is only supported for mcap storage", path=path)
        self.path = Path(path)
        self.storage = storage
        self.compress = compress
        self.overwrite = overwrite
        if self.path.exists() and not overwrite:
            raise BagError("output exists already (remove it, choose another name or --force)",
                           path=self.path)
        if self.path.exists() and not _is_bag_directory(self.path):
            # --force replaces a bag, never a file or a directory of other things ("." too)
            raise BagError("output exists and is not a bag: not replaced", path=self.path)
        self._tmpdir: Path | None = None
        self._writer: Writer | None = None
        self._conns: dict[str, Any] = {}
        self.count = 0

    def __enter__(self) -> "BagWriter":
        self.open()
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abort()

    def open(self) -> None:
        self._tmpdir = _new_temp_dir(self.path)
        try:
            plugin = StoragePlugin.MCAP if self.storage == "mcap" else StoragePlugin.SQLITE3
            writer = Writer(self._tmpdir / self.path.name, version=_BAG_VERSION,
                            storage_plugin=plugin)
            if self.compress:
                writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
            writer.open()
            self._writer = writer
        except BaseException:
            self.abort()
            raise

    def add_topic(self, topic: str, msgtype: str, qos: Qos | Sequence[Qos] = ()) -> None:
        """Declare a topic with its type and the QoS profile(s) it is offered with."""
        if self._writer is None:
            raise BagError("bag is not open for writing", path=self.path)
        topic = fq_topic(topic)
        if topic in self._conns:
            raise BagError(f"topic {topic} added twice", path=self.path)
        profiles = [qos] if isinstance(qos, Qos) else list(qos)
        self._conns[topic] = self._writer.add_connection(
            topic, msgtype, typestore=_typestore(), serialization_format="cdr",
            offered_qos_profiles=profiles)

    def _connection(self, topic: str):
        conn = self._conns.get(topic)  # the fully-qualified name, as a replay writes it
        if conn is None:
            try:
                conn = self._conns[fq_topic(topic)]
            except KeyError:
                raise BagError(f"topic {fq_topic(topic)} was not added",
                               path=self.path) from None
        return conn

    def write(self, topic: str, timestamp: int, msg: Any) -> None:
        """Write a message object or its CDR bytes at ``timestamp`` [ns]."""
        if self._writer is None:
            raise BagError("bag is not open for writing", path=self.path)
        conn = self._connection(topic)
        data = msg if isinstance(msg, (bytes, bytearray, memoryview)) else serialize(msg)
        self._writer.write(conn, int(timestamp), data)
        self.count += 1

    def write_many(self, records: Iterable[tuple[str, int, bytes]]) -> None:
        """Write ``(topic, timestamp_ns, cdr_bytes)`` records in order.

        The bag is the one :meth:`write` would make record by record (the
        tests compare the files byte for byte); for the two storages of the
        rosbags versions in :data:`VERIFIED_ROSBAGS_VERSIONS` the records go to the
        storage in one call instead of several Python calls each, which is most of
        a replay's writing time.  That path writes into rosbags' private writer
        state, so any other version takes rosbags' public ``Writer.write``.
        """
        if self._writer is None:
            raise BagError("bag is not open for writing", path=self.path)
        rows = [(self._connection(topic).id, int(timestamp), data)
                for topic, timestamp, data in records]
        if not rows:
            return
        writer = self._writer
        storage = writer.storage
        verified = ROSBAGS_VERSION in VERIFIED_ROSBAGS_VERSIONS
        if verified and isinstance(storage, _McapStorage) and \
                writer.compression_mode != CompressionMode.MESSAGE:
            _mcap_write_many(storage, rows)
        elif verified and isinstance(storage, _Sqlite3Storage):
            storage.cursor.executemany(
                "INSERT INTO messages (topic_id, timestamp, data) VALUES(?, ?, ?)", rows)
        else:  # another rosbags version or storage: its public per-message path
            by_id = {conn.id: conn for conn in self._conns.values()}
            for cid, timestamp, data in rows:
                writer.write(by_id[cid], timestamp, data)
            self.count += len(rows)
            return
        for cid, count in Counter(cid for cid, _, _ in rows).items():
            writer.counts[cid] += count
        writer.min_timestamp = min(writer.min_timestamp, min(t for _, t, _ in rows))
        writer.max_timestamp = max(writer.max_timestamp, max(t for _, t, _ in rows))
        self.count += len(rows)

    def close(self) -> Path:
        """Finish the bag and move it into place; returns the final path."""
        writer, self._writer = self._writer, None
        tmpdir = self._tmpdir
        if writer is None or tmpdir is None:
            raise BagError("bag is not open for writing", path=self.path)
        try:
            writer.close()
            if self.path.exists():
                if not self.overwrite:
                    raise BagError("output appeared while writing; not overwriting",
                                   path=self.path)
                _remove(self.path)
            os.replace(tmpdir / self.path.name, self.path)
        except BaseException:
            self._writer = None
            self.abort()
            raise
        self._tmpdir = None
        shutil.rmtree(tmpdir, ignore_errors=True)
        return self.path

    def abort(self) -> None:
        """Discard everything written (idempotent)."""
        writer, self._writer = self._writer, None
        if writer is not None:
            with contextlib.suppress(Exception):
                writer.abort()
        tmpdir, self._tmpdir = self._tmpdir, None
        if tmpdir is not None:
            shutil.rmtree(tmpdir, ignore_errors=True)


_MCAP_MESSAGE = struct.Struct("<BQHIQQ")  # opcode, record length, channel, sequence, 2 times
_MCAP_CHUNK_LIMIT = 2**20  # rosbags closes a chunk once it holds more than this


def _mcap_write_many(storage: "_McapStorage", rows: list[tuple[int, int, bytes]]) -> None:
    """rosbags' ``McapWriter.write`` for many messages: same records, chunks and indexes."""
    pack = _MCAP_MESSAGE.pack
    chunk = storage.chunk
    position = chunk.bio.tell()
    pieces: list[bytes] = []
    first = 0  # first row of the open chunk
    for index, (cid, timestamp, data) in enumerate(rows):
        chunk.msgs[cid].append((timestamp, position))
        pieces.append(pack(0x05, 22 + len(data), cid, 0, timestamp, timestamp))
        pieces.append(data)
        position += 31 + len(data)
        if position > _MCAP_CHUNK_LIMIT:
            _mcap_fill_chunk(storage, chunk, pieces, rows[first:index + 1])
            storage.close_chunk()
            chunk = storage.chunk
            position = chunk.bio.tell()
            pieces = []
            first = index + 1
    if first < len(rows):
        _mcap_fill_chunk(storage, chunk, pieces, rows[first:])


def _mcap_fill_chunk(storage, chunk, pieces: list[bytes], rows) -> None:
    """Append the records of ``rows`` to ``chunk`` and the statistics their writes keep."""
    chunk.bio.write(b"".join(pieces))
    low = min(t for _, t, _ in rows)
    high = max(t for _, t, _ in rows)
    chunk.message_start_time = min(low, chunk.message_start_time)
    chunk.message_end_time = max(high, chunk.message_end_time)
    storage.message_start_time = min(low, storage.message_start_time)
    storage.message_end_time = max(high, storage.message_end_time)
    for cid, count in Counter(cid for cid, _, _ in rows).items():
        storage.channel_stats[cid] += count


def _is_bag_directory(path: Path) -> bool:
    return path.is_dir() and not path.is_symlink() and (path / "metadata.yaml").is_file()


def check_outputs(inputs: Sequence[str | os.PathLike],
                  outputs: Sequence[str | os.PathLike | None]) -> None:
    """Raise BagError before anything is written if an output is an input, lies inside
    one (``--csv IN_BAG/x.db3``) or holds one (``OUT_BAG`` a directory around ``IN_BAG``,
    which replacing it would delete), or if two outputs are the same path."""
    given = [Path(o) for o in outputs if o is not None]
    resolved = [o.resolve() for o in given]
    for output, path in zip(given, resolved):
        for source in inputs:
            source = Path(source).resolve()
            if path == source or source in path.parents:
                raise BagError(f"output would overwrite the input {source}", path=output)
            if path in source.parents:
                raise BagError(f"output holds the input {source}: not replaced", path=output)
    if len(set(resolved)) < len(resolved):
        raise BagError("two outputs are the same path", path=given[0])


def _remove(path: Path) -> None:
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path)
    else:
        path.unlink()


@contextlib.contextmanager
def atomic_path(target: str | os.PathLike, *, overwrite: bool = True) -> Iterator[Path]:
    """Yield a temporary file path next to ``target``; rename it to ``target`` on success,
    delete it on any exception (KeyboardInterrupt included)."""
    target = Path(target)
    if target.exists() and not overwrite:
        raise BagError("output exists already (remove it, choose another name or --force)",
                       path=target)
    if target.is_dir():
        raise BagError("output is a directory: not replaced", path=target)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.stem}.", suffix=f".partial{target.suffix}",
                               dir=target.parent)
    os.close(fd)
    tmp_path = Path(tmp)
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp_path, 0o666 & ~umask)  # mkstemp makes 0600; a plain open() would not
    try:
        yield tmp_path
        os.replace(tmp_path, target)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp_path.unlink()
        raise
