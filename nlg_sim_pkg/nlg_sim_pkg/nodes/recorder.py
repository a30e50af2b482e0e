"""recorder node: records topics, raw, into a rosbag2-compatible MCAP bag (bags/<name>/).

Writes ``<output_dir>/<name>_0.mcap`` and ``metadata.yaml`` as rosbag2 (Jazzy) does, so
``ros2 bag info`` and ``ros2 bag play`` work on a ROS 2 install: profile ``ros2``, schemas
``ros2msg`` (the .msg text with its dependencies concatenated as rosbag2 does), messages ``cdr``
exactly as received (raw takes: no decode/encode), log time = the DDS reception time (the sim
clock from /clock with ``use_sim_time:=true``), publish time = the publisher's send time. See
nlg_sim_pkg.recording for the file formats.

Design after rosbag2's recorder: an intake thread (:mod:`.recorder_intake`, not the executor)
takes the subscriptions' queues every 5 ms and only pushes the received bytes into a
double-buffered cache bounded by ``max_cache_size`` bytes (:mod:`..recording.message_cache`); a
writer thread of its own (:mod:`..recording.cache_consumer`) takes the buffer, compresses the
chunks (zstd, lz4 or none) and writes them. A chunk is written when it reaches ``chunk_size`` or
when its oldest message is ``flush_interval`` s old, so SIGKILL loses at most the messages of the
last ``flush_interval`` (plus the cache's backlog, normally under 50 ms); SIGINT/SIGTERM write
what the cache holds, then finish the file (summary, index) and metadata.yaml.

A topic is subscribed once a publisher of it appears in the graph (its type and QoS come from
the publishers: reliable if all of them are, transient-local if all of them are; history depth
``queue_depth``, the backlog DDS holds for the recorder), or at once with the type given in
``topic_types`` (``/topic=pkg/msg/Type``); a publisher of such a topic that offers another type
(DDS does not match it: nothing of it would be recorded) is reported as an error naming the
topic and both types. Drops are of two kinds, counted per topic and logged as they happen (at
most once a second): "lost before the recorder" (a gap in one publisher's sequence numbers,
:mod:`..recording.sequence_gaps`) and "dropped by the recorder's queue" (the cache was full).
Reports on /diagnostics at 1 Hz (WARN on drops, ERROR on a type mismatch or a failed write).
Bad input (one line, exit 2): an existing output directory without ``overwrite``, one
that cannot be created or written, a malformed or unknown type in ``topic_types``. A type found
in the graph with no installed definition is refused with one error and the other topics go on.
A write that fails (disk full) ends the recording with one error (exit 1): the file is cut at its
last complete chunk and finished there (:mod:`..recording.finalise`), so it opens as it is.
Parameters, QoS and diagnostics keys: docs/nodes.md ("recorder").
"""

from __future__ import annotations

import importlib
import sys
import time
from datetime import datetime
from pathlib import Path
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rcl_interfaces.msg import ParameterDescriptor, ParameterType
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import InvalidTopicNameException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.validate_full_topic_name import validate_full_topic_name

from ..core.parameters import Spec
from ..recording import bag_metadata
from ..recording.bag_writer import BagWriter
from ..recording.cache_consumer import CacheConsumer
from ..recording.errors import BagError
from ..recording.message_cache import MESSAGE_OVERHEAD_BYTES, CachedMessage, MessageCache
from ..recording.message_definitions import DefinitionSource, UnknownMessageType, split_type, type_hash
from ..recording.sequence_gaps import PublisherStreams
from .entry_point import run
from .interfaces import DEPTH, DIAGNOSTICS_TOPIC, RECORDER_NODE, TOPICS, diagnostic_array
from .recorder_intake import RawIntake
from .ros_params import StartupError, declare, help_text

