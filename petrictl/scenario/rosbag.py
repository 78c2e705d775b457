"""ROS 2 bags of object poses: what a real robot's tracker records, read as a pose trace.

A bag is a rosbag2 directory (``metadata.yaml`` with ``.mcap`` or ``.db3`` files) or a
single ``.mcap`` file. :func:`read_bag` turns the poses in it into the same
:class:`~petrictl.scenario.recording.Trace` that a recording's ``trace.jsonl`` gives, so
learning from a bag is learning from a pose trace: the same segmentation and induction,
no second pipeline. :func:`write_bag` goes the other way (a recording's trace as a bag),
for tools and tests. Both use the pure-Python ``rosbags`` package; no ROS installation is
needed.

The topic convention (docs/formats.md, "ROS 2 bags"): each object of the scene has one
``geometry_msgs/msg/PoseStamped`` topic ``/objects/<name>/pose`` (or the topic a
``--topics name=/topic`` map gives it); an object with no such topic may instead be a child
frame named after it in a ``tf2_msgs/msg/TFMessage`` topic (``/tf``). Poses are in the
scene's frame (``world``; metres; quaternions x, y, z, w), timed by their header stamps.

Every problem is an :class:`~petrictl.errors.InputError` (exit 2) naming the bag and the
topic: an object without a pose topic, a topic of another message type, an empty topic,
stamps that do not increase, a pose in another frame or not finite, a topic of an object
the scene lacks, a file that is not a bag.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np

from petrictl.errors import InputError
from petrictl.fsutil import fsync_dir
from petrictl.scenario.recording import BAG_SUFFIXES, Trace, is_bag

__all__ = ["BAG_SUFFIXES", "POSE_TYPE", "TF_TYPE", "WORLD_FRAME", "is_bag", "parse_topics",
           "pose_topic", "read_bag", "ros_header", "write_bag"]

#: The message type of an object's pose topic, and of a transform tree.
POSE_TYPE = "geometry_msgs/msg/PoseStamped"
TF_TYPE = "tf2_msgs/msg/TFMessage"
#: The frame the poses are in: the scene's (an empty ``frame_id`` is taken to mean it).
WORLD_FRAME = "world"


def pose_topic(name: str) -> str:
    """The conventional pose topic of object ``name``: ``/objects/<name>/pose``.

    >>> pose_topic("red")
    '/objects/red/pose'
    """
    return f"/objects/{name}/pose"


def parse_topics(text: str | None) -> dict[str, str]:
    """``red=/tracker/red,blue=/tracker/blue`` as ``{object: topic}`` (InputError when a
    part is not ``name=/topic``).

    >>> parse_topics("red=/tracker/red, blue=/tracker/blue")
    {'red': '/tracker/red', 'blue': '/tracker/blue'}
    """
    out: dict[str, str] = {}
    for part in (text or "").split(","):
        if not part.strip():
            continue
        name, eq, topic = part.partition("=")
        name, topic = name.strip(), topic.strip()
        if not eq or not name or not topic.startswith("/"):
            raise InputError(f"--topics: {part.strip()!r} is not name=/topic")
        if name in out:
            raise InputError(f"--topics: object {name!r} is given twice")
        out[name] = topic
    return out


# ----- reading -----------------------------------------------------------------------
class _Bag:
    """A rosbag2 bag opened with ``rosbags``' reader, with the typestore that decodes its
    messages (ROS 2 Humble's: PoseStamped and TFMessage are the same in every ROS 2)."""

    def __init__(self, reader: Any, typestore: Any):
        self.reader, self.typestore = reader, typestore
        self.connections = reader.connections

    def messages(self, connections: Sequence[Any]) -> Iterator[tuple[Any, Any]]:
        """``(connection, decoded message)`` in log-time order."""
        for conn, _t, raw in self.reader.messages(connections=connections):
            yield conn, self.typestore.deserialize_cdr(raw, conn.msgtype)


@contextmanager
def _open_bag(path: Path) -> Iterator[_Bag]:
    """The bag at ``path`` (a directory or a single file) opened; failures as InputError."""
    from rosbags.rosbag2 import Reader, ReaderError
    from rosbags.typesys import Stores, get_typestore

    try:
        reader = Reader(path)
        reader.open()
    except (ReaderError, OSError, ValueError, KeyError) as exc:
        raise InputError(f"not a readable ROS 2 bag: {exc}", source=str(path)) from None
    try:
        yield _Bag(reader, get_typestore(Stores.ROS2_HUMBLE))
    finally:
        reader.close()


def _stamp(header: Any) -> int:
    return int(header.stamp.sec) * 1_000_000_000 + int(header.stamp.nanosec)


class _Stream:
    """One object's poses as read: stamps (ns), positions, quaternions, from ``topic``."""

    def __init__(self, topic: str):
        self.topic = topic
        self.stamps: list[int] = []
        self.poses: list[tuple[float, ...]] = []

    def add(self, stamp: int, frame: str, xyz: Any, quat: Any, bag: str) -> None:
        if frame.lstrip("/") not in ("", WORLD_FRAME):
            raise InputError(f"topic {self.topic}: a pose in frame {frame!r}, not "
                             f"{WORLD_FRAME!r} (poses are in the scene's frame)", source=bag)
        values = (xyz.x, xyz.y, xyz.z, quat.x, quat.y, quat.z, quat.w)
        if not all(np.isfinite(values)):
            raise InputError(f"topic {self.topic}: message {len(self.stamps) + 1} has a "
                             f"pose that is not finite", source=bag)
        if self.stamps and stamp <= self.stamps[-1]:
            raise InputError(f"topic {self.topic}: stamps must increase (message "
                             f"{len(self.stamps) + 1} at {stamp / 1e9:.9f} s after "
                             f"{self.stamps[-1] / 1e9:.9f} s)", source=bag)
        self.stamps.append(stamp)
        self.poses.append(values)


def _pose_connections(reader: Any, objects: Sequence[str], topics: Mapping[str, str],
                      bag: str) -> tuple[dict[str, list[Any]], list[Any]]:
    """Each object's PoseStamped connections (by its topic; a bag may hold one topic on
    several connections) and the TFMessage connections.

    InputError for a topic of the wrong type, or a conventional pose topic of an object the
    scene lacks."""
    by_topic: dict[str, list[Any]] = {}
    for c in reader.connections:
        by_topic.setdefault(c.topic, []).append(c)
    for topic in by_topic:
        parts = topic.split("/")
        if len(parts) == 4 and parts[1] == "objects" and parts[3] == "pose" and \
                parts[2] not in objects and topic not in topics.values():
            raise InputError(f"topic {topic} is the pose of object {parts[2]!r}, which the "
                             f"scene lacks (scene objects: {', '.join(objects)})", source=bag)
    chosen: dict[str, list[Any]] = {}
    for obj in objects:
        topic = topics.get(obj, pose_topic(obj))
        for conn in by_topic.get(topic, ()):
            if conn.msgtype != POSE_TYPE:
                raise InputError(f"topic {topic} is {conn.msgtype}, not {POSE_TYPE} (the "
                                 f"pose of {obj})", source=bag)
            chosen.setdefault(obj, []).append(conn)
    tf = sorted((c for c in reader.connections if c.msgtype == TF_TYPE),
                key=lambda c: c.topic != "/tf")  # /tf first, when there are several
    return chosen, tf


def _collect(reader: _Bag, wanted: Sequence[Any], owner: Mapping[int, str],
             streams: Mapping[str, _Stream], bag: str) -> None:
    """Read the ``wanted`` connections' messages into the objects' ``streams``: a pose
    topic's into its ``owner``'s stream, a transform's into the stream of the object its
    child frame is named after (when that object is read from /tf)."""
    try:
        for conn, msg in reader.messages(wanted):
            if conn.msgtype == POSE_TYPE:
                streams[owner[conn.id]].add(_stamp(msg.header), msg.header.frame_id,
                                            msg.pose.position, msg.pose.orientation, bag)
                continue
            for tr in msg.transforms:
                child = tr.child_frame_id.lstrip("/")
                if child in streams and streams[child].topic.startswith(conn.topic + " "):
                    streams[child].add(_stamp(tr.header), tr.header.frame_id,
                                       tr.transform.translation, tr.transform.rotation, bag)
    except InputError:
        raise
    except Exception as exc:  # rosbags raises its own kinds for corrupt data
        raise InputError(f"cannot read the bag's messages: {exc}", source=bag) from None


def _read_streams(path: Path, objects: Sequence[str], topics: Mapping[str, str]
                  ) -> dict[str, _Stream]:
    """Every object's stream of poses: from its pose topic, else from the ``/tf`` frames."""
    bag = str(path)
    with _open_bag(path) as reader:
        chosen, tf = _pose_connections(reader, objects, topics, bag)
        streams = {o: _Stream(cs[0].topic) for o, cs in chosen.items()}
        owner = {c.id: o for o, cs in chosen.items() for c in cs}
        from_tf = [o for o in objects if o not in chosen]
        if from_tf and not tf:
            o = from_tf[0]
            raise InputError(f"no pose of object {o}: the bag has no topic "
                             f"{topics.get(o, pose_topic(o))} ({POSE_TYPE}) and no "
                             f"{TF_TYPE} topic", source=bag)
        for o in from_tf:
            streams[o] = _Stream(f"{tf[0].topic} (child frame {o})")
        tf_topic = [c for c in tf if c.topic == tf[0].topic] if from_tf else []
        _collect(reader, [c for cs in chosen.values() for c in cs] + tf_topic, owner,
                 streams, bag)
    for o in objects:
        if not streams[o].stamps:
            topic = streams[o].topic if o in chosen else \
                f"{topics.get(o, pose_topic(o))} or {streams[o].topic}"
            raise InputError(f"topic {topic} has no pose of {o} (empty)", source=bag)
    return streams


def read_bag(path: str | os.PathLike[str], objects: Sequence[str], *,
             topics: Mapping[str, str] | None = None) -> Trace:
    """The object poses of a bag as a :class:`~petrictl.scenario.recording.Trace`.

    The trace's frames are the union of the objects' stamps from the first stamp at which
    every object has a pose; between its messages an object keeps its last pose. Times
    are seconds from that first frame. ``topics`` maps object names to their pose topics
    (the others use :func:`pose_topic`). InputError as the module says.
    """
    given = dict(topics or {})
    extra = sorted(set(given) - set(objects))
    if extra:
        raise InputError(f"--topics names object {extra[0]!r}, which the scene lacks (scene "
                         f"objects: {', '.join(objects)})")
    streams = _read_streams(Path(path), objects, given)
    start = max(s.stamps[0] for s in streams.values())
    stamps = np.unique(np.concatenate([np.asarray(s.stamps, np.int64)
                                       for s in streams.values()]))
    stamps = stamps[stamps >= start]
    positions: dict[str, np.ndarray] = {}
    quats: dict[str, np.ndarray] = {}
    for o in objects:
        own = np.asarray(streams[o].stamps, np.int64)
        poses = np.asarray(streams[o].poses, float)
        held = poses[np.searchsorted(own, stamps, side="right") - 1]
        positions[o], quats[o] = held[:, :3], held[:, 3:]
    times = (stamps - stamps[0]) / 1e9
    return Trace(str(path), np.arange(len(stamps)), times, positions, quats,
                 np.full((len(stamps), 3), np.nan))


# ----- writing -----------------------------------------------------------------------
def ros_header(typestore: Any, ns: int, frame_id: str = WORLD_FRAME) -> Any:
    """A ``std_msgs/msg/Header`` stamped ``ns`` nanoseconds, in frame ``frame_id`` (of
    ``typestore``, a rosbags type store): the header of every message petrictl writes,
    in a bag or an MCAP run log."""
    t = typestore.types
    stamp = t["builtin_interfaces/msg/Time"](sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)
    return t["std_msgs/msg/Header"](stamp=stamp, frame_id=frame_id)


def _messages(trace: Trace, typestore: Any) -> Iterator[tuple[str, int, Any]]:
    """``(object, stamp in ns, PoseStamped)`` for every finite pose of the trace."""
    t = typestore.types
    pose_t, point_t, quat_t = (t["geometry_msgs/msg/Pose"], t["geometry_msgs/msg/Point"],
                               t["geometry_msgs/msg/Quaternion"])
    pose_stamped = t[POSE_TYPE]
    for k, when in enumerate(trace.times):
        ns = round(float(when) * 1e9)
        for name, pos in trace.positions.items():
            if not np.all(np.isfinite(pos[k])):
                continue
            q = trace.quats[name][k]
            msg = pose_stamped(
                header=ros_header(typestore, ns),
                pose=pose_t(position=point_t(x=float(pos[k][0]), y=float(pos[k][1]),
                                             z=float(pos[k][2])),
                            orientation=quat_t(x=float(q[0]), y=float(q[1]), z=float(q[2]),
                                               w=float(q[3]))))
            yield name, ns, msg


def write_bag(trace: Trace, out: str | os.PathLike[str], *, storage: str = "mcap") -> Path:
    """Write ``trace``'s poses as a rosbag2 directory ``out`` (one ``PoseStamped`` topic per
    object, :func:`pose_topic`, stamped with the trace's times), ``storage`` ``mcap`` or
    ``sqlite3``. The bag is made beside ``out`` and renamed into place, so a failed write
    leaves nothing half-made; an existing ``out`` is refused (InputError)."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    target = Path(out)
    if target.exists():
        raise InputError("the bag exists already (a rosbag2 bag is never overwritten)",
                         source=str(target))
    plugin = {"mcap": StoragePlugin.MCAP, "sqlite3": StoragePlugin.SQLITE3}.get(storage)
    if plugin is None:
        raise InputError(f"unknown bag storage {storage!r} (use mcap or sqlite3)")
    typestore = get_typestore(Stores.ROS2_HUMBLE)
    scratch = Path(tempfile.mkdtemp(prefix=f".{target.name}.", dir=target.parent))
    work = scratch / target.name
    try:
        with Writer(work, version=9, storage_plugin=plugin) as writer:
            conns = {name: writer.add_connection(pose_topic(name), POSE_TYPE,
                                                 typestore=typestore)
                     for name in trace.positions}
            for name, ns, msg in _messages(trace, typestore):
                writer.write(conns[name], ns, typestore.serialize_cdr(msg, POSE_TYPE))
        work.rename(target)
        fsync_dir(target.parent)
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
    return target
