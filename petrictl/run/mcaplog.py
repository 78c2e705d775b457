"""Run logs as MCAP, the robotics log container (rosbag2's default storage), for Foxglove,
Rerun and ROS 2 tools.

:func:`write_mcap` writes a run's events (the typed records of :mod:`petrictl.run.log`)
and, when the run was filmed, its video's frames into one ``.mcap`` file
(docs/formats.md, "MCAP run logs"):

``/petrictl/events/KIND``
    each event of that kind, JSON, with the kind's JSON schema
    (:meth:`petrictl.run.log.Event.json_schema`);
``/petrictl/marking``
    the marking the robot saw at each look (JSON, :data:`MARKING_SCHEMA`);
``/tf``
    ``tf2_msgs/msg/TFMessage`` (CDR): at each look, where the robot saw each object
    (``world`` -> the object's name) and where its links were (``world`` -> the URDF's
    link names), for a world that reports them (:class:`~petrictl.run.simworld.SimWorld`);
``/camera/image/compressed``
    ``sensor_msgs/msg/CompressedImage`` (CDR, JPEG): the frames of the run's video.

With ``profile="ros2"`` the events and markings are ``std_msgs/msg/String`` messages (their
JSON as text) instead, so that every channel is a ROS 2 one: ROS 2's bag tools and rosbags'
reader accept only those.

The ROS 2 messages are encoded with their definitions embedded (the rosbag2 ``ros2msg``
schema encoding), so a reader needs no ROS install. The file is written with ``mcap``
(the container, its index and summary) and ``rosbags`` (the ROS 2 definitions of a
release, and their CDR encoding), both pure Python: ``pip install 'petrictl[ros]'``.
Message times are the log's ``t`` (seconds since the run began) on the clock's epoch,
the frames' times the event times their video times fall between.
"""

from __future__ import annotations

import functools
import io
import json
import os
import struct
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from petrictl.errors import InputError
from petrictl.fsutil import atomic_write
from petrictl.jsonable import json_default
from petrictl.run.log import MCAP_EXTENSIONS, event_schemas, is_mcap
from petrictl.scenario.rosbag import TF_TYPE, ros_header

__all__ = ["FRAME_TOPIC", "MARKING_SCHEMA", "MCAP_EXTENSIONS", "MSG_STORE", "PROFILES",
           "TF_TOPIC",
           "McapInfo", "event_topic", "is_mcap", "read_mcap_events", "require_libraries",
           "write_mcap"]

TF_TOPIC = "/tf"
FRAME_TOPIC = "/camera/image/compressed"
MARKING_TOPIC = "/petrictl/marking"
#: The ROS 2 release whose message definitions are embedded (the LTS of 2022-2027).
MSG_STORE = "ROS2_HUMBLE"
IMAGE_TYPE = "sensor_msgs/msg/CompressedImage"
STRING_TYPE = "std_msgs/msg/String"
#: ``json``: events and markings on JSON-schema channels (Foxglove, Rerun); ``ros2``: as
#: ``std_msgs/msg/String`` JSON text, so every channel is a ROS 2 one (``ros2 bag``, rosbags).
PROFILES = ("json", "ros2")
JPEG_QUALITY = 85

MARKING_SCHEMA: dict[str, Any] = {
    "$schema": "https://json-schema.org/draft/2020-12/schema",
    "$id": "petrictl/runlog/marking", "title": "petrictl marking seen", "type": "object",
    "properties": {"seq": {"type": "integer"}, "step": {"type": "integer"},
                   "marking": {"anyOf": [{"type": "object",
                                          "additionalProperties": {"type": "integer"}},
                                         {"type": "null"}]},
                   "marking_name": {"type": ["string", "null"]},
                   "unknown": {"type": "array", "items": {"type": "string"}}},
    "required": ["seq", "step", "marking", "marking_name", "unknown"]}


def event_topic(kind: str) -> str:
    """The topic of one event kind's channel."""
    return f"/petrictl/events/{kind}"


@dataclass
class McapInfo:
    """What :func:`write_mcap` wrote: the file and the messages per topic."""

    path: str
    messages: dict[str, int] = field(default_factory=dict)
    size: int = 0


def require_libraries() -> None:
    """Check that MCAP can be written here (InputError naming the extra when not), before
    a run starts that would log to it."""
    _libraries()


def _libraries() -> tuple[Any, Any]:
    """``(mcap.writer, the rosbags typestore)``; InputError naming the extra when missing."""
    try:
        from mcap import writer
    except ImportError:
        raise InputError("writing MCAP needs the mcap and rosbags packages: "
                         "pip install 'petrictl[ros]'") from None
    return writer, _typestore()