NAME = RECORDER_NODE
DEFAULT_TOPICS = list(TOPICS)
SPECS = (
    Spec("output_dir", "", "bag directory; empty: bags/nlg_<YYYY_MM_DD-HH_MM_SS> under the working directory"),
    Spec("topics", DEFAULT_TOPICS, "topics to record (each once a publisher appears, or at once with topic_types)"),
    Spec("overwrite", False, "replace an existing output directory (only one holding nothing but a bag)"),
    Spec("compression", "zstd", "MCAP chunk compression", choices=("zstd", "lz4", "none")),
    Spec("chunk_size", 1048576, "chunk size (uncompressed) at which a chunk is closed", "bytes", 1024, 1 << 30),
    Spec("flush_interval", 1.0, "longest wait of a received message before it is in the file "
         "(what SIGKILL can lose)", "s", 0.01, 60.0),
    Spec("max_cache_size", 100 * 1024 * 1024, "bound of the memory the message cache between the subscriptions "
         "and the writer thread holds (messages received, not yet written: each its payload + 240 bytes); past it "
         "messages are dropped by the recorder's queue and counted", "bytes", 1024, 1 << 34),
    Spec("queue_depth", 10000, "KEEP_LAST history depth of each subscription: what DDS holds for the recorder "
         "while its executor is busy (depth / rate: 10 s at 1 kHz)", "messages", 1, 100000),
    Spec("discovery_period", 0.2, "period of the graph check for publishers (new topics, their count, their types)",
         "s", 0.01, 10.0),
)
TOPIC_TYPES_DESCRIPTION = ("/topic=pkg/msg/Type entries: subscribe at once with that type instead of waiting "
                           "for a publisher [-], any string array")
DIAGNOSTICS_PERIOD = 1.0  # s; also the throttle of the drop warnings
WRITER_PERIOD_MAX = 0.05  # s: the writer thread takes the cache at least this often
INTAKE_PERIOD = 0.005  # s: the intake thread takes every subscription's queue this often (5 messages at 1 kHz)
# s: a message waiting this long for the writer thread (which takes the cache every WRITER_PERIOD_MAX) is a
# writer stuck in a write or far behind: /diagnostics WARN (before, OK until the cache filled: minutes)
WRITER_STALL_S = 5.0


def writer_stalled(oldest_wait: float) -> bool:
    """Whether the cache's oldest message has waited so long that the writer is stuck or far behind."""
    return oldest_wait > WRITER_STALL_S


def default_output_dir(now: datetime | None = None) -> str:
    return str(Path("bags") / f"nlg_{(now or datetime.now()).strftime('%Y_%m_%d-%H_%M_%S')}")


def parse_topic_types(entries: list[str]) -> dict[str, str]:
    """``['/a=pkg/msg/T', ...]`` -> {'/a': 'pkg/msg/T'}; ValueError naming a bad entry."""
    mapping: dict[str, str] = {}
    for entry in entries:
        topic, sep, type_name = entry.partition("=")
        topic, type_name = topic.strip(), type_name.strip()
        if not sep or not topic.startswith("/") or not type_name:
            raise ValueError(f"topic_types entry {entry!r} is not /topic=pkg/msg/Type")
        mapping[topic] = type_name
    return mapping


def check_topic_name(key: str, name: str) -> None:
    """ValueError (one line naming the parameter) unless name is a valid absolute ROS topic name: rclpy
    would refuse it in the subscription (a traceback after the bag was made), or no publisher could have it."""
    try:
        validate_full_topic_name(name)
    except InvalidTopicNameException as exc:
        why = str(exc).splitlines()[0].removeprefix("Invalid topic name: ").rstrip(":")
        raise ValueError(f"{key} entry {name!r} is not a valid topic name ({why})") from None


def message_class(type_name: str) -> Any:
    """The Python class of a message type, or UnknownMessageType."""
    package, kind, name = split_type(type_name)
    try:
        return getattr(importlib.import_module(f"{package}.{kind}"), name)
    except (ImportError, AttributeError):
        raise UnknownMessageType(f"message type {type_name} is not installed (no Python module {package}.{kind} "
                                 f"with {name}); install or source the package {package}") from None


def _ns(duration: Any) -> int:
    return int(getattr(duration, "nanoseconds", 0))


