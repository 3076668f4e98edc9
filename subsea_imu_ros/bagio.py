"""Bag I/O adapter: rosbag2 (mcap, sqlite3) and ROS 1 bags <-> the core's sample types.

Reading goes through ``rosbags.highlevel.AnyReader``; writing through ``rosbags.rosbag2.Writer``
(format version 9, mcap or sqlite3) and ``rosbags.rosbag1.Writer``.  Message types are those of
ROS 2 Jazzy (``get_typestore(Stores.ROS2_JAZZY)``); ROS 1 bags are written with the Noetic
definitions (so ROS 1 tools accept them) and read with the definitions they embed.

Speed: the fixed-layout messages this package handles (``sensor_msgs/msg/Imu``,
``sensor_msgs/msg/Temperature``, ``nav_msgs/msg/Odometry``) are decoded and encoded block-wise with
numpy structured views of the serialised bytes (CDR or ROS 1), not message by message.  The layout
is derived from each message's own string lengths and checked against its byte length, and the
tests compare every decoded value with rosbags' own deserialiser.

Conventions (see ``msg_conventions/``):

* ``t_ns`` is ``header.stamp`` in integer ns (never the bag's receive time);
* an all-zero covariance block means "unknown" and becomes ``None``; ``None`` is written as zeros;
* ``orientation_covariance[0] == -1`` on every sample means "no orientation": ``orientation_xyzw``
  and ``orientation_cov`` become ``None``; ``None`` is written as (0, 0, 0, 1) with the -1 marker;
* topics are stored with a leading ``/``; topic arguments accept either form.

Every failure (missing path, not a bag, corrupt or truncated file, unknown type, missing topic) is
raised as :class:`~subsea_imu_ros.core.errors.BagError` or
:class:`~subsea_imu_ros.core.errors.TopicError` with a one-line reason.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import numpy as np
from rosbags.highlevel import AnyReader
from rosbags.rosbag1 import Writer as Writer1
from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin
from rosbags.rosbag2 import Writer as Writer2
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from .core.errors import BagError, DataError, SubseaImuError, TopicError
from .core.frames import NS_PER_S
from .core.types import ImuSamples, TemperatureSamples

__all__ = [
    "IMU_TYPE",
    "TEMPERATURE_TYPE",
    "ODOMETRY_TYPE",
    "STORAGES",
    "RawMessage",
    "TopicInfo",
    "Odometry",
    "ImuBagReader",
    "BagWriter",
    "read_imu",
    "read_temperature",
    "read_odometry",
    "write_imu_bag",
    "bag_topics",
    "BagSummary",
    "describe",
    "normalize_topic",
    "jazzy_typestore",
]

IMU_TYPE = "sensor_msgs/msg/Imu"
TEMPERATURE_TYPE = "sensor_msgs/msg/Temperature"
ODOMETRY_TYPE = "nav_msgs/msg/Odometry"
STORAGES = ("mcap", "sqlite3", "ros1")

# number of float64 after the header (and strings) of each fixed-layout type, and its strings
_N_F8 = {IMU_TYPE: 37, TEMPERATURE_TYPE: 2, ODOMETRY_TYPE: 85}
_N_STR = {IMU_TYPE: 1, TEMPERATURE_TYPE: 1, ODOMETRY_TYPE: 2}

_JAZZY = get_typestore(Stores.ROS2_JAZZY)
_NOETIC = get_typestore(Stores.ROS1_NOETIC)


def jazzy_typestore():
    """The rosbags type store every CDR message of this package is defined by (ROS 2 Jazzy)."""
    return _JAZZY


def normalize_topic(topic: str) -> str:
    """``"imu/data"`` or ``"/imu/data"`` -> ``"/imu/data"`` (the form stored in bags)."""
    topic = str(topic).strip()
    if not topic.strip("/"):
        raise TopicError(f"invalid topic name {topic!r}")
    return "/" + topic.lstrip("/")


class RawMessage(NamedTuple):
    """One recorded message: topic (with leading '/'), type, bag log time (ns), CDR bytes.

    ``cdr`` is little- or big-endian CDR with its 4-byte encapsulation header, ready to publish
    with a raw rclpy publisher -- also for ROS 1 bags, whose messages are converted.
    """

    topic: str
    msgtype: str
    log_time_ns: int
    cdr: bytes


class TopicInfo(NamedTuple):
    """A topic of a bag: its type and message count."""

    topic: str
    msgtype: str
    count: int


class Odometry(NamedTuple):
    """``nav_msgs/msg/Odometry`` samples as arrays (see :func:`read_odometry`).

    t_ns (n,) int64 header stamps; p_n (n, 3) m, position in ``frame_id``; q_nb (n, 4) (x, y, z, w)
    body (``child_frame_id``) -> ``frame_id``; v_b (n, 3) m/s and omega_b (n, 3) rad/s, twist in
    the child (body) frame as REP-105 defines it; pose_cov, twist_cov (n, 6, 6) or None if all zero.
    """

    t_ns: np.ndarray
    p_n: np.ndarray
    q_nb: np.ndarray
    v_b: np.ndarray
    omega_b: np.ndarray
    pose_cov: np.ndarray | None
    twist_cov: np.ndarray | None
    frame_id: str
    child_frame_id: str


# ------------------------------------------------------------------------------------------------
# Fixed-layout (de)serialisation with numpy
# ------------------------------------------------------------------------------------------------
def _align(pos: int, n: int) -> int:
    return (pos + n - 1) // n * n


def _layout(wire: str, str_nbytes: Sequence[int], n_f8: int, endian: str = "<") -> np.dtype:
    """Structured dtype of one message: header stamp, strings, then ``n_f8`` float64.

    ``wire`` is ``"cdr"`` (4-byte encapsulation, XCDR1 alignment relative to the payload start,
    strings with a NUL counted in their length) or ``"ros1"`` (seq, packed, no NUL).
    ``str_nbytes`` are the encoded string lengths as stored in the length fields.
    """
    names, formats, offsets = [], [], []

    def add(name, fmt, off):
        names.append(name)
        formats.append(fmt)
        offsets.append(off)

    if wire == "cdr":
        base = 4
        add("enc", "V4", 0)
        add("sec", endian + "i4", base + 0)
        add("nsec", endian + "u4", base + 4)
        pos = 8
        for k, nb in enumerate(str_nbytes):
            pos = _align(pos, 4)
            add(f"len{k}", endian + "u4", base + pos)
            add(f"str{k}", f"S{max(nb, 1)}", base + pos + 4)
            pos += 4 + nb
        pos = _align(pos, 8)
    else:
        base = 0
        add("seq", "<u4", 0)
        add("sec", "<u4", 4)
        add("nsec", "<u4", 8)
        pos = 12
        for k, nb in enumerate(str_nbytes):
            add(f"len{k}", "<u4", pos)
            add(f"str{k}", f"S{max(nb, 1)}", pos + 4)
            pos += 4 + nb
    add("f8", (endian + "f8", (n_f8,)), base + pos)
    return np.dtype({"names": names, "formats": formats, "offsets": offsets,
                     "itemsize": base + pos + 8 * n_f8})


class _Decoded(NamedTuple):
    t_ns: np.ndarray  # (n,) int64
    strings: list[np.ndarray]  # n_str arrays of bytes (dtype S)
    f8: np.ndarray  # (n, n_f8) float64


def _string_lengths(raw: bytes, wire: str, n_str: int) -> tuple[list[int], str]:
    """Parse the string length fields of one message (to derive its layout)."""
    if wire == "cdr":
        if len(raw) < 8 or raw[0] != 0 or raw[1] not in (0, 1):
            raise BagError("invalid CDR encapsulation header")
        endian = "<" if raw[1] == 1 else ">"
        base, pos = 4, 8
    else:
        endian, base, pos = "<", 0, 12
    lens = []
    for _ in range(n_str):
        if wire == "cdr":
            pos = _align(pos, 4)
        if base + pos + 4 > len(raw):
            raise BagError(f"truncated message ({len(raw)} bytes)")
        nb = int.from_bytes(raw[base + pos:base + pos + 4], "little" if endian == "<" else "big")
        if base + pos + 4 + nb > len(raw):
            raise BagError(f"string length {nb} exceeds the {len(raw)}-byte message")
        lens.append(nb)
        pos += 4 + nb
    return lens, endian


def _decode_group(raws: list[bytes], wire: str, msgtype: str) -> _Decoded:
    """Decode messages of equal byte length (one numpy view when their layouts agree)."""
    n_str, n_f8 = _N_STR[msgtype], _N_F8[msgtype]
    lens, endian = _string_lengths(raws[0], wire, n_str)
    dt = _layout(wire, lens, n_f8, endian)
    if dt.itemsize != len(raws[0]):
        raise BagError(
            f"a {len(raws[0])}-byte message does not have the {msgtype} layout "
            f"({dt.itemsize} bytes expected): corrupt data or a different message definition"
        )
    arr = np.frombuffer(b"".join(raws), dtype=dt)
    uniform = all(bool(np.all(arr[f"len{k}"] == lens[k])) for k in range(n_str))
    if wire == "cdr":
        uniform = uniform and bool(np.all(arr["enc"] == arr["enc"][0]))
    if not uniform:  # same size, different string split or endianness: one at a time
        parts = [_decode_group([r], wire, msgtype) for r in raws]
        return _Decoded(
            np.concatenate([p.t_ns for p in parts]),
            [np.concatenate([p.strings[k] for p in parts]).astype(object) for k in range(n_str)],
            np.concatenate([p.f8 for p in parts]),
        )
    t_ns = arr["sec"].astype(np.int64) * NS_PER_S + arr["nsec"].astype(np.int64)
    strings = []
    for k in range(n_str):
        s = arr[f"str{k}"]  # numpy strips trailing NULs (CDR terminator)
        strings.append(s if lens[k] else np.full(len(arr), b"", dtype=object))
    return _Decoded(t_ns, strings, np.array(arr["f8"], dtype=np.float64))


def _decode(raws: list[bytes], wire: str, msgtype: str) -> _Decoded:
    """Decode a list of serialised messages of one fixed-layout type, vectorised per size group."""
    n = len(raws)
    if n == 0:
        return _Decoded(np.zeros(0, np.int64), [np.zeros(0, "S1")] * _N_STR[msgtype],
                        np.zeros((0, _N_F8[msgtype])))
    sizes = np.fromiter(map(len, raws), dtype=np.int64, count=n)
    if np.all(sizes == sizes[0]):
        return _decode_group(raws, wire, msgtype)
    t_ns = np.empty(n, np.int64)
    f8 = np.empty((n, _N_F8[msgtype]))
    strings = [np.empty(n, dtype=object) for _ in range(_N_STR[msgtype])]
    for size in np.unique(sizes):
        idx = np.flatnonzero(sizes == size)
        part = _decode_group([raws[i] for i in idx], wire, msgtype)
        t_ns[idx] = part.t_ns
        f8[idx] = part.f8
        for k in range(len(strings)):
            strings[k][idx] = part.strings[k]
    return _Decoded(t_ns, strings, f8)


def _encode(t_ns: np.ndarray, strings: Sequence[str], f8: np.ndarray, wire: str) -> list[bytes]:
    """Serialise n messages (one frame/strings for all) to CDR (little-endian) or ROS 1 bytes."""
    t_ns = np.asarray(t_ns, dtype=np.int64)
    n = t_ns.shape[0]
    sec, nsec = np.divmod(t_ns, NS_PER_S)
    if wire == "ros1" and n and sec.min() < 0:
        raise DataError("ROS 1 time stamps cannot be negative")
    if n and (sec.min() < -(2**31) or sec.max() >= 2**31):
        raise DataError("time stamps outside the 32-bit seconds range of builtin_interfaces/Time")
    enc = [s.encode("utf-8") + (b"\0" if wire == "cdr" else b"") for s in strings]
    dt = _layout(wire, [len(e) for e in enc], f8.shape[1])
    arr = np.zeros(n, dtype=dt)
    if wire == "cdr":
        arr["enc"] = np.frombuffer(b"\x00\x01\x00\x00", dtype="V4")[0]
    else:
        arr["seq"] = np.arange(n, dtype=np.uint32)
    arr["sec"] = sec
    arr["nsec"] = nsec
    for k, e in enumerate(enc):
        arr[f"len{k}"] = len(e)
        arr[f"str{k}"] = e
    arr["f8"] = f8
    buf = arr.tobytes()
    size = dt.itemsize
    return [buf[i:i + size] for i in range(0, n * size, size)]


def _cov_or_none(flat: np.ndarray, dim: int) -> np.ndarray | None:
    n = flat.shape[0]
    if not np.any(flat):
        return None
    return np.ascontiguousarray(flat).reshape(n, dim, dim)


def _imu_from_f8(t_ns: np.ndarray, f8: np.ndarray, frame_id: str) -> ImuSamples:
    """ImuSamples from the 37 float64 of sensor_msgs/Imu (orientation, cov, omega, cov, f, cov)."""
    ocov = f8[:, 4:13]
    if len(f8) == 0 or np.all(ocov[:, 0] == -1.0):
        orientation = orientation_cov = None
    else:
        orientation = np.ascontiguousarray(f8[:, 0:4])
        orientation_cov = _cov_or_none(ocov, 3)
    return ImuSamples(
        np.ascontiguousarray(t_ns),
        np.ascontiguousarray(f8[:, 13:16]),
        np.ascontiguousarray(f8[:, 25:28]),
        omega_cov=_cov_or_none(f8[:, 16:25], 3),
        f_cov=_cov_or_none(f8[:, 28:37], 3),
        orientation_xyzw=orientation,
        orientation_cov=orientation_cov,
        frame_id=frame_id,
    )


def _imu_to_f8(imu: ImuSamples) -> np.ndarray:
    n = len(imu)
    f8 = np.zeros((n, 37))
    if imu.orientation_xyzw is None:
        f8[:, 3] = 1.0
        f8[:, 4] = -1.0
    else:
        f8[:, 0:4] = imu.orientation_xyzw
        if imu.orientation_cov is not None:
            f8[:, 4:13] = imu.orientation_cov.reshape(n, 9)
    f8[:, 13:16] = imu.omega_b
    if imu.omega_cov is not None:
        f8[:, 16:25] = imu.omega_cov.reshape(n, 9)
    f8[:, 25:28] = imu.f_b
    if imu.f_cov is not None:
        f8[:, 28:37] = imu.f_cov.reshape(n, 9)
    return f8


def _frame_runs(frames: np.ndarray) -> list[tuple[int, int, str]]:
    """(start, stop, frame_id) runs of equal frame ids."""
    n = len(frames)
    if n == 0:
        return []
    change = np.flatnonzero(frames[1:] != frames[:-1]) + 1
    bounds = [0, *change.tolist(), n]
    return [(a, b, _text(frames[a])) for a, b in zip(bounds[:-1], bounds[1:], strict=True)]


def _text(b) -> str:
    return b.decode("utf-8", "replace") if isinstance(b, (bytes, np.bytes_)) else str(b)


# ------------------------------------------------------------------------------------------------
# Opening bags with one-line errors
# ------------------------------------------------------------------------------------------------
def _why(err: BaseException) -> str:
    text = " ".join(str(err).split()) or type(err).__name__
    return text if len(text) < 200 else text[:197] + "..."


def _storage_of(path: Path) -> str:
    if path.is_file() and path.suffix == ".bag":
        return "ros1"
    if path.is_file():
        return {".mcap": "mcap", ".db3": "sqlite3"}.get(path.suffix, "unknown")
    meta = path / "metadata.yaml"
    try:
        for line in meta.read_text(errors="replace").splitlines():
            if line.strip().startswith("storage_identifier:"):
                return line.split(":", 1)[1].strip() or "unknown"
    except OSError:
        pass
    return "unknown"


def _check_path(path) -> Path:
    p = Path(path)
    if not p.exists():
        raise BagError(f"bag not found: {p}")
    if p.is_dir():
        if not (p / "metadata.yaml").is_file():
            files = sorted(x.name for x in p.iterdir())
            what = "it is empty" if not files else "it has no metadata.yaml"
            raise BagError(f"{p} is not a rosbag2 directory ({what})")
    elif p.suffix not in (".bag", ".mcap", ".db3"):
        raise BagError(f"{p} is not a bag (expected a rosbag2 directory, a .mcap/.db3 file or a ROS 1 .bag)")
    return p


class _Bag:
    """An open AnyReader with wrapped errors."""

    def __init__(self, path):
        self.path = _check_path(path)
        self.storage = _storage_of(self.path)
        try:
            self.reader = AnyReader([self.path], default_typestore=_JAZZY)
            self.reader.open()
        except SubseaImuError:
            raise
        except Exception as err:  # rosbags, sqlite3, yaml, OS and struct errors alike
            raise BagError(f"cannot open bag {self.path}: {_why(err)}") from err
        self.is_ros1 = not self.reader.is2
        self._cdr_store = None
        self.topics: dict[str, TopicInfo] = {}
        for c in self.reader.connections:
            prev = self.topics.get(c.topic)
            if prev is not None and prev.msgtype != c.msgtype:
                raise BagError(f"topic {c.topic} has two types ({prev.msgtype}, {c.msgtype}) in {self.path}")
            count = c.msgcount + (prev.count if prev else 0)
            self.topics[c.topic] = TopicInfo(c.topic, c.msgtype, count)
            if not self.is_ros1 and getattr(c.ext, "serialization_format", "cdr") != "cdr":
                raise BagError(f"topic {c.topic} is serialised as {c.ext.serialization_format!r}, not CDR")

    def close(self) -> None:
        try:
            self.reader.close()
        except Exception:  # closing a reader that failed half-way: nothing left to save
            pass

    def connections(self, topics: Iterable[str]):
        wanted = set(topics)
        return [c for c in self.reader.connections if c.topic in wanted]

    def check_definition(self, topic: str, msgtype: str) -> None:
        """Refuse a topic whose recorded definition differs from the one the decoder assumes."""
        for c in self.connections([topic]):
            if self.is_ros1:
                expected = _NOETIC.generate_msgdef(msgtype)[1]
                if c.digest and c.digest != expected:
                    raise BagError(f"topic {topic}: {msgtype} definition in the bag differs from ROS 1 Noetic's (md5 {c.digest})")
            elif c.digest and c.digest.startswith("RIHS01_") and c.digest != _JAZZY.hash_rihs01(msgtype):
                raise BagError(f"topic {topic}: {msgtype} definition in the bag differs from ROS 2 Jazzy's")

    def messages(self, topics: Iterable[str] | None = None):
        """(connection, log_time_ns, raw bytes), with read errors wrapped."""
        conns = self.reader.connections if topics is None else self.connections(topics)
        if not conns:
            return
        expected = sum(c.msgcount for c in conns)
        seen = 0
        try:
            for conn, t, raw in self.reader.messages(connections=conns):
                seen += 1
                yield conn, t, raw
        except SubseaImuError:
            raise
        except Exception as err:
            raise BagError(
                f"cannot read bag {self.path} after {seen} of {expected} messages (corrupt or truncated?): "
                f"{_why(err)}"
            ) from err
        if seen != expected:  # a damaged chunk the storage reader skipped without complaint
            raise BagError(
                f"bag {self.path} is damaged: read {seen} of the {expected} messages its index announces"
            )

    def to_cdr(self, raw: bytes, msgtype: str) -> bytes:
        """ROS 1 bytes -> CDR with Jazzy definitions (types Jazzy lacks come from the bag)."""
        store = self._cdr_store
        if store is None:
            store = get_typestore(Stores.ROS2_JAZZY)
            extra = {}
            for c in self.reader.connections:
                if c.msgtype not in store.fielddefs and c.msgdef.data:
                    try:
                        types = get_types_from_msg(c.msgdef.data, c.msgtype)
                    except Exception as err:
                        raise BagError(f"unknown message type {c.msgtype} on {c.topic}: {_why(err)}") from err
                    extra.update({k: v for k, v in types.items() if k not in store.fielddefs})
            if extra:
                store.register(extra)
            self._cdr_store = store
        if msgtype not in store.fielddefs:
            raise BagError(f"unknown message type {msgtype}")
        try:
            return bytes(store.ros1_to_cdr(raw, msgtype))
        except Exception as err:
            raise BagError(f"cannot convert a {msgtype} message to CDR: {_why(err)}") from err


def _select(bag: _Bag, topic: str | None, msgtype: str, what: str) -> str:
    """The topic to read: the given one (checked) or the only one of ``msgtype``."""
    candidates = sorted(t for t, info in bag.topics.items() if info.msgtype == msgtype)
    if topic is not None:
        name = normalize_topic(topic)
        info = bag.topics.get(name)
        if info is None:
            have = ", ".join(candidates) if candidates else "none"
            raise TopicError(f"topic {name} not in {bag.path} ({msgtype} topics: {have})")
        if info.msgtype != msgtype:
            raise TopicError(f"topic {name} in {bag.path} is {info.msgtype}, not {msgtype}")
        return name
    if len(candidates) == 1:
        return candidates[0]
    if not candidates:
        types = ", ".join(sorted(f"{t} ({i.msgtype})" for t, i in bag.topics.items())) or "no topics at all"
        raise TopicError(f"no {msgtype} topic in {bag.path}; it has {types}")
    raise TopicError(
        f"{bag.path} has {len(candidates)} {msgtype} topics ({', '.join(candidates)}); "
        f"choose one with the {what} option"
    )


class BagSummary(NamedTuple):
    """Bag-level metadata: storage ("mcap" | "sqlite3" | "ros1"), total message count, log-time
    range of all messages (ns; 0 for an empty bag) and the topics."""

    path: Path
    storage: str
    message_count: int
    start_ns: int
    end_ns: int
    topics: dict[str, TopicInfo]


def describe(path) -> BagSummary:
    """Metadata of a bag without reading its messages."""
    bag = _Bag(path)
    try:
        r = bag.reader
        n = int(r.message_count)
        start, end = (int(r.start_time), int(r.end_time) - 1) if n else (0, 0)
        return BagSummary(bag.path, bag.storage, n, start, end, dict(bag.topics))
    finally:
        bag.close()


def bag_topics(path) -> dict[str, TopicInfo]:
    """All topics of a bag: ``{"/topic": TopicInfo(topic, msgtype, count)}``."""
    bag = _Bag(path)
    try:
        return dict(bag.topics)
    finally:
        bag.close()


# ------------------------------------------------------------------------------------------------
# Reading
# ------------------------------------------------------------------------------------------------
class ImuBagReader:
    """Streams ``sensor_msgs/msg/Imu`` (and Temperature) of one bag into core sample types.

    ``ImuBagReader(path, topic=None)``: ``path`` is a rosbag2 directory (mcap or sqlite3), a
    single ``.mcap``/``.db3`` file, or a ROS 1 ``.bag``.  ``topic`` None selects the only Imu topic
    (a :class:`TopicError` lists them when there are several or none).  Use as a context manager.

    Attributes: ``path``, ``storage`` ("mcap" | "sqlite3" | "ros1"), ``topic``, ``imu_topics``,
    ``temperature_topic`` (the only Temperature topic, or the one in the Imu topic's namespace, or
    None), ``topics`` (all topics: TopicInfo), ``message_count`` (Imu messages on ``topic``),
    ``start_ns`` / ``end_ns`` (bag log-time range of all messages, ns).
    """

    def __init__(self, path, topic: str | None = None, *, temperature_topic: str | None = None):
        self._bag = _Bag(path)
        try:
            self.path = self._bag.path
            self.storage = self._bag.storage
            self.topics = dict(self._bag.topics)
            self.imu_topics = sorted(t for t, i in self.topics.items() if i.msgtype == IMU_TYPE)
            self.topic = _select(self._bag, topic, IMU_TYPE, "topic")
            self._bag.check_definition(self.topic, IMU_TYPE)
            self.message_count = self.topics[self.topic].count
            if temperature_topic is not None:
                self.temperature_topic = _select(self._bag, temperature_topic, TEMPERATURE_TYPE, "temperature topic")
            else:
                self.temperature_topic = self._guess_temperature_topic()
            if self.temperature_topic is not None:
                self._bag.check_definition(self.temperature_topic, TEMPERATURE_TYPE)
            r = self._bag.reader
            self.start_ns = int(r.start_time) if r.message_count else 0
            self.end_ns = int(r.end_time) - 1 if r.message_count else 0
        except BaseException:
            self._bag.close()
            raise

    def _guess_temperature_topic(self) -> str | None:
        temps = sorted(t for t, i in self.topics.items() if i.msgtype == TEMPERATURE_TYPE)
        if len(temps) == 1:
            return temps[0]
        ns = self.topic.rsplit("/", 1)[0]
        same_ns = [t for t in temps if t.rsplit("/", 1)[0] == ns]
        return same_ns[0] if len(same_ns) == 1 else None

    # -- context manager ---------------------------------------------------------------------------
    def __enter__(self) -> ImuBagReader:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        self._bag.close()

    @property
    def duration_ns(self) -> int:
        return self.end_ns - self.start_ns

    # -- Imu ------------------------------------------------------------------------------------
    def _raw_blocks(self, topic: str, block_size: int) -> Iterator[list[bytes]]:
        block: list[bytes] = []
        try:
            for _, _, raw in self._bag.messages([topic]):
                block.append(raw)
                if len(block) >= block_size:
                    yield block
                    block = []
        except BagError:
            if block:  # hand over what was read before the damage, then report it
                yield block
            raise
        if block:
            yield block

    def _decoded_blocks(self, block_size: int) -> Iterator[_Decoded]:
        wire = "ros1" if self._bag.is_ros1 else "cdr"
        for raws in self._raw_blocks(self.topic, block_size):
            try:
                yield _decode(raws, wire, IMU_TYPE)
            except BagError as err:
                raise BagError(f"{self.path} {self.topic}: {err}") from err

    def iter_blocks(self, block_size: int = 8192) -> Iterator[ImuSamples]:
        """Yield the Imu topic as consecutive ImuSamples of at most ``block_size`` samples.

        Only one block is in memory at a time.  A block is cut early where ``frame_id`` changes
        (ImuSamples carry one frame).  Covariance/orientation "unknown" is decided per block.
        """
        if int(block_size) < 1:
            raise DataError(f"block_size must be >= 1, got {block_size}")
        for d in self._decoded_blocks(int(block_size)):
            for a, b, frame in _frame_runs(d.strings[0]):
                yield _imu_from_f8(d.t_ns[a:b], d.f8[a:b], frame)

    def read_all(self) -> ImuSamples:
        """The whole Imu topic as one ImuSamples (raises DataError if frame_id changes).

        Memory: decoded 16384 messages at a time into preallocated stamp / rate / force arrays
        (56 B per sample; a 1 h, 200 Hz topic: 40 MB).  Covariances and orientation that are the
        same on every message (no orientation, a fixed noise model -- the usual raw stream) are
        kept once and returned as read-only broadcast arrays; a topic where they vary is read
        again keeping all 37 fields.  Either way the values equal decoding everything at once.
        """
        n_max = int(self.message_count)
        t = np.empty(n_max, np.int64)
        w = np.empty((n_max, 3))
        f = np.empty((n_max, 3))
        k = 0
        names: set[str] = set()
        const = None  # the 37 fields' constant columns (orientation + its cov, both covariances)
        cols = np.r_[0:13, 16:25, 28:37]
        for d in self._decoded_blocks(16384):
            f8 = d.f8
            m = f8.shape[0]
            row = f8[0, cols]
            if k + m > n_max or not np.array_equal(f8[:, cols], np.broadcast_to(row, (m, cols.size))) or (
                    const is not None and not np.array_equal(row, const)):
                return self._read_all_fields()
            const = row.copy()
            names.update(r[2] for r in _frame_runs(d.strings[0]))
            t[k:k + m] = d.t_ns
            w[k:k + m] = f8[:, 13:16]
            f[k:k + m] = f8[:, 25:28]
            k += m
        if k == 0:
            return ImuSamples.empty()
        if len(names) > 1:
            raise DataError(f"{self.topic} changes frame_id ({', '.join(sorted(names))}); read it with iter_blocks")
        if k < n_max:
            t, w, f = t[:k].copy(), w[:k].copy(), f[:k].copy()
        full = np.zeros(37)
        full[cols] = const

        def fixed(a: np.ndarray, shape: tuple[int, ...]):
            return None if not np.any(a) else np.broadcast_to(a.reshape(shape), (k, *shape))

        orientation = orientation_cov = None
        if full[4] != -1.0:
            orientation = np.broadcast_to(full[0:4], (k, 4))
            orientation_cov = fixed(full[4:13], (3, 3))
        return ImuSamples(t, w, f, omega_cov=fixed(full[16:25], (3, 3)), f_cov=fixed(full[28:37], (3, 3)),
                          orientation_xyzw=orientation, orientation_cov=orientation_cov, frame_id=names.pop())

    def _read_all_fields(self) -> ImuSamples:
        parts = list(self._decoded_blocks(65536))
        if not parts:
            return ImuSamples.empty()
        t_ns = np.concatenate([p.t_ns for p in parts])
        f8 = np.concatenate([p.f8 for p in parts])
        frames = np.concatenate([np.asarray(p.strings[0], dtype=object) for p in parts])
        runs = _frame_runs(frames)
        if len(runs) > 1:
            names = sorted({r[2] for r in runs})
            raise DataError(f"{self.topic} changes frame_id ({', '.join(names)}); read it with iter_blocks")
        return _imu_from_f8(t_ns, f8, runs[0][2])

    # -- Temperature ------------------------------------------------------------------------------
    def read_temperature(self) -> TemperatureSamples | None:
        """The temperature topic as TemperatureSamples (deg C, variance), or None if there is none."""
        if self.temperature_topic is None:
            return None
        wire = "ros1" if self._bag.is_ros1 else "cdr"
        raws = [raw for _, _, raw in self._bag.messages([self.temperature_topic])]
        try:
            d = _decode(raws, wire, TEMPERATURE_TYPE)
        except BagError as err:
            raise BagError(f"{self.path} {self.temperature_topic}: {err}") from err
        frame = _text(d.strings[0][0]) if len(raws) else "imu_link"
        return TemperatureSamples(d.t_ns, d.f8[:, 0].copy(), d.f8[:, 1].copy(), frame_id=frame)

    # -- raw ----------------------------------------------------------------------------------------
    def iter_raw(self, topics: Iterable[str] | None = None) -> Iterator[RawMessage]:
        """Every message (or those of ``topics``) in log-time order, as CDR bytes."""
        names = None
        if topics is not None:
            names = [normalize_topic(t) for t in topics]
            for t in names:
                if t not in self.topics:
                    raise TopicError(f"topic {t} not in {self.path} (topics: {', '.join(sorted(self.topics))})")
        for conn, t, raw in self._bag.messages(names):
            cdr = self._bag.to_cdr(raw, conn.msgtype) if self._bag.is_ros1 else bytes(raw)
            yield RawMessage(conn.topic, conn.msgtype, int(t), cdr)


def read_imu(path, topic: str | None = None) -> ImuSamples:
    """All Imu samples of a bag (see :class:`ImuBagReader`)."""
    with ImuBagReader(path, topic) as reader:
        return reader.read_all()


def read_temperature(path, topic: str | None = None) -> TemperatureSamples | None:
    """The Temperature topic of a bag (the only one, or ``topic``), or None when it has none."""
    bag = _Bag(path)
    try:
        temps = [t for t, i in bag.topics.items() if i.msgtype == TEMPERATURE_TYPE]
        if topic is None and not temps:
            return None
        name = _select(bag, topic, TEMPERATURE_TYPE, "topic")
        bag.check_definition(name, TEMPERATURE_TYPE)
        raws = [raw for _, _, raw in bag.messages([name])]
        d = _decode(raws, "ros1" if bag.is_ros1 else "cdr", TEMPERATURE_TYPE)
        frame = _text(d.strings[0][0]) if raws else "imu_link"
        return TemperatureSamples(d.t_ns, d.f8[:, 0].copy(), d.f8[:, 1].copy(), frame_id=frame)
    finally:
        bag.close()


def read_odometry(path, topic: str | None = None) -> Odometry:
    """A ``nav_msgs/msg/Odometry`` topic (e.g. ground truth) as arrays; see :class:`Odometry`.

    ``topic`` None selects the only Odometry topic.  Returns (t_ns, p_n, q_nb, v_b, omega_b, ...)
    -- a NamedTuple, so ``t_ns, p_n, q_nb, v_b, omega_b, *_ = read_odometry(...)`` works.
    """
    bag = _Bag(path)
    try:
        name = _select(bag, topic, ODOMETRY_TYPE, "topic")
        bag.check_definition(name, ODOMETRY_TYPE)
        raws = [raw for _, _, raw in bag.messages([name])]
        try:
            d = _decode(raws, "ros1" if bag.is_ros1 else "cdr", ODOMETRY_TYPE)
        except BagError as err:
            raise BagError(f"{bag.path} {name}: {err}") from err
    finally:
        bag.close()
    f = d.f8
    return Odometry(
        d.t_ns,
        np.ascontiguousarray(f[:, 0:3]),
        np.ascontiguousarray(f[:, 3:7]),
        np.ascontiguousarray(f[:, 43:46]),
        np.ascontiguousarray(f[:, 46:49]),
        _cov_or_none(f[:, 7:43], 6),
        _cov_or_none(f[:, 49:85], 6),
        _text(d.strings[0][0]) if raws else "",
        _text(d.strings[1][0]) if raws else "",
    )


# ------------------------------------------------------------------------------------------------
# Writing
# ------------------------------------------------------------------------------------------------
def _log_times(t_ns: np.ndarray) -> np.ndarray:
    """Default bag log times: the running maximum of the stamps (never backwards)."""
    t_ns = np.asarray(t_ns, dtype=np.int64)
    return np.maximum.accumulate(t_ns) if t_ns.size else t_ns


@dataclass
class _Conn:
    handle: object
    msgtype: str


class BagWriter:
    """Writes core samples to a new bag: ``BagWriter(path, storage="mcap"|"sqlite3"|"ros1")``.

    rosbag2 bags are directories (format version 9); a ROS 1 bag is a file whose name must end in
    ``.bag``.  The path must not exist.  Use as a context manager; the bag is finalised (index and
    metadata written) when the block exits, also on an exception, so what was written stays
    readable.  Repeated writes to a topic append.

    Bag log (receive) times default to the running maximum of the header stamps: equal to the
    stamps when they increase, and never going backwards, so readers (which return messages in
    log-time order) see the messages in the order written, stamp faults included.
    """

    def __init__(self, path, storage: str = "mcap", *, version: int = 9, compress: bool = False):
        """``compress=True`` (mcap only): zstd chunk compression inside the .mcap file (MCAP's own
        compression; every MCAP reader, rosbags and ``ros2 bag`` included, reads it transparently)."""
        self.path = Path(path)
        if compress and storage != "mcap":
            raise BagError(f"compression is only offered for mcap bags, not {storage!r}")
        if storage not in STORAGES:
            raise BagError(f"unknown bag storage {storage!r} (choose one of {', '.join(STORAGES)})")
        if self.path.exists():
            raise BagError(f"{self.path} exists already; not overwriting")
        if storage == "ros1" and self.path.suffix != ".bag":
            raise BagError(f"a ROS 1 bag file name must end in .bag: {self.path}")
        if storage != "ros1" and version not in (8, 9):
            raise BagError(f"rosbag2 format version must be 8 or 9, got {version}")
        self.storage = storage
        self.wire = "ros1" if storage == "ros1" else "cdr"
        self._conns: dict[str, _Conn] = {}
        try:
            if storage == "ros1":
                self._writer = Writer1(self.path)
            else:
                plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
                self._writer = Writer2(self.path, version=version, storage_plugin=plugin)
                if compress:
                    self._writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
            self._writer.open()
        except Exception as err:
            raise BagError(f"cannot create bag {self.path}: {_why(err)}") from err

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        writer, self._writer = self._writer, None
        if writer is None:
            return
        try:
            writer.close()
        except Exception as err:
            raise BagError(f"cannot finalise bag {self.path}: {_why(err)}") from err

    def _conn(self, topic: str, msgtype: str) -> _Conn:
        name = normalize_topic(topic)
        c = self._conns.get(name)
        if c is not None:
            if c.msgtype != msgtype:
                raise TopicError(f"topic {name} already holds {c.msgtype}, cannot add {msgtype}")
            return c
        if self._writer is None:
            raise BagError(f"bag {self.path} is closed")
        try:
            store = _NOETIC if self.storage == "ros1" else _JAZZY
            handle = self._writer.add_connection(name, msgtype, typestore=store)
        except Exception as err:
            raise BagError(f"cannot add topic {name} to {self.path}: {_why(err)}") from err
        c = self._conns[name] = _Conn(handle, msgtype)
        return c

    def _write_serialised(self, conn: _Conn, log_ns: np.ndarray, datas: list[bytes]) -> None:
        if self._writer is None:
            raise BagError(f"bag {self.path} is closed")
        write = self._writer.write
        handle = conn.handle
        try:
            for t, data in zip(log_ns.tolist(), datas, strict=True):
                write(handle, t, data)
        except Exception as err:
            raise BagError(f"cannot write to {self.path}: {_why(err)}") from err

    def write_raw(self, topic: str, msgtype: str, log_time_ns: int, cdr: bytes) -> None:
        """Write one already serialised CDR message (converted to ROS 1 for a ROS 1 bag)."""
        conn = self._conn(topic, msgtype)
        data = cdr
        if self.wire == "ros1":
            try:
                data = bytes(_JAZZY.cdr_to_ros1(cdr, msgtype))
            except Exception as err:
                raise BagError(f"cannot convert a {msgtype} message to ROS 1: {_why(err)}") from err
        self._write_serialised(conn, np.array([int(log_time_ns)]), [data])

    def write_imu(self, samples: ImuSamples, topic: str = "/imu/data_raw",
                  log_time_ns: np.ndarray | None = None) -> None:
        """Append ImuSamples as sensor_msgs/msg/Imu (log times: see the class docstring, or given)."""
        conn = self._conn(topic, IMU_TYPE)
        datas = _encode(samples.t_ns, [samples.frame_id], _imu_to_f8(samples), self.wire)
        log = _log_times(samples.t_ns) if log_time_ns is None else np.asarray(log_time_ns, dtype=np.int64)
        if log.shape != samples.t_ns.shape:
            raise DataError(f"log_time_ns must have shape {samples.t_ns.shape}, got {log.shape}")
        self._write_serialised(conn, log, datas)

    def write_temperature(self, samples: TemperatureSamples, topic: str = "/imu/temperature") -> None:
        """Append TemperatureSamples as sensor_msgs/msg/Temperature (deg C, variance)."""
        conn = self._conn(topic, TEMPERATURE_TYPE)
        f8 = np.column_stack([samples.temperature_c, samples.variance]) if len(samples) else np.zeros((0, 2))
        datas = _encode(samples.t_ns, [samples.frame_id], f8, self.wire)
        self._write_serialised(conn, _log_times(samples.t_ns), datas)

    def write_odometry(self, t_ns, p_n, q_nb, v_b, omega_b, topic: str = "/ground_truth/odometry",
                       frame_id: str = "odom", child_frame_id: str = "base_link",
                       pose_cov=None, twist_cov=None) -> None:
        """Append nav_msgs/msg/Odometry: pose (p_n m, q_nb xyzw) in ``frame_id``, twist (v_b m/s,
        omega_b rad/s) in ``child_frame_id``; shapes (n,), (n,3), (n,4), (n,3), (n,3); covariances
        (n, 6, 6) or None (zeros, unknown)."""
        t_ns = np.asarray(t_ns)
        if t_ns.ndim != 1 or not np.issubdtype(t_ns.dtype, np.integer):
            raise DataError("t_ns must be a 1-D integer array of ns")
        n = t_ns.shape[0]
        f8 = np.zeros((n, 85))
        for name, a, sl, tail in (("p_n", p_n, slice(0, 3), (3,)), ("q_nb", q_nb, slice(3, 7), (4,)),
                                  ("pose_cov", pose_cov, slice(7, 43), (6, 6)),
                                  ("v_b", v_b, slice(43, 46), (3,)), ("omega_b", omega_b, slice(46, 49), (3,)),
                                  ("twist_cov", twist_cov, slice(49, 85), (6, 6))):
            if a is None:
                continue
            a = np.asarray(a, dtype=np.float64)
            if a.shape != (n, *tail):
                raise DataError(f"{name} must have shape {(n, *tail)}, got {a.shape}")
            f8[:, sl] = a.reshape(n, -1)
        conn = self._conn(topic, ODOMETRY_TYPE)
        datas = _encode(t_ns, [frame_id, child_frame_id], f8, self.wire)
        self._write_serialised(conn, _log_times(t_ns.astype(np.int64)), datas)


def write_imu_bag(path, imu: ImuSamples, temperature: TemperatureSamples | None = None,
                  storage: str = "mcap", topic: str = "/imu/data_raw",
                  temperature_topic: str = "/imu/temperature") -> Path:
    """Write a bag holding ``imu`` (and ``temperature``), messages in header-stamp order."""
    path = Path(path)
    with BagWriter(path, storage) as w:
        if temperature is None or len(temperature) == 0:
            w.write_imu(imu, topic)
        else:
            c_imu = w._conn(topic, IMU_TYPE)
            c_tmp = w._conn(temperature_topic, TEMPERATURE_TYPE)
            d_imu = _encode(imu.t_ns, [imu.frame_id], _imu_to_f8(imu), w.wire)
            f8 = np.column_stack([temperature.temperature_c, temperature.variance])
            d_tmp = _encode(temperature.t_ns, [temperature.frame_id], f8, w.wire)
            t_all = np.concatenate([_log_times(imu.t_ns), _log_times(temperature.t_ns)])
            order = np.argsort(t_all, kind="stable")
            n_imu = len(imu)
            datas = d_imu + d_tmp
            handles = [c_imu.handle, c_tmp.handle]
            try:
                for i, t in zip(order.tolist(), t_all[order].tolist(), strict=True):
                    w._writer.write(handles[i >= n_imu], t, datas[i])
            except Exception as err:
                raise BagError(f"cannot write to {path}: {_why(err)}") from err
    return path