@functools.cache
def _typestore() -> Any:
    """The ROS 2 type store (built once: a few milliseconds each time, per event before)."""
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(getattr(Stores, MSG_STORE))


def _ns(seconds: float) -> int:
    return max(0, round(float(seconds) * 1e9))


class _Out:
    """The MCAP writer with a channel per topic, registered on first use."""

    def __init__(self, mcap_writer: Any, store: Any, stream: io.BytesIO, *, ros_only: bool):
        self.store = store
        self.ros_only = ros_only
        self.writer = mcap_writer.Writer(stream, compression=mcap_writer.CompressionType.ZSTD)
        self.writer.start(profile="ros2", library="petrictl")
        self.channels: dict[str, int] = {}
        self.counts: dict[str, int] = {}

    def channel(self, topic: str, *, json_schema: Mapping[str, Any] | None = None,
                ros_type: str | None = None) -> int:
        if topic not in self.channels:
            if ros_type is not None:
                text, _ = self.store.generate_msgdef(ros_type, ros_version=2)
                sid = self.writer.register_schema(ros_type, "ros2msg", text.encode())
                cid = self.writer.register_channel(topic, "cdr", sid)
            else:
                assert json_schema is not None
                sid = self.writer.register_schema(str(json_schema.get("$id", topic)),
                                                  "jsonschema",
                                                  json.dumps(json_schema).encode())
                cid = self.writer.register_channel(topic, "json", sid)
            self.channels[topic] = cid
        return self.channels[topic]

    def add(self, topic: str, data: bytes, seconds: float) -> None:
        cid = self.channels[topic]
        n = self.counts.get(topic, 0)
        self.writer.add_message(channel_id=cid, log_time=_ns(seconds),
                                publish_time=_ns(seconds), sequence=n, data=data)
        self.counts[topic] = n + 1

    def json(self, topic: str, schema: Mapping[str, Any], record: Mapping[str, Any],
             seconds: float) -> None:
        """A JSON record: on a JSON-schema channel, or (``ros_only``) as the text of a
        ``std_msgs/msg/String``."""
        text = json.dumps(record, default=json_default)
        if self.ros_only:
            self.ros(topic, STRING_TYPE, self.store.types[STRING_TYPE](data=text), seconds)
            return
        self.channel(topic, json_schema=schema)
        self.add(topic, text.encode(), seconds)

    def ros(self, topic: str, ros_type: str, message: Any, seconds: float) -> None:
        self.channel(topic, ros_type=ros_type)
        self.add(topic, bytes(self.store.serialize_cdr(message, ros_type)), seconds)


def _tf_message(store: Any, event: Mapping[str, Any]) -> Any | None:
    """The observation's transforms (objects seen, robot links) as a TFMessage."""
    t = store.types
    poses = {**(event.get("links") or {}),
             **{name: p for name, p in (event.get("poses") or {}).items() if p}}
    transforms = []
    for child, pose in poses.items():
        x, y, z = (float(v) for v in pose["position"])
        qx, qy, qz, qw = (float(v) for v in pose["rotation"])
        transforms.append(t["geometry_msgs/msg/TransformStamped"](
            header=ros_header(store, _ns(float(event["t"]))), child_frame_id=child,
            transform=t["geometry_msgs/msg/Transform"](
                translation=t["geometry_msgs/msg/Vector3"](x=x, y=y, z=z),
                rotation=t["geometry_msgs/msg/Quaternion"](x=qx, y=qy, z=qz, w=qw))))
    return t[TF_TYPE](transforms=transforms) if transforms else None


def video_clock(events: Sequence[Mapping[str, Any]]) -> Callable[[np.ndarray], np.ndarray]:
    """Maps times in a run's video (s) to log times (s): through the events stamped with
    both (``video_t`` and ``t``), linearly between two of them, and one second per second
    of video before the first and after the last (the identity when none is stamped)."""
    pairs = sorted((float(e["video_t"]), float(e["t"])) for e in events if "video_t" in e)
    if not pairs:
        return lambda video: np.asarray(video, float)
    vt, wt = np.array([p[0] for p in pairs]), np.array([p[1] for p in pairs])

    def clock(video: np.ndarray) -> np.ndarray:
        video = np.asarray(video, float)
        out = np.interp(video, vt, wt)
        out = np.where(video < vt[0], wt[0] - (vt[0] - video), out)
        return np.where(video > vt[-1], wt[-1] + (video - vt[-1]), out)

    return clock


def frame_times(events: Sequence[Mapping[str, Any]], count: int, fps: float) -> np.ndarray:
    """The log time (s) of each of a video's ``count`` frames (:func:`video_clock`)."""
    return video_clock(events)(np.arange(count, dtype=float) / max(fps, 1e-9))


