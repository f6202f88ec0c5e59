"""`phri record OUT_BAG [TOPIC...]`: live topics into a rosbag2 bag, without a ROS install.

Records serialized messages as they arrive (rclpy raw subscriptions: nothing is
deserialized), logged at their receive time by the node's clock, into MCAP / CDR with each
connection's offered QoS, as `ros2 bag record` would. A named topic of the contract is
subscribed at once, by the type the contract fixes, so a
driver started after the recorder loses nothing to the recorder's discovery; its bag
connection is made at its first message, with the QoS its publishers offer. Other topics are
looked up by type as they appear on the graph, so one started before the nodes records them all.

The bag is written beside its target as `.NAME.partial/` and renamed to NAME only when it
is complete, metadata last: a recording that was killed or lost power never looks
complete, and `phri play` still plays it up to its last complete message (chunks go to
disk every `FLUSH_PERIOD`, so a power loss costs at most that much).
"""
import importlib
import shutil
import signal
import sys
import time
from io import StringIO
from pathlib import Path

from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
from rosbags.rosbag2 import StoragePlugin, Writer
from ruamel.yaml import YAML

from msg_conventions import names
from phri_tools.bagio import TYPESTORE, BagError

RECORD_DEPTH = 1000       # a reader queue that absorbs a second of bursts at 500 Hz x 2 topics
DISCOVERY_PERIOD = 0.5    # s between looks at the graph for new topics
FLUSH_PERIOD = 1.0        # s between chunks written to disk
STATUS_PERIOD = 0.5       # s between redraws of the status line on a terminal
STATUS_LOG_PERIOD = 10.0  # s between status lines when stderr is not a terminal
MCAP_MESSAGE_OVERHEAD = 31   # bytes of an MCAP message record besides the message itself


def partial_path(target: Path) -> Path:
    """Where the recording of `target` lives until it is complete."""
    return target.parent / f'.{target.name}.partial'


def parse_size(text: str) -> int:
    """'500M', '2G', '1500000' -> bytes."""
    units = {'K': 1 << 10, 'M': 1 << 20, 'G': 1 << 30}
    text = text.strip().upper().removesuffix('B')
    try:
        if text and text[-1] in units:
            value = float(text[:-1]) * units[text[-1]]
        else:
            value = float(text)
    except ValueError as exc:
        raise BagError(f'--max-size {text!r}: expected bytes, e.g. 500M or 2G') from exc
    if value <= 0:
        raise BagError('--max-size must be positive')
    return int(value)


def human_size(n: float) -> str:
    for unit in ('B', 'KiB', 'MiB', 'GiB'):
        if n < 1024 or unit == 'GiB':
            return f'{n:.0f} {unit}' if unit == 'B' else f'{n:.1f} {unit}'
        n /= 1024
    return f'{n:.1f} GiB'


