"""Read the channels of a mapping out of a ROS 2 recording, with rosbags (no ROS install).

rosbags alone reads the three forms a rig produces: a rosbag2 directory (``metadata.yaml`` and
sqlite3 ``.db3`` or ``.mcap`` storage) and a plain ``.mcap`` file (ROS 2 ``ros2msg`` or
``ros2idl`` schemas, CDR messages; what ``ros2 bag record -s mcap``, Foxglove and
``mcap-ros2-support`` write). Messages are deserialised once per message; each channel then
takes its number from the message (a dotted field; a JointState element by name, an array
element by index; an Imu's ``linear_acceleration`` or ``angular_velocity`` as three numbers).

Time of a sample: ``header.stamp`` [ns] (``stamp: header``) or the recording's log time [ns]
(``stamp: log``, for messages without a header such as Float64MultiArray).
"""

from __future__ import annotations

import operator
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from sea_multilink.errors import MappingError, MissingDependencyError, RecordingError
from sea_multilink.ros_import.mapping import Channel

__all__ = ["ROS_EXTRA", "StreamSamples", "describe_recording", "read_channels"]

#: How to install what this module needs.
ROS_EXTRA = "pip install 'sea-multilink[ros]'  (or: pip install rosbags)"

_NUMERIC = {
    "float64", "float32", "double", "float",
    "int8", "int16", "int32", "int64", "uint8", "uint16", "uint32", "uint64",
}  # fmt: skip
_VECTOR3 = "geometry_msgs/msg/Vector3"
_HEADER = "std_msgs/msg/Header"
_DEFAULT_FIELD = {
    "sensor_msgs/msg/JointState": {"q": "position", "theta": "position", "tau_m": "effort"},
    "sensor_msgs/msg/Imu": {"acc": "linear_acceleration", "gyro": "angular_velocity"},
}


@dataclass
class StreamSamples:
    """The samples of one stream: messages of a topic sharing a frame_id filter and stamp source.

    Attributes:
        topic, frame_id, stamp: the stream's key (see :attr:`Channel.stream`).
        msgtype: the topic's message type.
        stamps: sample times [ns], (n,) int64, in the recording's order (not sorted).
        values: per channel column, (n,) or (n, 3) for an accelerometer, SI at the link side;
            NaN where the message lacked the element (``missing``) or held a non-finite number.
        missing: per column, messages without the element (JointState name, array index).
        skipped: messages of the topic with another frame_id.
        other_frame_ids: those messages' frame_ids, with their counts (to name them when no
            message matched).
    """

    topic: str
    frame_id: str | None
    stamp: str
    msgtype: str
    stamps: np.ndarray
    values: dict[str, np.ndarray]
    missing: dict[str, int] = field(default_factory=dict)
    skipped: int = 0
    other_frame_ids: dict[str, int] = field(default_factory=dict)


class _StreamBuffer:
    """The samples of one stream while a recording is read: stamps [ns] and per column its
    values (NaN where the message lacked the element), in preallocated arrays."""

    def __init__(self, capacity: int) -> None:
        self.n = 0
        self.stamps = np.empty(max(capacity, 1), dtype=np.int64)
        self.values: dict[str, np.ndarray] = {}
        self.missing: dict[str, int] = {}
        self.skipped = 0
        self.other_frame_ids: dict[str, int] = {}

    def add(self, ch: Channel) -> None:
        width = (3,) if ch.kind in ("acc", "gyro") else ()
        self.values[ch.column] = np.full((self.stamps.size, *width), np.nan)
        self.missing[ch.column] = 0

    def skip(self, frame_id: str) -> None:
        self.skipped += 1
        self.other_frame_ids[frame_id] = self.other_frame_ids.get(frame_id, 0) + 1

    def row(self, stamp_ns: int) -> int:
        """A new sample at ``stamp_ns``: its row (the arrays double when full)."""
        if self.n == self.stamps.size:
            self.stamps = np.concatenate((self.stamps, np.empty_like(self.stamps)))
            for c, a in self.values.items():
                self.values[c] = np.concatenate((a, np.full_like(a, np.nan)))
        self.stamps[self.n] = stamp_ns
        self.n += 1
        return self.n - 1

    def put(self, column: str, row: int, value: Any) -> None:
        if value is None:
            self.missing[column] += 1
        else:
            self.values[column][row] = value