def _write_frames(out: _Out, events: Sequence[Mapping[str, Any]], video: Path) -> None:
    """The video's frames as JPEG CompressedImages, at their log times (one frame in
    memory at a time: a long run's video is large)."""
    import cv2

    from petrictl.scenario.video import VideoReader

    clock = video_clock(events)
    image = out.store.types[IMAGE_TYPE]
    with VideoReader(video) as reader:
        fps = max(reader.fps or 10.0, 1e-9)
        for k, rgb in enumerate(reader):
            at = float(clock(np.array([k / fps]))[0])
            ok, jpeg = cv2.imencode(".jpg", np.ascontiguousarray(rgb[:, :, ::-1]),
                                    [cv2.IMWRITE_JPEG_QUALITY, JPEG_QUALITY])
            if not ok:
                raise InputError("a frame of the video cannot be encoded as JPEG",
                                 source=str(video))
            out.ros(FRAME_TOPIC, IMAGE_TYPE,
                    image(header=ros_header(out.store, _ns(at), "camera"), format="jpeg",
                          data=np.frombuffer(jpeg.tobytes(), np.uint8)), at)


def write_mcap(path: str | os.PathLike[str], events: Iterable[Mapping[str, Any]], *,
               video: str | os.PathLike[str] | None = None,
               profile: str = "json") -> McapInfo:
    """Write the run of ``events`` (log lines: with ``seq`` and ``t``) and the frames of
    ``video`` (when given) to the MCAP file ``path``, atomically. Returns what it wrote.
    ``profile`` is one of :data:`PROFILES`: where the events go.

    Raises InputError when the packages are missing or the video cannot be read.
    """
    mcap_writer, store = _libraries()
    events = list(events)
    schemas = event_schemas()
    stream = io.BytesIO()
    if profile not in PROFILES:
        raise ValueError(f"an MCAP profile is one of {', '.join(PROFILES)}, not {profile!r}")
    out = _Out(mcap_writer, store, stream, ros_only=profile == "ros2")
    for e in events:
        kind, at = str(e.get("event")), float(e.get("t", 0.0))
        out.json(event_topic(kind), schemas.get(kind, {"$id": f"petrictl/runlog/{kind}"}),
                 e, at)
        if kind == "observation":
            out.json(MARKING_TOPIC, MARKING_SCHEMA,
                     {"seq": e.get("seq"), "step": e.get("step"), "marking": e.get("marking"),
                      "marking_name": e.get("marking_name"),
                      "unknown": sorted(e.get("unknown") or {})}, at)
            tf = _tf_message(store, e)
            if tf is not None:
                out.ros(TF_TOPIC, TF_TYPE, tf, at)
    if video is not None:
        _write_frames(out, events, Path(video))
    start = next((e for e in events if e.get("event") == "start"), {})
    out.writer.add_metadata("petrictl", {"net": str(start.get("net")),
                                         "log_version": str(start.get("v", 1)),
                                         "events": str(len(events))})
    out.writer.finish()
    data = stream.getvalue()
    atomic_write(path, data)
    return McapInfo(str(path), dict(out.counts), len(data))


def read_mcap_events(path: str | os.PathLike[str]) -> list[dict[str, Any]]:
    """The events of an MCAP run log (either profile), in the log's order: its
    ``/petrictl/events/KIND`` messages. FormatError naming the file when it is not MCAP,
    or holds no petrictl events."""
    from petrictl.errors import FormatError

    try:
        from mcap.exceptions import McapError
        from mcap.reader import make_reader
    except ImportError:
        raise InputError("reading MCAP needs the mcap package: pip install 'petrictl[ros]'",
                         source=str(path)) from None
    events = []
    try:
        with open(path, "rb") as f:
            for schema, channel, message in make_reader(f).iter_messages():
                if not channel.topic.startswith(event_topic("")):
                    continue
                if channel.message_encoding == "json":
                    events.append(json.loads(message.data))
                else:  # the ros2 profile: std_msgs/msg/String, its text the JSON line
                    events.append(json.loads(_string_text(schema, message.data)))
    except (McapError, ValueError, OSError, EOFError, struct.error) as exc:
        raise FormatError(f"not an MCAP run log ({exc})", source=str(path)) from None
    if not events:
        raise FormatError("an MCAP file without petrictl events", source=str(path))
    return sorted(events, key=lambda e: e.get("seq", 0))


def _string_text(schema: Any, data: bytes) -> str:
    """The text of a CDR ``std_msgs/msg/String`` (ValueError for another type)."""
    if schema is None or schema.name != STRING_TYPE:
        raise ValueError(f"an event channel of type {getattr(schema, 'name', None)}")
    return str(_typestore().deserialize_cdr(data, STRING_TYPE).data)