def offered_qos(profile: QoSProfile) -> dict[str, Any]:
    """A publisher's QoS as rosbag2 stores it in metadata.yaml (version 9)."""
    def name(policy: Any) -> str:
        return str(policy.name).lower()

    return bag_metadata.qos_entry(
        history=name(profile.history), depth=profile.depth, reliability=name(profile.reliability),
        durability=name(profile.durability), deadline_ns=_ns(profile.deadline), lifespan_ns=_ns(profile.lifespan),
        liveliness=name(profile.liveliness), liveliness_lease_duration_ns=_ns(profile.liveliness_lease_duration),
        avoid_ros_namespace_conventions=profile.avoid_ros_namespace_conventions)


def gid_text(publisher: Any) -> str:
    """A publisher's endpoint gid as hex (the first 16 bytes: the DDS GUID)."""
    return bytes(getattr(publisher, "endpoint_gid", b"") or b"")[:16].hex()


class _Topic:
    def __init__(self, name: str, type_name: str) -> None:
        self.name, self.type_name = name, type_name
        # every received message's sequence number, in the callback before the cache: a message the
        # full cache drops is counted there, not again as a gap here
        self.streams = PublisherStreams()
        self.publishers: list[str] = []  # gids, from the graph every discovery_period
        self.mismatch = ""  # types offered by publishers DDS does not match with this subscription
        self.reported = (0, 0)  # (lost before, dropped by the queue) at the last warning


