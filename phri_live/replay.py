"""Replay a bag's joint_states through a running force_estimator over real DDS.

Used by `phri demo` and the tests. Samples are published at the recording's pace times
`speed` (speed 0 = as fast as the estimator answers), each only once the one before it has
been answered: an estimator that falls behind works on the newest sample and skips the
others (docs/chain.md), so a loaded machine slows the replay down instead of losing samples.
A message that gets no answer (a bad sample) is followed by the next at once: one right
behind it may be skipped.
"""
import time
from dataclasses import dataclass

import numpy as np
import rclpy
from geometry_msgs.msg import WrenchStamped
from rclpy.executors import SingleThreadedExecutor
from rclpy.serialization import deserialize_message
from rosbags.rosbag2 import Reader
from sensor_msgs.msg import JointState

from msg_conventions import names
from msg_conventions.ros import contract_qos, stamp_to_ns
from phri_tools.bagio import BagError


@dataclass
class ReplayResult:
    sent_stamps_ns: np.ndarray
    wrenches: dict          # stamp_ns -> (fx, fz, tz, frame_id)
    seconds: float


def joint_state_messages(path) -> list[tuple[int, JointState]]:
    """(log_time_ns, JointState) of a bag's joint_states, as rclpy messages."""
    topic = names.bag_topic(names.JOINT_STATES)
    with Reader(path) as reader:
        conns = [c for c in reader.connections if c.topic == topic]
        if not conns:
            raise BagError(f'{path}: no {topic} topic')
        return [(t, deserialize_message(raw, JointState)) for _, t, raw in reader.messages(connections=conns)]


class Replayer:
    """An rclpy node (own context) that publishes joint_states and collects interaction_wrench."""

    def __init__(self, namespace: str = names.NAMESPACE):
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node('phri_replay', namespace=namespace, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.publisher = self.node.create_publisher(JointState, names.JOINT_STATES, contract_qos())
        self.wrenches: dict[int, tuple] = {}
        self.subscription = self.node.create_subscription(WrenchStamped, names.INTERACTION_WRENCH,
                                                          self._on_wrench, contract_qos())

    def _on_wrench(self, msg: WrenchStamped):
        w = msg.wrench
        self.wrenches[stamp_to_ns(msg.header.stamp)] = (w.force.x, w.force.z, w.torque.z,
                                                        msg.header.frame_id)

    def spin_for(self, seconds: float):
        deadline = time.monotonic() + seconds
        while True:
            remaining = deadline - time.monotonic()
            self.executor.spin_once(timeout_sec=max(0.0, remaining))
            if remaining <= 0:
                return

    def wait_for_estimator(self, timeout: float = 20.0) -> bool:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if self.publisher.get_subscription_count() > 0 and self.subscription.get_publisher_count() > 0:
                self.spin_for(0.2)  # our side has matched; let the estimator's side match us too
                return True
            self.spin_for(0.05)
        return False

    def replay(self, messages, speed: float = 1.0, expected=None,
               progress=None, settle_timeout: float = 5.0) -> ReplayResult:
        """Publish every message; `expected(i)` says whether message i should be answered."""
        expected = expected or (lambda i: True)
        sent, answered_goal = [], len(self.wrenches)     # (this Replayer's earlier replays' too)
        start_wall, start_log = time.monotonic(), messages[0][0] if messages else 0
        for i, (log_time, msg) in enumerate(messages):
            if speed > 0:
                due = start_wall + (log_time - start_log) * 1e-9 / speed
                while time.monotonic() < due:
                    self.executor.spin_once(timeout_sec=max(0.0, due - time.monotonic()))
            guard = time.monotonic() + settle_timeout
            while answered_goal > len(self.wrenches) and time.monotonic() < guard:
                self.executor.spin_once(timeout_sec=0.01)
            self.publisher.publish(msg)
            sent.append(stamp_to_ns(msg.header.stamp))
            answered_goal += bool(expected(i))
            if progress:
                progress(i + 1, len(messages))
        guard = time.monotonic() + settle_timeout
        while len(self.wrenches) < answered_goal and time.monotonic() < guard:
            self.executor.spin_once(timeout_sec=0.02)
        self.spin_for(0.1)
        return ReplayResult(np.array(sent, dtype=np.int64), dict(self.wrenches),
                            time.monotonic() - start_wall)

    def close(self):
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
