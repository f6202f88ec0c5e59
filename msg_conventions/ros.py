"""The contract's ROS-side pieces: QoS profile, stamps, message construction, and what every
node shares (`run_node`, `declare_parameters`, `Health` for drops and /diagnostics, `RateMeter`)."""
import faulthandler
import gc
import math
import time

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped, WrenchStamped
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, ParameterType
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.qos_overriding_options import QoSOverridingOptions

from . import names
from .params import Parameter, ParameterError, Spec  # noqa: F401  (ParameterError: run_node's and the nodes')
from .stamps import split_ns, stamp_to_ns  # noqa: F401  (stamp_to_ns: the nodes import it from here)


def contract_qos() -> QoSProfile:
    """RELIABLE, VOLATILE, KEEP_LAST 10: both reliable and best-effort subscribers match."""
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=names.QOS_DEPTH,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.VOLATILE,
    )


def sample_queue_qos() -> QoSProfile:
    """A subscription to a per-sample topic: the contract's QoS with a queue of
    SAMPLE_QUEUE_DEPTH; it matches the same publishers."""
    qos = contract_qos()
    qos.depth = names.SAMPLE_QUEUE_DEPTH
    return qos


class NewestSample:
    """The callback of a subscription on the control path: called while more samples wait
    in its queue (the node fell behind), it takes them all and works on the newest only;
    the others are counted in `skipped`, and each is handed to `screen` first, if given (the
    controller judges every wrench it skips: a bad one hidden in a backlog still stops the
    arm). Recording keeps every sample: it subscribes on its own. (rclpy's events executor
    hands a callback one message and no MessageInfo, so the queue is what there is to count
    by: a stall longer than SAMPLE_QUEUE_DEPTH samples also loses, uncounted here, what the
    queue could not hold.)"""

    def __init__(self, callback, screen=None):
        self.callback = callback
        self.screen = screen
        self.subscription = None     # None: samples are handed over directly (gripper_pipeline)
        self.skipped = 0

    def __call__(self, msg):
        subscription = self.subscription
        if subscription is not None:
            with subscription.handle:
                while (taken := subscription.handle.take_message(subscription.msg_type, subscription.raw)):
                    if self.screen is not None:
                        self.screen(msg)
                    msg = taken[0]
                    self.skipped += 1
        self.callback(msg)


def subscribe_newest(node, msg_type, topic: str, callback, screen=None, **kwargs) -> NewestSample:
    """A subscription to a per-sample topic whose callback gets the newest sample waiting
    (`NewestSample`, `screen` for each one skipped); kwargs as for create_subscription."""
    newest = NewestSample(callback, screen)
    newest.subscription = node.create_subscription(msg_type, topic, newest, sample_queue_qos(), **kwargs)
    return newest


def sensor_qos_overrides() -> QoSOverridingOptions:
    """The standard parameter overrides (reliability, history, depth) for the sensor topics'
    endpoints, e.g. `-p qos_overrides./gripper/joint_states.subscription.reliability:=best_effort`
    so a best-effort device driver connects; without one the contract's QoS holds."""
    return QoSOverridingOptions.with_default_policies()


class RateMeter:
    """Messages per second between two diagnostics reports, from a running count."""

    def __init__(self):
        self._then, self._count = time.monotonic(), 0

    def rate(self, count: int, now: float) -> float:
        rate = (count - self._count) / max(now - self._then, 1e-9)
        self._then, self._count = now, count
        return rate


class Health:
    """What every node reports: problems by cause, each cause logged once and then only
    counted, and a /diagnostics status every `period` seconds.

    `report()` -> (level, message, hardware_id, {key: value}); level is names.OK / WARN / ERROR.
    """

    def __init__(self, node, task: str, period: float, report):
        self._node, self._report = node, report
        self._name = f'{node.get_fully_qualified_name()}: {task}'
        self._logged: set[str] = set()
        self._publisher = node.create_publisher(DiagnosticArray, names.DIAGNOSTICS, 10)
        node.create_timer(period, self.publish)

    def log_first(self, cause: str, message: str) -> None:
        """Warn with `message` the first time `cause` occurs; later ones are only counted."""
        if cause not in self._logged:
            self._logged.add(cause)
            self._node.get_logger().warning(
                f'{message}; further ones of this kind are counted in /diagnostics, not logged')

    def publish(self) -> None:
        level, message, hardware_id, values = self._report()
        status = DiagnosticStatus(level=bytes([level]), name=self._name, message=message,
                                  hardware_id=hardware_id,
                                  values=[KeyValue(key=k, value=str(v)) for k, v in values.items()])
        array = DiagnosticArray(status=[status])
        array.header.stamp = self._node.get_clock().now().to_msg()
        self._publisher.publish(array)


_TYPES = {'bool': ParameterType.PARAMETER_BOOL, 'int': ParameterType.PARAMETER_INTEGER,
          'double': ParameterType.PARAMETER_DOUBLE, 'string': ParameterType.PARAMETER_STRING,
          'bool_array': ParameterType.PARAMETER_BOOL_ARRAY, 'int_array': ParameterType.PARAMETER_INTEGER_ARRAY,
          'double_array': ParameterType.PARAMETER_DOUBLE_ARRAY,
          'string_array': ParameterType.PARAMETER_STRING_ARRAY}


