"""The contract's ROS-side pieces: QoS profile, stamps, message construction, and what every
node shares (`run_node`, `Health` for drops and /diagnostics, `RateMeter`)."""
import time

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import WrenchStamped
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from . import names
from .stamps import split_ns, to_ns


def contract_qos() -> QoSProfile:
    """RELIABLE, VOLATILE, KEEP_LAST 10: both reliable and best-effort subscribers match."""
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=names.QOS_DEPTH,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.VOLATILE,
    )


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


def stamp_to_ns(stamp) -> int:
    return to_ns(stamp.sec, stamp.nanosec)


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


def run_node(make_node, args=None, startup_errors=(), logger_name='phri_gripper') -> int:
    """The `main` of every node: init, build the node, spin until Ctrl-C, clean up.

    Returns 0 after Ctrl-C, SIGTERM or an external shutdown; 1 when `make_node` raises one
    of `startup_errors` (a configuration the node cannot run with: one fatal log line).

    Ctrl-C and SIGTERM are Python's: they raise KeyboardInterrupt in the main thread, which
    spins in short slices so it notices within 0.1 s. rclpy's own C-level handler is not
    installed: it shuts the context down from another thread, which races with the cleanup
    (seen here as a rare segfault in the executor's shutdown).
    """
    import signal

    import rclpy
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions

    def interrupt(signum, frame):
        raise KeyboardInterrupt

    signal.signal(signal.SIGTERM, interrupt)
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    executor = SingleThreadedExecutor()
    node = None
    try:
        node = make_node()
        executor.add_node(node)
        while rclpy.ok():
            executor.spin_once(timeout_sec=0.1)
    except startup_errors as exc:
        rclpy.logging.get_logger(logger_name).fatal(f'cannot start: {exc}')
        return 1
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        executor.shutdown()
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0