def _rosbags() -> Any:
    try:
        from rosbags.highlevel import AnyReader
        from rosbags.interfaces import Nodetype
        from rosbags.typesys import Stores, get_typestore
    except ImportError:
        raise MissingDependencyError(
            f"reading ROS 2 bags and MCAP files needs the optional package rosbags: {ROS_EXTRA}"
        ) from None
    return AnyReader, Nodetype, Stores, get_typestore


def _fields(fielddefs: dict[str, Any], msgtype: str, Nodetype: Any) -> dict[str, str]:
    """Every numeric field of a message type: dotted path -> 'scalar', 'sequence' or 'vector3'
    (the header's stamp is time, not a signal: left out)."""
    out: dict[str, str] = {}

    def walk(t: str, prefix: str, depth: int) -> None:
        if depth > 6 or t not in fielddefs:
            return
        for name, (node, detail) in fielddefs[t][1]:
            path = prefix + name
            if node == Nodetype.BASE and detail[0] in _NUMERIC:
                out[path] = "scalar"
            elif node in (Nodetype.SEQUENCE, Nodetype.ARRAY):
                inner_node, inner = detail[0]
                if inner_node == Nodetype.BASE and inner[0] in _NUMERIC:
                    out[path] = "sequence"
            elif node == Nodetype.NAME and detail != _HEADER:
                if detail == _VECTOR3:
                    out[path] = "vector3"
                walk(detail, path + ".", depth + 1)

    walk(msgtype, "", 0)
    return out


def _has(fielddefs: dict[str, Any], msgtype: str, name: str, type_: str) -> bool:
    return any(
        n == name and (d == type_ or (isinstance(d, tuple) and type_ in str(d)))
        for n, (_node, d) in fielddefs.get(msgtype, ((), ()))[1]
    )


def _extractor(
    ch: Channel, msgtype: str, fielddefs: dict[str, Any], Nodetype: Any, mapping_file: Any
) -> Callable[[Any], Any]:
    """A function message -> raw number(s) for ``ch`` (None when the message lacks the
    element); MappingError when the message type has no such field."""
    fields = _fields(fielddefs, msgtype, Nodetype)
    vector = ch.kind in ("acc", "gyro")
    want = "vector3" if vector else ("scalar", "sequence")
    usable = sorted(p for p, s in fields.items() if s in want)
    path = ch.field or _DEFAULT_FIELD.get(msgtype, {}).get(ch.kind)
    if path is None:
        scalars = sorted(p for p, s in fields.items() if s == "scalar")
        if not vector and "data" in fields:
            path = "data"
        elif not vector and len(scalars) == 1:
            path = scalars[0]
    what = "a 3-vector (x, y, z)" if vector else "a number or an array of numbers"
    if path is None or fields.get(path) not in want:
        given = f"value {path!r} is not {what} of {msgtype}" if path else "no field given and "
        if not path:
            given += f"{msgtype} has no default for {ch.kind}"
        raise MappingError(
            f"{given}; fields of topic '{ch.topic}' that can feed {ch.column}: {usable}",
            file=mapping_file,
            key=f"{ch.key}.field",
        )
    get = operator.attrgetter(path)
    if fields[path] == "vector3":
        return lambda msg: (lambda v: (v.x, v.y, v.z))(get(msg))
    if fields[path] == "scalar":
        return get
    if _has(fielddefs, msgtype, "name", "string"):  # JointState: elements by name
        name = ch.name

        def by_name(msg: Any) -> Any:
            names = msg.name
            try:
                return get(msg)[names.index(name)]
            except (ValueError, IndexError):
                return None

        return by_name
    element = ch.element

    def by_index(msg: Any) -> Any:
        seq = get(msg)
        return seq[element] if element is not None and element < len(seq) else None

    return by_index


def _open(p: Path) -> Any:
    AnyReader, _Nodetype, Stores, get_typestore = _rosbags()
    from rosbags.highlevel import AnyReaderError
    from rosbags.rosbag2 import ReaderError

    if not p.exists():
        raise RecordingError(f"{p}: recording not found")
    try:
        reader = AnyReader([p], default_typestore=get_typestore(Stores.LATEST))
        reader.open()
    except (AnyReaderError, ReaderError, OSError, ValueError, KeyError) as e:
        cut = _truncated_mcap(p)
        if cut is not None:
            raise RecordingError(
                f"{cut}: the MCAP file is truncated: it does not end with MCAP's end magic "
                "(a recorder that was killed, or a copy cut short), so its index is missing; "
                f"the mcap CLI rebuilds it: `mcap recover -o recovered.mcap {cut}`, then import "
                "recovered.mcap"
            ) from None
        raise RecordingError(
            f"{p}: cannot be read as a ROS 2 recording ({e}); give a rosbag2 directory "
            "(with metadata.yaml), a .mcap or a .db3 file, or a ROS 1 .bag file"
        ) from None
    return reader