class RecorderNode(Node):
    def __init__(self) -> None:
        super().__init__(NAME)
        self.params = declare(self, SPECS)
        raw_types = self.declare_parameter(
            "topic_types", Parameter.Type.STRING_ARRAY,
            ParameterDescriptor(type=ParameterType.PARAMETER_STRING_ARRAY, description=TOPIC_TYPES_DESCRIPTION,
                                read_only=True)).value
        self.wanted = list(dict.fromkeys(self.params["topics"]))
        if not self.wanted or any(not t.startswith("/") for t in self.wanted):
            raise StartupError(f"topics must be a non-empty list of absolute topic names, got {self.wanted!r}")
        try:
            self.topic_types = parse_topic_types(list(raw_types or []))
            for key, names in (("topic_types", self.topic_types), ("topics", self.wanted)):
                for name in names:
                    check_topic_name(key, name)
        except ValueError as exc:
            raise StartupError(str(exc)) from None
        self.definitions = DefinitionSource()
        for topic, type_name in self.topic_types.items():  # refuse an unknown given type before creating the bag
            try:
                message_class(type_name)
                self.definitions.full_text(type_name)
            except UnknownMessageType as exc:
                raise StartupError(f"topic_types {topic}: {exc}") from None
        output = self.params["output_dir"] or default_output_dir()
        use_sim_time = bool(self.get_parameter("use_sim_time").value)
        try:
            self.bag = BagWriter(output, overwrite=self.params["overwrite"], compression=self.params["compression"],
                                 chunk_size=self.params["chunk_size"], flush_interval=self.params["flush_interval"],
                                 custom_data={"recorder": "nlg_sim_pkg recorder",
                                              "log_time": "sim (/clock)" if use_sim_time else "ros (system)"})
        except BagError as exc:
            raise StartupError(str(exc)) from None
        self.finished = False
        self.failed: str | None = None
        self.topics: dict[str, _Topic] = {}
        self.refused: dict[str, str] = {}  # topic -> why
        self._diag_pub = self.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC, DEPTH)
        self.cache = MessageCache(self.params["max_cache_size"], overhead=MESSAGE_OVERHEAD_BYTES)
        writer_period = max(0.005, min(WRITER_PERIOD_MAX, self.params["flush_interval"] / 4.0))
        self.writer = CacheConsumer(self.cache, self.bag, period=writer_period, on_error=self._fail)
        self.writer.start()
        self.intake = RawIntake(INTAKE_PERIOD)
        self.intake_errors: list[str] = []  # /diagnostics ERROR while any (a failed take or delivery)
        self.intake.on_error = self._intake_error
        self.intake.start()
        self._use_sim_time = use_sim_time
        steady = Clock(clock_type=ClockType.STEADY_TIME)  # not the sim clock: reports go on if /clock stops
        self.create_timer(self.params["discovery_period"], self._discover, clock=steady)
        self.create_timer(DIAGNOSTICS_PERIOD, self._publish_diagnostics, clock=steady)
        self._started = time.monotonic()
        for topic, type_name in self.topic_types.items():
            if topic in self.wanted:
                self._subscribe(topic, type_name, [])
        self.get_logger().info(
            f"recording {len(self.wanted)} topics to {self.bag.path} ({self.params['compression']}, flush every "
            f"{self.params['flush_interval']:g} s, cache {self.params['max_cache_size']} bytes, "
            f"log time {'sim' if use_sim_time else 'system'})")
        self._discover()

    # --- graph ------------------------------------------------------------------------------
    def _discover(self) -> None:
        if self.finished:
            return
        for state in self.topics.values():
            self._check_publishers(state, self.get_publishers_info_by_topic(state.name))
        pending = [t for t in self.wanted if t not in self.topics and t not in self.refused]
        if not pending:
            return
        graph = dict(self.get_topic_names_and_types())
        for topic in pending:
            if topic not in graph:
                continue
            publishers = self.get_publishers_info_by_topic(topic)
            if not publishers:
                continue  # type known from a subscriber only: wait for a publisher (its QoS)
            types = sorted({p.topic_type for p in publishers})
            if len(types) != 1:
                self._refuse(topic, f"publishers of {topic} disagree on its type ({', '.join(types)})")
                continue
            self._subscribe(topic, types[0], publishers)

    def _check_publishers(self, state: _Topic, publishers: list[Any]) -> None:
        """Follow a subscribed topic's publishers: their gids (the sequence streams), their types."""
        gids = [gid_text(p) for p in publishers if p.topic_type == state.type_name]
        if gids != state.publishers:
            departed = any(g not in gids for g in state.publishers)
            state.publishers = gids
            state.streams.prune(len(gids), departed=departed)
        others = sorted({p.topic_type for p in publishers if p.topic_type != state.type_name})
        mismatch = ", ".join(others)
        if mismatch != state.mismatch:
            state.mismatch = mismatch
            if mismatch:
                self.get_logger().error(
                    f"{state.name}: type mismatch: recording it as {state.type_name} (topic_types) but "
                    f"{len(publishers) - len(gids)} publisher(s) offer {mismatch}; DDS does not match them and "
                    f"nothing they publish is recorded: fix topic_types")

    def _refuse(self, topic: str, reason: str) -> None:
        self.refused[topic] = reason
        self.get_logger().error(f"not recording {topic}: {reason}")

    def _subscribe(self, topic: str, type_name: str, publishers: list[Any]) -> None:
        try:
            cls = message_class(type_name)
            definition = self.definitions.full_text(type_name)
        except UnknownMessageType as exc:
            self._refuse(topic, str(exc))
            return
        offered = [offered_qos(p.qos_profile) for p in publishers]
        reliable = all(p.qos_profile.reliability == ReliabilityPolicy.RELIABLE for p in publishers)
        transient = bool(publishers) and all(
            p.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for p in publishers)
        qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=self.params["queue_depth"],
                         reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL if transient else DurabilityPolicy.VOLATILE)
        hashes = {str(p.topic_type_hash) for p in publishers if getattr(p, "topic_type_hash", None) is not None}
        hashes.discard("INVALID")
        digest = hashes.pop() if len(hashes) == 1 else type_hash(type_name)
        try:
            self.writer.add_topic(topic, type_name, definition, offered_qos_profiles=offered, type_hash=digest)
        except BagError as exc:
            self._fail(str(exc))
            return
        state = _Topic(topic, type_name)
        self.topics[topic] = state
        self._check_publishers(state, publishers)
        push, now, cache, account = self.cache.push, self.get_clock().now, self.cache, state.streams.add
        sim_time = self._use_sim_time

        def deliver(data: bytes, info: dict[str, Any], topic: str = topic) -> None:
            # per message, on the intake thread: a time stamp, the sequence check and an append
            # (compression and writes: the writer thread). Log time: the DDS reception time (system
            # clock, as the node clock without sim time), or the sim clock when the poll takes it
            received = int(info.get("received_timestamp") or 0)
            log_time = now().nanoseconds if sim_time or not received else received
            if not cache.flushing:
                sequence = int(info.get("publication_sequence_number") or 0)
                account(sequence)
                push(CachedMessage(topic, data, log_time, int(info.get("source_timestamp") or log_time), sequence))

        self.intake.subscribe(self, cls, topic, qos, deliver)
        self.get_logger().info(f"recording {topic} [{type_name}] ({'reliable' if reliable else 'best effort'}, "
                               f"depth {self.params['queue_depth']}, {len(publishers)} publisher(s))")

    def _fail(self, reason: str) -> None:
        """A failed write (from the writer thread): one error, then the node ends (exit 1). It touches only
        ``failed``, ``finished`` and the logger: the executor owns the rest (publishing the report here
        iterated ``topics`` while the executor could add one, and the RuntimeError left ``finished`` False);
        the final ERROR report goes out from :meth:`close_bag`, on the main thread."""
        self.finished = True
        if self.failed is None:
            self.failed = reason
            self.get_logger().error(reason)

    def _intake_error(self, reason: str) -> None:
        """A take or a delivery failed (from the intake thread): one error line, /diagnostics ERROR from now on."""
        self.intake_errors.append(reason)
        self.get_logger().error(reason)

    # --- reports ----------------------------------------------------------------------------
    def drops(self) -> tuple[int, int]:
        """(lost before the recorder, dropped by the recorder's queue: the full cache's, and those a writer
        that did not finish in time at the end left unwritten), all topics."""
        return (sum(t.streams.gaps for t in self.topics.values()), self.cache.total_dropped() + self.writer.abandoned)

    def _warn_new_drops(self, queue_drops: dict[str, int]) -> None:
        """Log the drops since the last report, per topic (called at 1 Hz: the throttle)."""
        for state in self.topics.values():
            now = (state.streams.gaps, queue_drops.get(state.name, 0))
            if now == state.reported:
                continue
            lost, dropped = now[0] - state.reported[0], now[1] - state.reported[1]
            state.reported = now
            parts = []
            if lost:
                parts.append(f"{lost} lost before the recorder (gaps in the publishers' sequence numbers: "
                             f"{state.streams.describe()}; DDS did not deliver them: a publisher's history or "
                             "the recorder's queue_depth overflowed while it waited for the CPU, or a best-effort "
                             "sample was lost)")
            if dropped:
                parts.append(f"{dropped} dropped by the recorder's queue (the cache of max_cache_size = "
                             f"{self.cache.max_bytes} bytes was full: the writer thread did not keep up)")
            self.get_logger().warning(f"{state.name}: " + "; ".join(parts)
                                      + f" (so far {now[0]} lost before the recorder, {now[1]} dropped by its queue)")

    def _publish_diagnostics(self) -> None:
        totals = self.bag.totals
        queue_drops = self.cache.dropped_per_topic()
        self._warn_new_drops(queue_drops)
        waiting = [t for t in self.wanted if t not in self.topics and t not in self.refused]
        lost, dropped = self.drops()
        mismatched = {t.name: t for t in self.topics.values() if t.mismatch}
        writer_wait = self.cache.oldest_wait()
        if self.failed is not None:
            level, message = DiagnosticStatus.ERROR, self.failed
        elif self.intake_errors:
            level, message = DiagnosticStatus.ERROR, "; ".join(self.intake_errors)
        elif mismatched:
            level, message = DiagnosticStatus.ERROR, "; ".join(
                f"type mismatch on {t.name}: expected {t.type_name}, offered {t.mismatch}" for t in mismatched.values())
        elif self.refused:
            level, message = DiagnosticStatus.WARN, f"not recording {', '.join(sorted(self.refused))}"
        elif writer_stalled(writer_wait):
            level, message = DiagnosticStatus.WARN, (f"the writer thread has not taken the cache for {writer_wait:.1f} s "
                                                     "(a write blocks, or it cannot keep up): nothing is written")
        elif lost or dropped:
            level, message = DiagnosticStatus.WARN, (f"{lost} messages lost before the recorder, {dropped} dropped "
                                                     "by the recorder's queue")
        else:
            level, message = DiagnosticStatus.OK, "recording"
        values = {
            "output": str(self.bag.path), "messages_written": str(totals.flushed_messages),
            "messages_received": str(totals.messages), "bytes_written": str(totals.file_bytes),
            "payload_bytes": str(totals.payload_bytes), "chunks": str(totals.chunks), "drops": str(lost + dropped),
            "lost_before_recorder": str(lost), "dropped_by_queue": str(dropped),
            "cache_bytes": str(self.cache.backlog_bytes()), "cache_peak_bytes": str(self.cache.peak_bytes),
            "writer_wait_s": f"{writer_wait:.3f}",
            "elapsed_s": f"{time.monotonic() - self._started:.3f}",
            "topics_recording": ",".join(self.topics), "topics_waiting": ",".join(waiting),
            "topics_refused": ",".join(sorted(self.refused)),
            **{f"count {t.name}": str(totals.per_topic.get(t.name, 0)) for t in self.topics.values()},
            **{f"publishers {t.name}": ",".join(t.publishers) for t in self.topics.values()},
            **{f"type_mismatch {t.name}": f"expected {t.type_name}, offered {t.mismatch}"
               for t in mismatched.values()},
            **{f"drops {t.name}": (f"{t.streams.gaps} lost before the recorder "
                                   f"({t.streams.describe()}), "
                                   f"{queue_drops.get(t.name, 0)} dropped by the recorder's queue")
               for t in self.topics.values() if t.streams.gaps or queue_drops.get(t.name, 0)},
        }
        msg = diagnostic_array(NAME, "bag", level, message, values, self.get_clock().now().to_msg())
        try:
            self._diag_pub.publish(msg)
        except Exception:  # context already shut down (final report at exit)
            pass

    def close_bag(self) -> None:
        """Write what the cache holds, finish the file and metadata.yaml (SIGINT/SIGTERM/end), and
        say what is in it."""
        if self.bag.closed:
            return
        self.intake.stop()  # takes what DDS already holds for the recorder, then no more messages
        if not self.writer.stop():
            print(f"{NAME}: error: the writer thread did not finish in time: {self.writer.abandoned} messages it "
                  "had not written are dropped (counted by the recorder's queue); closing the bag with the rest",
                  file=sys.stderr)
        if self.writer.alive:  # a write hangs in the OS: closing would write into the same file beside it
            self.failed = self.failed or "the recorder's writer thread hangs in a write"
            print(f"{NAME}: error: the writer thread hangs in a write; {self.bag.path} is left unfinished "
                  f"(nlg-bag recover {self.bag.directory} rebuilds its end)", file=sys.stderr, flush=True)
            return
        if self.failed is not None:  # the writer thread's failure, reported from this thread (see _fail)
            self._publish_diagnostics()
        lost, dropped = self.drops()
        self.bag.custom_data["messages_dropped"] = str(lost + dropped)
        self.bag.custom_data["messages_lost_before_recorder"] = str(lost)
        self.bag.custom_data["messages_dropped_by_queue"] = str(dropped)
        self.bag.custom_data["cache_peak_bytes"] = str(self.cache.peak_bytes)
        try:
            totals = self.bag.close()
        except BagError as exc:
            self.failed = self.failed or str(exc)
            print(f"{NAME}: error: {exc}", file=sys.stderr)
            totals = self.bag.totals
        line = (f"{NAME}: {totals.flushed_messages} messages on {len(self.topics)} topics, "
                f"{totals.file_bytes / 1e6:.3f} MB in {self.bag.path} ({lost + dropped} dropped: {lost} lost before "
                f"the recorder, {dropped} by the recorder's queue)")
        print(line, file=sys.stderr, flush=True)

    def finish(self) -> None:
        """The recorder's last work at its end (entry_point.run, before the bounded teardown): the bag."""
        self.close_bag()

    def destroy_node(self) -> None:
        self.close_bag()
        super().destroy_node()


def main(args: list[str] | None = None) -> int:
    summary = __doc__.strip().splitlines()[0]
    extra = f"\n  topic_types (default []): {TOPIC_TYPES_DESCRIPTION}"
    # exit code 1 when the recording failed (self.failed: a full disk), see entry_point.run
    return run(NAME, RecorderNode, help_text(NAME, summary, SPECS) + extra, args, events_executor=False)


if __name__ == "__main__":
    sys.exit(main())
