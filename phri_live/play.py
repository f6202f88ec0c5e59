"""`phri play BAG`: republish a bag's messages with their recorded timing and QoS, in order.

Messages go out as the serialized bytes the bag holds (nothing is deserialized on the
way), at their log times scaled by `--rate`, on publishers with each topic's recorded QoS.
`--clock` publishes `/clock` with the bag's time, `CLOCK_LEAD` before each message and at
`CLOCK_RATE` in between, so a node with `use_sim_time:=true` reads a recorded stamp
against the time it was recorded: the checks on stamp age hold on replay as they did live.

A complete bag is read with `rosbags` while it plays, chunk by chunk, so the first message
goes out as soon as the publishers are matched, whatever the bag's size; a recording cut
short (no metadata.yaml, or an MCAP file without its summary) is salvaged up to its last
complete message (`phri_tools.salvage`), with a line saying so. A bag from another gripper
than `--gripper` (its joint_states name other joints) is a one-line error before anything is
published; a corrupt one stops the play where the damage begins, with a one-line error
saying how much was played.
"""
import signal
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from rosbags.interfaces import QosDurability, QosHistory, QosLiveliness, QosReliability
from rosbags.rosbag2 import Reader
from rosbags.rosbag2.errors import ReaderError

from gripper_model.description import load_description
from msg_conventions import names
from phri_tools.bagio import TYPESTORE, BagError
from phri_tools.salvage import SalvageError, salvage

from .record import message_class

CLOCK_RATE = 100.0          # Hz of /clock between messages
CLOCK_LEAD = 0.001          # s by which a message's /clock precedes it
DEFAULT_DEPTH = names.QOS_DEPTH   # where a bag records no history depth (`ros2 bag record` never does)
PROGRESS_PERIOD = 0.2       # s between redraws of the progress line


@dataclass
class Topic:
    name: str
    msgtype: str
    qos: list          # rosbags Qos, as recorded
    count: int


@dataclass
class OpenedBag:
    path: Path
    topics: dict            # name -> Topic
    messages: object        # callable: (topics) -> iterator of (topic, log time ns, bytes), in order
    duration_ns: int
    note: str = ''          # what was salvaged, for a bag cut short


def _mcap_files(path: Path) -> list[Path]:
    if path.is_file():
        return [path]
    def segment_key(p):      # noqa: E306  NAME_10 after NAME_9
        stem = p.stem.rsplit('_', 1)
        return (int(stem[1]) if len(stem) == 2 and stem[1].isdigit() else -1, str(p))
    return sorted(path.rglob('*.mcap'), key=segment_key)


def _open_complete(path: Path) -> OpenedBag:
    try:
        reader = Reader(path)
        reader.open()
    except ReaderError:
        raise
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise ReaderError(str(exc)) from exc
    topics = {}
    for c in reader.connections:
        known = topics.get(c.topic)
        topics[c.topic] = Topic(c.topic, c.msgtype, c.ext.offered_qos_profiles,
                                c.msgcount + (known.count if known else 0))
    duration = reader.duration if reader.message_count else 0
    reader.close()

    def messages(selected):
        with Reader(path) as r:
            conns = [c for c in r.connections if c.topic in selected]
            try:
                for conn, log_time, raw in r.messages(connections=conns) if conns else ():
                    yield conn.topic, log_time, raw
            except Exception as exc:      # rosbags and its codecs raise many types on bad bytes
                raise BagError(f'{path}: corrupt: {type(exc).__name__}: {exc}') from exc
    return OpenedBag(path, topics, messages, duration)


def _open_salvaged(path: Path, why: str) -> OpenedBag:
    files = _mcap_files(path)
    if not files:
        raise BagError(f'{path}: not a bag ({why}, and no .mcap file in it)')
    rows, topics, notes = [], {}, []
    for file in files:
        try:
            part = salvage(file)
        except (SalvageError, OSError) as exc:
            raise BagError(f'{path}: not a readable bag: {exc}') from exc
        for cid, log_time, raw in part.messages:
            channel = part.channels.get(cid)
            if channel is None:
                continue
            topic = topics.setdefault(channel.topic, Topic(channel.topic, channel.msgtype, channel.qos, 0))
            topic.count += 1
            rows.append((channel.topic, log_time, raw))
        if not part.complete:
            notes.append(f'{file.name}: {part.reason}')
    rows.sort(key=lambda row: row[1])      # stable: equal times keep their file order
    note = (f'{path}: {why}; playing the {len(rows)} complete messages it holds'
            + (f' ({"; ".join(notes)})' if notes else ''))

    def messages(selected):
        return (row for row in rows if row[0] in selected)
    duration = rows[-1][1] - rows[0][1] if rows else 0
    return OpenedBag(path, topics, messages, duration, note)


def open_bag(path) -> OpenedBag:
    """A bag to play: complete, or as much of one cut short as can be read."""
    path = Path(path)
    if not path.exists():
        raise BagError(f'{path}: no such bag')
    if path.is_dir() and (path / 'metadata.yaml').exists():
        try:
            return _open_complete(path)
        except ReaderError as exc:
            return _open_salvaged(path, f'the rosbags reader refuses it ({exc})')
    if path.is_dir():
        return _open_salvaged(path, 'it has no metadata.yaml (a recording that did not finish)')
    return _open_salvaged(path, 'a bare MCAP file')