_MCAP_MAGIC = b"\x89MCAP0\r\n"  # the MCAP format's first and last 8 bytes


def _truncated_mcap(p: Path) -> Path | None:
    """The MCAP file of ``p`` (the file, or one in a rosbag2 directory) that starts as an
    MCAP file does (the magic, then a Header record: opcode 0x01) but does not end with the
    magic, if any."""
    files = sorted(p.glob("*.mcap")) if p.is_dir() else [p]
    for f in files:
        try:
            with open(f, "rb") as fh:
                head = fh.read(9)
                fh.seek(0, 2)
                size = fh.tell()
                fh.seek(max(size - 8, 0))
                tail = fh.read(8)
        except OSError:
            continue
        if head == _MCAP_MAGIC + b"\x01" and (size < 17 or tail != _MCAP_MAGIC):
            return f
    return None


def describe_recording(path: str | Path) -> dict[str, Any]:
    """What a mapping can use in a recording, without reading its messages: per topic its type,
    message count, whether it has a header (``stamp: header`` and ``frame_id`` possible), its
    numeric fields (dotted path -> 'scalar', 'sequence' or 'vector3') and, for a JointState, the
    element names of its first message; and the recording's start and duration [ns]."""
    _AnyReader, Nodetype, _Stores, _get = _rosbags()
    p = Path(path)
    reader = _open(p)
    try:
        fielddefs = reader.typestore.fielddefs
        topics: dict[str, Any] = {}
        for c in sorted(reader.connections, key=lambda c: c.topic):
            t = topics.setdefault(
                c.topic,
                {
                    "type": c.msgtype,
                    "messages": 0,
                    "header": _has(fielddefs, c.msgtype, "header", _HEADER),
                    "fields": _fields(fielddefs, c.msgtype, Nodetype),
                },
            )
            t["messages"] += c.msgcount
            if "names" not in t and c.msgcount and _has(fielddefs, c.msgtype, "name", "string"):
                # JointState: its elements are chosen by name; show those of the first message
                for conn, _time, data in reader.messages(connections=[c]):
                    t["names"] = list(reader.deserialize(data, conn.msgtype).name)
                    break
        return {
            "path": str(p),
            "start_ns": int(reader.start_time) if topics else 0,
            "duration_ns": int(reader.duration) if topics else 0,
            "topics": topics,
        }
    finally:
        reader.close()