def declare_parameters(node, spec: Spec) -> dict:
    """Declare every parameter of `spec` (msg_conventions.params: the node's parameters.yaml);
    return {name: value}.

    Each is typed, described and read-only or not as the spec says; a number with bounds gets
    them as the descriptor's range, so rclpy holds a run-time change of a writable one to
    them. A given value of another type, not finite or outside the bounds is a ParameterError
    naming the parameter and what it must be, where rclpy would raise a traceback; an integer
    is accepted for a double (`force_limit:=50`).
    """
    if not isinstance(spec, Spec):
        raise TypeError('declare_parameters takes a node\'s spec: msg_conventions.params.load_spec(\'<package>\') '
                        'of its <package>/parameters.yaml (docs/architecture.md)')
    return {parameter.name: _declare(node, parameter) for parameter in spec}


def _declare(node, parameter: Parameter):
    descriptor = ParameterDescriptor(name=parameter.name, type=_TYPES[parameter.type],
                                     description=parameter.describe(), read_only=parameter.read_only)
    if parameter.bounds is not None and parameter.type == 'double':
        low, high = parameter.bounds
        descriptor.floating_point_range = [FloatingPointRange(from_value=low, to_value=high)]
    elif parameter.bounds is not None and parameter.type == 'int':
        low, high = parameter.bounds
        descriptor.integer_range = [IntegerRange(from_value=int(low), to_value=int(high), step=1)]
    value = parameter.check(_given(node, parameter.name, parameter.default))
    return node.declare_parameter(parameter.name, value, descriptor, ignore_override=True).value


def _given(node, name: str, default):
    """The value the user gave (command line, parameter file), else the default: read
    through a declaration that accepts any type, then withdrawn."""
    value = node.declare_parameter(name, default, ParameterDescriptor(name=name, dynamic_typing=True)).value
    node.undeclare_parameter(name)
    return value


def ns_to_stamp(ns: int) -> Time:
    sec, nanosec = split_ns(ns)
    return Time(sec=sec, nanosec=nanosec)


def wrench_msg(stamp, frame_id: str, force_x: float, force_z: float, torque_z: float
               ) -> WrenchStamped:
    """A WrenchStamped with the observable components set and the others zero."""
    msg = WrenchStamped()
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    msg.wrench.force.x = float(force_x)
    msg.wrench.force.z = float(force_z)
    msg.wrench.torque.z = float(torque_z)
    return msg


def pose_msg(stamp, frame_id: str, x: float, z: float, phi: float) -> PoseStamped:
    """The forearm's planar pose in the grasp: position (x, 0, z) [m], yaw φ about Z [rad]."""
    msg = PoseStamped()
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    msg.pose.position.x = float(x)
    msg.pose.position.z = float(z)
    msg.pose.orientation.z = math.sin(phi / 2)
    msg.pose.orientation.w = math.cos(phi / 2)
    return msg


def run_node(make_node, args=None, startup_errors=(), logger_name='phri_gripper') -> int:
    """The `main` of every node: init, build the node, spin until Ctrl-C, clean up.

    Returns 0 after Ctrl-C, SIGTERM or an external shutdown; 1 when `make_node` raises one
    of `startup_errors`, a ParameterError or one of rclpy's parameter exceptions (a
    configuration the node cannot run with: one fatal log line, never a traceback).
    """
    return run_nodes((make_node,), args, startup_errors, logger_name)


def run_nodes(factories, args=None, startup_errors=(), logger_name='phri_gripper',
              connect=None) -> int:
    """`run_node` for several nodes in one process: built in order, spun by one executor,
    destroyed in reverse order. `connect(nodes)`, if given, runs after the nodes are built
    and before they are spun (the pipeline's in-process handoff).

    The executor is rclpy's events executor: it waits on the middleware's events instead of
    rebuilding a wait set of every entity per callback, which is where a SingleThreadedExecutor
    spends most of a sample's time (bench.chain measures both).

    Ctrl-C and SIGTERM are Python's: their handler only sets a flag, which the main thread,
    spinning in slices of at most 0.1 s, reads between slices. An exception raised from the
    handler could surface inside a callback the executor's C++ is running, and a Ctrl-C
    seen there once left a node that never ended. rclpy's own C-level handler is not
    installed: it shuts the context down from another thread, which races with the cleanup
    (seen here as a rare segfault in the executor's shutdown).
    """
    import signal
    import threading

    import rclpy
    from rclpy.exceptions import ParameterException
    from rclpy.executors import ExternalShutdownException
    from rclpy.experimental import EventsExecutor
    from rclpy.signals import SignalHandlerOptions

    stopping = threading.Event()

    def interrupt(signum, frame):
        stopping.set()

    previous = {sig: signal.signal(sig, interrupt) for sig in (signal.SIGINT, signal.SIGTERM)}
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    executor = EventsExecutor()
    nodes = []
    try:
        for make_node in factories:
            if not stopping.is_set():
                nodes.append(make_node())
        if connect is not None and not stopping.is_set():
            connect(nodes)
        for node in nodes:
            executor.add_node(node)
        # What start-up built lives as long as the nodes: out of the collector's way, so a
        # collection while samples flow scans only what was made since (no 10 ms pauses).
        gc.collect()
        gc.freeze()
        while rclpy.ok() and not stopping.is_set():
            executor.spin_once(timeout_sec=0.1)
    except (*tuple(startup_errors), ParameterError, ParameterException) as exc:
        rclpy.logging.get_logger(logger_name).fatal(f'cannot start: {exc}')
        return 1
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        # A clean-up that has not ended after 10 s prints every thread's stack to stderr: a
        # node was once seen not ending after Ctrl-C (one run in about twenty of bench.chain),
        # and this is the evidence the next one leaves.
        faulthandler.dump_traceback_later(10.0)
        executor.shutdown()
        for node in reversed(nodes):
            node.destroy_node()
        rclpy.try_shutdown()
        faulthandler.cancel_dump_traceback_later()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    return 0