def check_gripper(bag: OpenedBag, description, topics) -> None:
    """Refuse a bag whose joint_states name other joints than the gripper's."""
    js = names.bag_topic(names.JOINT_STATES)
    if js not in topics:
        return
    first = next(iter(bag.messages({js})), None)
    if first is None:
        return
    try:
        msg = TYPESTORE.deserialize_cdr(first[2], bag.topics[js].msgtype)
    except Exception as exc:      # rosbags raises several types for bad CDR
        raise BagError(f'{bag.path}: corrupt: its first {js} message does not decode ({exc})') from exc
    ours = set(names.joint_names(description.n_fingers))
    measured = {n for n in ours if n.split('_')[1] in description.measured_joints}
    theirs = set(msg.name)
    if not theirs <= ours or not measured <= theirs:
        raise BagError(f'{bag.path}: recorded from another gripper than {description.name}: its '
                       f'{js} names {sorted(theirs)} (pass that gripper with --gripper)')


def playback_qos(recorded: list):
    """The recorded offered QoS as an rclpy profile; history and depth where the graph did
    not report them (it never does) are the contract's KEEP_LAST 10."""
    from rclpy.duration import Duration
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, LivelinessPolicy, QoSProfile, ReliabilityPolicy
    if not recorded:
        return QoSProfile(depth=DEFAULT_DEPTH)
    q = recorded[0]
    known_history = q.history in (QosHistory.KEEP_LAST, QosHistory.KEEP_ALL) and q.depth > 0
    def duration(t):     # noqa: E306
        return Duration(nanoseconds=t.sec * 1_000_000_000 + t.nsec)
    profile = QoSProfile(
        history=HistoryPolicy(q.history.value) if known_history else HistoryPolicy.KEEP_LAST,
        depth=q.depth if known_history else DEFAULT_DEPTH,
        reliability=(ReliabilityPolicy.BEST_EFFORT if q.reliability == QosReliability.BEST_EFFORT
                     else ReliabilityPolicy.RELIABLE),
        durability=(DurabilityPolicy.TRANSIENT_LOCAL if q.durability == QosDurability.TRANSIENT_LOCAL
                    else DurabilityPolicy.VOLATILE),
        liveliness=(LivelinessPolicy.MANUAL_BY_TOPIC if q.liveliness == QosLiveliness.MANUAL_BY_TOPIC
                    else LivelinessPolicy.AUTOMATIC))
    for name in ('deadline', 'lifespan', 'liveliness_lease_duration'):
        t = getattr(q, name)
        if t.sec or t.nsec:
            setattr(profile, name, duration(t))
    return profile


class ProgressLine:
    def __init__(self, total_messages: int, span_s: float, stream=None):
        self.total, self.span = total_messages, span_s
        self.stream = stream or sys.stderr
        self.enabled = self.stream.isatty()
        self._drawn, self._width = 0.0, 0

    def update(self, sent: int, bag_seconds: float, loop: int):
        now = time.monotonic()
        if not self.enabled or now - self._drawn < PROGRESS_PERIOD:
            return
        self._drawn = now
        line = (f'{bag_seconds:8.1f} / {self.span:.1f} s  {sent} / {self.total} messages'
                + (f'  loop {loop}' if loop > 1 else ''))
        self.stream.write('\r' + line.ljust(self._width))
        self.stream.flush()
        self._width = len(line)

    def close(self):
        if self.enabled and self._width:
            self.stream.write('\n')
            self.stream.flush()


# ---------------------------------------------------------------- phri play
def add_arguments(parser):
    parser.add_argument('bag', help='a bag directory (or an .mcap file, or a recording cut short)')
    parser.add_argument('--rate', type=float, default=1.0, help='speed factor (default: %(default)s)')
    parser.add_argument('--loop', action='store_true', help='play again from the start until Ctrl-C')
    parser.add_argument('--topics', nargs='+', default=None, metavar='TOPIC',
                        help='play only these topics (default: all)')
    parser.add_argument('--start', type=float, default=0.0, metavar='S',
                        help='start S seconds into the bag (default: %(default)s)')
    parser.add_argument('--clock', action='store_true',
                        help='publish /clock with the bag\'s time, for nodes with use_sim_time:=true')
    parser.add_argument('--gripper', default=names.DEFAULT_GRIPPER,
                        help='the gripper the bag must come from (default: %(default)s)')
    parser.add_argument('--wait', type=float, default=2.0, metavar='S',
                        help='before the first message, wait up to S seconds for every topic to '
                             'have a matched subscriber (default: %(default)s)')