def read_channels(
    path: str | Path,
    channels: list[Channel],
    *,
    mapping_file: str | Path | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> tuple[dict[tuple[str, str | None, str], StreamSamples], dict[str, Any]]:
    """Read every channel's samples from the recording at ``path``.

    Returns the streams (by :attr:`Channel.stream`) and a description of the recording (its
    form, topics with types and message counts).

    Raises:
        MissingDependencyError: rosbags is not installed.
        RecordingError: the file cannot be opened as a rosbag2 bag or MCAP file, a mapped topic
            is not in it, a message cannot be deserialised.
        MappingError: a field, ``stamp: header`` or ``frame_id`` that the topic's type lacks.
    """
    _AnyReader, Nodetype, _Stores, _get = _rosbags()
    from rosbags.highlevel import AnyReaderError
    from rosbags.rosbag2 import ReaderError

    p = Path(path)
    form = "rosbag2 directory" if p.is_dir() else f"{p.suffix or 'extensionless'} file"
    reader = _open(p)
    try:
        return _read(reader, p, form, channels, mapping_file, Nodetype, progress)
    except (AnyReaderError, ReaderError) as e:
        raise RecordingError(f"{p}: {e}") from None
    finally:
        reader.close()


def _read(
    reader: Any,
    p: Path,
    form: str,
    channels: list[Channel],
    mapping_file: Any,
    Nodetype: Any,
    progress: Callable[[int, int], None] | None,
) -> tuple[dict[tuple[str, str | None, str], StreamSamples], dict[str, Any]]:
    conns: dict[str, list[Any]] = {}
    for c in reader.connections:
        conns.setdefault(c.topic, []).append(c)
    info: dict[str, Any] = {
        "path": str(p),
        "form": form,
        "topics": {t: {"type": cs[0].msgtype, "messages": sum(c.msgcount for c in cs)}
                   for t, cs in sorted(conns.items())},
    }  # fmt: skip
    fielddefs = reader.typestore.fielddefs
    by_topic: dict[str, list[tuple[Channel, Callable[[Any], Any]]]] = {}
    for ch in channels:
        if ch.topic not in conns:
            listing = ", ".join(f"{t} ({v['type']})" for t, v in info["topics"].items())
            raise RecordingError(
                f"{p}: no topic '{ch.topic}' (mapping key '{ch.key}.topic' in "
                f"{mapping_file}); topics in the recording: {listing or 'none'}"
            )
        types = {c.msgtype for c in conns[ch.topic]}
        if len(types) > 1:
            raise RecordingError(f"{p}: topic '{ch.topic}' has several types {sorted(types)}")
        msgtype = types.pop()
        has_header = _has(fielddefs, msgtype, "header", _HEADER)
        if not has_header and (ch.stamp == "header" or ch.frame_id is not None):
            what = "stamp: header" if ch.stamp == "header" else "frame_id"
            raise MappingError(
                f"topic '{ch.topic}' is {msgtype}, which has no header, so {what} cannot be "
                "used; set stamp: log (the time the recording received each message)"
                + (" and remove frame_id" if ch.frame_id is not None else ""),
                file=mapping_file,
                key=f"{ch.key}.{'stamp' if ch.stamp == 'header' else 'frame_id'}",
            )
        get = _extractor(ch, msgtype, fielddefs, Nodetype, mapping_file)
        by_topic.setdefault(ch.topic, []).append((ch, get))

    # Per stream its stamps and per column its values, in float64 arrays sized by the topic's
    # message count (grown if a recording holds more): an hour-long bag is millions of
    # messages, which Python lists of floats and tuples would hold at ~4-18x the memory.
    cap = {ch.stream: sum(c.msgcount for c in conns[ch.topic]) for ch in channels}
    bufs: dict[Any, _StreamBuffer] = {}
    for ch in channels:
        bufs.setdefault(ch.stream, _StreamBuffer(cap[ch.stream])).add(ch)
    wanted = [c for t in by_topic for c in conns[t]]
    total = sum(c.msgcount for c in wanted)
    for done, (conn, log_time, data) in enumerate(reader.messages(connections=wanted)):
        try:
            msg = reader.deserialize(data, conn.msgtype)
        except Exception as e:  # rosbags raises several types for a corrupt message
            raise RecordingError(
                f"{p}: message {done} on '{conn.topic}' ({conn.msgtype}) cannot be "
                f"deserialised: {e}"
            ) from None
        header: Any = getattr(msg, "header", None)
        rows: dict[Any, int] = {}
        for ch, get in by_topic[conn.topic]:
            key = ch.stream
            buf = bufs[key]
            if ch.frame_id is not None and header.frame_id != ch.frame_id:
                if key not in rows:
                    buf.skip(header.frame_id)
                    rows[key] = -1
                continue
            if key not in rows:
                rows[key] = buf.row(
                    header.stamp.sec * 1_000_000_000 + header.stamp.nanosec
                    if ch.stamp == "header"
                    else int(log_time)
                )
            buf.put(ch.column, rows[key], get(msg))
        if progress is not None and done % 4096 == 0:
            progress(done, total)
    if progress is not None:
        progress(total, total)

    streams: dict[tuple[str, str | None, str], StreamSamples] = {}
    for ch in channels:
        key = ch.stream
        buf = bufs[key]
        if key not in streams:
            streams[key] = StreamSamples(
                topic=ch.topic,
                frame_id=ch.frame_id,
                stamp=ch.stamp,
                msgtype=info["topics"][ch.topic]["type"],
                stamps=buf.stamps[: buf.n].copy(),
                values={},
                skipped=buf.skipped,
                other_frame_ids=buf.other_frame_ids,
            )
        s = streams[key]
        arr = buf.values.pop(ch.column)[: buf.n]
        arr *= ch.factor
        arr += ch.offset
        s.values[ch.column] = arr
        s.missing[ch.column] = buf.missing[ch.column]
    return streams, info