# ---------------------------------------------------------------- QoS, rclpy <-> rosbags
def _qos_time(duration) -> QosTime:
    ns = duration.nanoseconds
    return QosTime(sec=ns // 1_000_000_000, nsec=ns % 1_000_000_000)


def offered_qos(profile) -> Qos:
    """An rclpy publisher's QoS (from the graph) as rosbag2 records it."""
    return Qos(
        history=QosHistory(int(profile.history)), depth=int(profile.depth),
        reliability=QosReliability(int(profile.reliability)),
        durability=QosDurability(int(profile.durability)),
        deadline=_qos_time(profile.deadline), lifespan=_qos_time(profile.lifespan),
        liveliness=QosLiveliness(int(profile.liveliness)),
        liveliness_lease_duration=_qos_time(profile.liveliness_lease_duration),
        avoid_ros_namespace_conventions=bool(profile.avoid_ros_namespace_conventions))


def recording_qos(offered: list):
    """The subscription that matches every publisher and loses nothing it can keep: reliable
    (and transient local) only if all publishers offer it, as `ros2 bag record` does."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    reliable = bool(offered) and all(q.reliability == QosReliability.RELIABLE for q in offered)
    latched = bool(offered) and all(q.durability == QosDurability.TRANSIENT_LOCAL for q in offered)
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=RECORD_DEPTH,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)


def message_class(msgtype: str):
    """'sensor_msgs/msg/JointState' -> its rclpy class, or None where not installed."""
    package, kind, name = msgtype.split('/')
    try:
        return getattr(importlib.import_module(f'{package}.{kind}'), name)
    except (ImportError, AttributeError):
        return None


# ---------------------------------------------------------------- the bag on disk
class SegmentedBag:
    """A rosbag2 bag written as one or more MCAP files (`NAME_0.mcap`, `NAME_1.mcap`, ...),
    under the partial path until `close` renames it into place."""

    def __init__(self, target):
        self.target = Path(target)
        self.partial = partial_path(self.target)
        if self.target.exists():
            raise BagError(f'{self.target}: already exists; choose a new output path')
        if self.partial.exists():
            raise BagError(f'{self.partial}: an earlier recording that did not finish; play it '
                           f'(`phri play {self.partial}`) or remove it')
        self.partial.mkdir(parents=True)
        self.topics: dict[str, tuple[str, list]] = {}      # topic -> (msgtype, offered QoS)
        self.closed_segments: list[Path] = []
        self.writer = None
        self.connections: dict[str, object] = {}
        self.segment_bytes = 0
        self.total_bytes = 0
        self.counts: dict[str, int] = {}
        self._open_segment()

    def _open_segment(self):
        path = self.partial / f'{self.target.name}_{len(self.closed_segments)}'
        self.writer = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
        self.writer.open()
        self.connections = {}
        for topic, (msgtype, qos) in self.topics.items():
            self._connect(topic, msgtype, qos)
        self.segment_bytes = 0
        self.segment_started = time.monotonic()

    def _connect(self, topic, msgtype, qos):
        self.connections[topic] = self.writer.add_connection(topic, msgtype, typestore=TYPESTORE,
                                                             offered_qos_profiles=qos)

    def add_topic(self, topic: str, msgtype: str, qos: list):
        self.topics[topic] = (msgtype, qos)
        self.counts[topic] = 0
        self._connect(topic, msgtype, qos)

    def write(self, topic: str, log_time_ns: int, raw: bytes):
        self.writer.write(self.connections[topic], log_time_ns, raw)
        self.counts[topic] += 1
        size = len(raw) + MCAP_MESSAGE_OVERHEAD
        self.segment_bytes += size
        self.total_bytes += size

    def flush(self):
        """Put the pending chunk on disk (rosbags keeps up to 1 MiB in memory otherwise)."""
        storage = self.writer.storage
        if storage.chunk.msgs:
            storage.close_chunk()
        storage.bio.flush()

    def split(self):
        self.writer.close()
        self.closed_segments.append(self.writer.path)
        self._open_segment()

    def close(self) -> Path:
        """Close the last file, write metadata.yaml, rename into place; returns the target."""
        self.writer.close()
        self.closed_segments.append(self.writer.path)
        self.writer = None
        infos = []
        for segment in self.closed_segments:
            infos.append(YAML(typ='safe').load((segment / 'metadata.yaml').read_text())
                         ['rosbag2_bagfile_information'])
            (segment / f'{segment.name}.mcap').rename(self.partial / f'{segment.name}.mcap')
            shutil.rmtree(segment)
        text = StringIO()
        yaml = YAML(typ='safe')
        yaml.default_flow_style = False
        yaml.dump({'rosbag2_bagfile_information': merged_metadata(infos)}, text)
        tmp = self.partial / 'metadata.yaml.tmp'
        tmp.write_text(text.getvalue())
        tmp.replace(self.partial / 'metadata.yaml')
        self.partial.rename(self.target)
        return self.target

    def abort(self):
        """Leave what was written in the partial path, for `phri play` to salvage."""
        if self.writer is not None:
            self.writer.abort()
            self.writer = None


def merged_metadata(infos: list[dict]) -> dict:
    """One rosbag2 metadata of several files, each described by rosbags' metadata of it."""
    out = dict(infos[0])
    files = [f for info in infos for f in info['files']]
    with_messages = [f for f in files if f['message_count']]
    if with_messages:
        start = min(f['starting_time']['nanoseconds_since_epoch'] for f in with_messages)
        end = max(f['starting_time']['nanoseconds_since_epoch'] + f['duration']['nanoseconds']
                  for f in with_messages)
    else:
        start = end = infos[0]['starting_time']['nanoseconds_since_epoch']
    topics: dict[str, dict] = {}
    for info in infos:
        for entry in info['topics_with_message_count']:
            name = entry['topic_metadata']['name']
            if name in topics:
                topics[name]['message_count'] += entry['message_count']
            else:
                topics[name] = {'topic_metadata': entry['topic_metadata'],
                                'message_count': entry['message_count']}
    out.update({
        'relative_file_paths': [f['path'] for f in files],
        'files': files,
        'starting_time': {'nanoseconds_since_epoch': start},
        'duration': {'nanoseconds': end - start},
        'message_count': sum(f['message_count'] for f in files),
        'topics_with_message_count': list(topics.values()),
    })
    return out


# ---------------------------------------------------------------- the node
class Recorder:
    """Subscribes to the chosen topics as they appear and writes what arrives to the bag."""

    def __init__(self, node, bag: SegmentedBag, topics: list[str], namespace: str, say=print):
        self.node, self.bag, self.say = node, bag, say
        self.wanted = set(topics)                  # empty: everything under `namespace`
        self.prefix = namespace.rstrip('/') + '/'
        self.subscriptions = {}
        self.refused: set[str] = set()
        self.at_once: set[str] = set()         # subscribed before their first message came
        for topic, msgtype in self.contract_topics().items():
            self._subscribe_at_once(topic, msgtype)
        self.discover()
        self.discovery_timer = node.create_timer(DISCOVERY_PERIOD, self.discover)

    def chosen(self, topic: str) -> bool:
        if self.wanted:
            return topic in self.wanted
        return topic.startswith(self.prefix) or topic == names.DIAGNOSTICS

    def contract_topics(self) -> dict[str, str]:
        """The named topics whose type the contract fixes: topic -> type. (Not by default: a
        subscription to each of the contract's topics would make every spin of the executor
        dearer, and at 1500 messages a second the recorder falls behind.)"""
        if not self.wanted:
            return {}
        fixed = {names.DIAGNOSTICS: names.TOPIC_TYPES[names.DIAGNOSTICS]}
        fixed.update({self.prefix + t: kind for t, kind in names.TOPIC_TYPES.items() if not t.startswith('/')})
        return {topic: kind for topic, kind in fixed.items() if self.chosen(topic)}

    def _subscribe_at_once(self, topic: str, msgtype: str):
        """Subscribed before any publisher shows, as the contract's publishers offer (RELIABLE,
        VOLATILE); the connection is added at the first message, with the QoS offered then.
        Each publisher matched is said: from then on nothing it sends is lost to discovery."""
        from rclpy.event_handler import SubscriptionEventCallbacks

        from msg_conventions.ros import contract_qos
        cls = message_class(msgtype)
        if cls is None:
            return                  # looked up on the graph instead, and refused there with the reason
        clock, bag, node = self.node.get_clock(), self.bag, self.node
        contract = offered_qos(contract_qos())

        def on_message(raw, topic=topic):
            if topic not in bag.topics:
                offered = [offered_qos(i.qos_profile) for i in node.get_publishers_info_by_topic(topic)]
                bag.add_topic(topic, msgtype, offered or [contract])
            bag.write(topic, clock.now().nanoseconds, raw)

        def on_matched(info, topic=topic):
            if info.current_count_change > 0:
                self.say(f'{topic}: a publisher matched ({info.current_count} now)')

        self.subscriptions[topic] = self.node.create_subscription(
            cls, topic, on_message, recording_qos([contract]), raw=True,
            event_callbacks=SubscriptionEventCallbacks(matched=on_matched))
        self.at_once.add(topic)
        self.say(f'recording {topic} ({msgtype})')

    def discover(self):
        for topic, types in self.node.get_topic_names_and_types():
            if topic in self.at_once and topic not in self.bag.topics and self._best_effort(topic):
                # a publisher off the contract, which a reliable subscription does not match
                self.node.destroy_subscription(self.subscriptions.pop(topic))
                self.at_once.discard(topic)
            if topic in self.subscriptions or topic in self.refused or not self.chosen(topic):
                continue
            reason = self._subscribe(topic, types)
            if reason:
                self.refused.add(topic)
                self.say(f'not recording {topic}: {reason}', file=sys.stderr)

    def _best_effort(self, topic: str) -> bool:
        return any(offered_qos(i.qos_profile).reliability == QosReliability.BEST_EFFORT
                   for i in self.node.get_publishers_info_by_topic(topic))

    def _subscribe(self, topic: str, types: list[str]) -> str:
        if len(types) != 1:
            return f'it carries {len(types)} types ({", ".join(types)})'
        msgtype = types[0]
        cls = message_class(msgtype)
        if cls is None:
            return f'its type {msgtype} is not installed here'
        if msgtype not in TYPESTORE.fielddefs:
            return f'its type {msgtype} has no definition in the bag type store'
        offered = [offered_qos(info.qos_profile) for info in self.node.get_publishers_info_by_topic(topic)]
        if not offered:
            return ''         # only subscribers so far: look again when a publisher appears
        self.bag.add_topic(topic, msgtype, offered)
        clock = self.node.get_clock()
        write = self.bag.write

        def on_message(raw, topic=topic):
            write(topic, clock.now().nanoseconds, raw)

        self.subscriptions[topic] = self.node.create_subscription(
            cls, topic, on_message, recording_qos(offered), raw=True)
        self.say(f'recording {topic} ({msgtype})')
        return ''


class Status:
    """The live line: elapsed time, topics, messages, rate, size."""

    def __init__(self, bag: SegmentedBag, stream=None):
        self.bag = bag
        self.stream = stream or sys.stderr
        self.terminal = self.stream.isatty()
        self.started = self._then = time.monotonic()
        self._count = 0
        self._drawn = 0.0
        self._width = 0

    def line(self, now: float) -> str:
        count = sum(self.bag.counts.values())
        rate = (count - self._count) / max(now - self._then, 1e-9)
        self._then, self._count = now, count
        files = len(self.bag.closed_segments) + 1
        return (f'{now - self.started:7.1f} s  {len(self.bag.topics)} topics  {count} messages  '
                f'{rate:6.0f} msg/s  {human_size(self.bag.total_bytes)}'
                + (f'  {files} files' if files > 1 else ''))

    def tick(self):
        now = time.monotonic()
        if now - self._drawn < (STATUS_PERIOD if self.terminal else STATUS_LOG_PERIOD):
            return
        self._drawn = now
        line = self.line(now)
        if self.terminal:
            self.stream.write('\r' + line.ljust(self._width))
            self._width = len(line)
        else:
            self.stream.write(line + '\n')
        self.stream.flush()

    def close(self):
        if self.terminal and self._width:
            self.stream.write('\n')
            self.stream.flush()


def summary(bag: SegmentedBag, target: Path, seconds: float) -> str:
    count = sum(bag.counts.values())
    lines = [f'{target}: {count} messages of {len(bag.topics)} topics in {seconds:.1f} s, '
             f'{len(bag.closed_segments)} file(s), {human_size(bag.total_bytes)}']
    width = max((len(t) for t in bag.topics), default=0) + 2
    for topic, (msgtype, _) in sorted(bag.topics.items()):
        lines.append(f'  {topic:<{width}}{bag.counts[topic]:>9}  {msgtype}')
    return '\n'.join(lines)


def _drain(executor, bag: SegmentedBag, limit_s: float = 5.0):
    """Write what the subscriptions hold already (delivered and acknowledged before the
    Ctrl-C): spin until a slice passes without a message, or `limit_s`."""
    deadline = time.monotonic() + limit_s
    while time.monotonic() < deadline:
        before = sum(bag.counts.values())
        executor.spin_once(timeout_sec=0.02)
        if sum(bag.counts.values()) == before:
            return


def resolve_topic(topic: str, namespace: str) -> str:
    return topic if topic.startswith('/') else f'{namespace.rstrip("/")}/{topic}'


# ---------------------------------------------------------------- phri record
def add_arguments(parser):
    parser.add_argument('out_bag', help='the bag directory to write (must not exist)')
    parser.add_argument('topics', nargs='*', metavar='TOPIC',
                        help='topics to record, relative ones under --namespace (default: every '
                             'topic under the namespace, plus /diagnostics)')
    parser.add_argument('--namespace', default=names.NAMESPACE,
                        help='the chain\'s namespace (default: %(default)s)')
    parser.add_argument('--duration', type=float, default=None, metavar='S',
                        help='stop after S seconds (with --split: start a new file every S seconds)')
    parser.add_argument('--max-size', default=None, metavar='SIZE',
                        help='stop at SIZE bytes, e.g. 500M (with --split: a new file every SIZE)')
    parser.add_argument('--split', action='store_true',
                        help='with --duration / --max-size: split into files and keep recording '
                             'until Ctrl-C')


def run(args) -> int:
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions

    limit_bytes = parse_size(args.max_size) if args.max_size else None
    if args.duration is not None and args.duration <= 0:
        raise BagError('--duration must be positive')
    if args.split and args.duration is None and limit_bytes is None:
        raise BagError('--split needs --duration or --max-size')
    target = Path(args.out_bag.rstrip('/'))
    topics = [resolve_topic(t, args.namespace) for t in args.topics]

    stop = []
    def request_stop(signum, frame):   # noqa: E306  (checked by the loop; nothing half-written)
        stop.append(signum)
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, request_stop)

    bag = SegmentedBag(target)
    context = rclpy.Context()
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node('phri_record', context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    finished = False
    try:
        chosen = ' '.join(topics) if topics else f'every topic under {args.namespace}, {names.DIAGNOSTICS}'
        print(f'recording to {target} ({chosen}); Ctrl-C to stop', flush=True)
        recorder = Recorder(node, bag, topics, args.namespace,
                            say=lambda *a, **k: print(*a, **k, flush=True))
        status = Status(bag)
        started = flushed = time.monotonic()
        while not stop:
            executor.spin_once(timeout_sec=0.05)
            now = time.monotonic()
            if now - flushed >= FLUSH_PERIOD:
                bag.flush()
                flushed = now
            status.tick()
            full = ((args.duration is not None and now - bag.segment_started >= args.duration)
                    or (limit_bytes is not None and bag.segment_bytes >= limit_bytes))
            if full and args.split:
                bag.split()
            elif full:
                break
        recorder.discovery_timer.cancel()
        _drain(executor, bag)
        status.close()
        del recorder
        node.destroy_node()
        path = bag.close()
        finished = True
        print(summary(bag, path, time.monotonic() - started), flush=True)
    finally:
        if not finished:
            bag.abort()
        executor.shutdown()
        rclpy.try_shutdown(context=context)
    return 0