def run(args) -> int:
    if not args.rate > 0:
        raise BagError('--rate must be positive')
    if args.start < 0:
        raise BagError('--start must not be negative')
    bag = open_bag(args.bag)
    selected = set(bag.topics) if args.topics is None else set(args.topics)
    unknown = sorted(selected - set(bag.topics))
    if unknown:
        raise BagError(f'{bag.path}: no topic {", ".join(unknown)} (it has {", ".join(sorted(bag.topics))})')
    if args.start * 1e9 > bag.duration_ns:
        raise BagError(f'{bag.path}: --start {args.start:g} s is past its end ({bag.duration_ns * 1e-9:.1f} s)')
    check_gripper(bag, load_description(args.gripper), selected)
    missing_types = sorted({bag.topics[t].msgtype for t in selected if message_class(bag.topics[t].msgtype) is None})
    if missing_types:
        raise BagError(f'{bag.path}: message types not installed here: {", ".join(missing_types)}')
    if bag.note:
        print(bag.note, file=sys.stderr, flush=True)
    return _play(bag, selected, args)


def _play(bag: OpenedBag, selected: set, args) -> int:
    import rclpy
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rclpy.signals import SignalHandlerOptions
    from rosgraph_msgs.msg import Clock

    from msg_conventions.ros import ns_to_stamp

    stop = []
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda signum, frame: stop.append(signum))

    context = rclpy.Context()
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node('phri_play', context=context)
    sent = 0
    try:
        publishers = {t: node.create_publisher(message_class(bag.topics[t].msgtype), t,
                                               playback_qos(bag.topics[t].qos))
                      for t in sorted(selected)}
        clock_pub = (node.create_publisher(Clock, '/clock', QoSProfile(
            depth=1, reliability=ReliabilityPolicy.BEST_EFFORT)) if args.clock else None)
        _wait_for_subscribers(node, publishers, args.wait, stop)

        def publish_clock(ns):
            clock_pub.publish(Clock(clock=ns_to_stamp(ns)))

        total = sum(bag.topics[t].count for t in selected)
        acknowledged: set[str] = set()
        loop = 0
        started = time.monotonic()
        while not stop:
            loop += 1
            rows = bag.messages(selected)
            first = next(rows, None)
            if first is None:
                break
            begin = first[1] + int(args.start * 1e9)
            progress = ProgressLine(total, max(bag.duration_ns * 1e-9 - args.start, 0.0))
            t0 = time.monotonic()
            pending = first
            clocked = None
            for topic, log_time, raw in _chain(pending, rows):
                if log_time < begin:
                    continue
                due = t0 + (log_time - begin) * 1e-9 / args.rate
                if clock_pub and log_time != clocked:
                    # The message's time goes out CLOCK_LEAD before the message itself: a
                    # subscriber has it before the message, not racing it on another topic.
                    if not _wait_until(due - CLOCK_LEAD, stop, lambda now: publish_clock(
                            min(log_time, begin + int((now - t0) * args.rate * 1e9)))):
                        break
                    publish_clock(log_time)
                    clocked = log_time
                if not _wait_until(due, stop, None):
                    break
                publishers[topic].publish(raw)
                if topic not in acknowledged:
                    t0 += _acknowledged(publishers[topic], args.wait)
                    acknowledged.add(topic)
                sent += 1
                progress.update(sent, (log_time - begin) * 1e-9, loop)
            progress.close()
            if not args.loop:
                break
        # Every reliable subscriber has the last messages before the publishers go away.
        for publisher in publishers.values():
            _acknowledged(publisher, args.wait)
        print(f'{bag.path}: played {sent} messages on {len(selected)} topics in '
              f'{time.monotonic() - started:.1f} s (rate {args.rate:g})', flush=True)
    except BagError as exc:
        for publisher in publishers.values():      # what was played reaches its subscribers
            _acknowledged(publisher, args.wait)
        raise BagError(f'{exc} (after {sent} messages played)') from exc
    finally:
        node.destroy_node()
        rclpy.try_shutdown(context=context)
    return 0


def _acknowledged(publisher, timeout: float) -> float:
    """Wait until every reliable subscriber has acknowledged what was published: after a
    topic's first message, its side of the match is then done too, so nothing after is lost
    to discovery; at the end, nothing is lost to the publisher going away. Returns the
    seconds waited (by which the schedule moves on)."""
    from rclpy.duration import Duration
    start = time.monotonic()
    publisher.wait_for_all_acked(Duration(nanoseconds=int(timeout * 1e9)))
    return time.monotonic() - start


def _chain(first, rest):
    yield first
    yield from rest


def _wait_until(due: float, stop: list, tick) -> bool:
    """Sleep until `due` (monotonic s), calling `tick(now)` at CLOCK_RATE; False on Ctrl-C."""
    while not stop:
        now = time.monotonic()
        if now >= due:
            return True
        if tick:
            tick(now)
        time.sleep(min(due - now, 1.0 / CLOCK_RATE))
    return False


def _wait_for_subscribers(node, publishers: dict, timeout: float, stop: list):
    """Until every played topic has a subscriber matched to our publisher, and every one the
    graph shows, or `timeout`: the first messages are not lost to discovery."""
    deadline = time.monotonic() + timeout
    while not stop and time.monotonic() < deadline:
        if all(0 < p.get_subscription_count() >= node.count_subscribers(t) for t, p in publishers.items()):
            time.sleep(0.2)        # our side has matched; let theirs match us too
            return
        time.sleep(0.02)
