"""The Foxglove WebSocket server of the view (foxglove-sdk): ROS topics forwarded as their
CDR bytes with `ros2msg` schemas, the finger transforms as foxglove.FrameTransforms. No
rclpy: the node hands it bytes.

The server runs on the SDK's own threads; what a client sends (a subscription to a
channel that does not exist, a frame that is not the protocol, a disconnect mid-stream) is
answered or dropped there and never reaches the node's callbacks, which only log bytes
to channels. A channel nobody subscribes to costs one check per message (`has_sinks`).
"""
import threading

import foxglove
from foxglove.channels import FrameTransformsChannel
from foxglove.messages import FrameTransform, FrameTransforms, Quaternion, Timestamp, Vector3

from .schemas import ros2msg_schema


class Listener(foxglove.ServerListener):
    """Counts what clients do, for /diagnostics; runs on the server's threads."""

    def __init__(self):
        self.lock = threading.Lock()
        self.counts = {'subscribes': 0, 'unsubscribes': 0}
        self.clients: dict[int, int] = {}       # client id -> channels it subscribes to
        self.new_subscriptions: list[str] = []  # topics subscribed since last asked

    def on_subscribe(self, client, channel):
        with self.lock:
            self.counts['subscribes'] += 1
            self.clients[client.id] = self.clients.get(client.id, 0) + 1
            self.new_subscriptions.append(channel.topic)

    def on_unsubscribe(self, client, channel):
        with self.lock:
            self.counts['unsubscribes'] += 1
            left = self.clients.get(client.id, 1) - 1
            if left > 0:
                self.clients[client.id] = left
            else:
                self.clients.pop(client.id, None)

    def take_new_subscriptions(self) -> list[str]:
        with self.lock:
            topics, self.new_subscriptions = self.new_subscriptions, []
        return topics


class Bridge:
    """One Foxglove server on `host`:`port` with its own context (nothing else logs to it)."""

    def __init__(self, port: int, host: str, name: str, transforms_topic: str):
        self.context = foxglove.Context()
        self.listener = Listener()
        self.server = foxglove.start_server(name=name, host=host, port=port, context=self.context,
                                            server_listener=self.listener)
        self.port = self.server.port
        self.channels: dict[str, foxglove.Channel] = {}
        self.transforms = FrameTransformsChannel(transforms_topic, context=self.context)
        self.forwarded = 0

    def add_ros_topic(self, topic: str, type_name: str) -> None:
        """Advertise `topic` (a full ROS name) as CDR of `type_name`; SchemaError if the
        type's definition is not installed."""
        schema = foxglove.Schema(name=type_name, encoding='ros2msg', data=ros2msg_schema(type_name).encode())
        self.channels[topic] = foxglove.Channel(topic, schema=schema, message_encoding='cdr', context=self.context)

    def watched(self, topic: str) -> bool:
        channel = self.channels.get(topic)
        return channel is not None and channel.has_sinks()

    def forward(self, topic: str, data: bytes, log_time_ns: int) -> None:
        """One message's CDR bytes to the clients subscribed to `topic`, if any."""
        channel = self.channels.get(topic)
        if channel is not None and channel.has_sinks():
            channel.log(bytes(data), log_time=log_time_ns)
            self.forwarded += 1

    def send_transforms(self, transforms, stamp_ns: int) -> None:
        """The robot's link transforms (robot.Transform), if anyone watches them."""
        if not self.transforms.has_sinks():
            return
        stamp = Timestamp(sec=stamp_ns // 1_000_000_000, nsec=stamp_ns % 1_000_000_000)
        message = FrameTransforms(transforms=[
            FrameTransform(timestamp=stamp, parent_frame_id=t.parent, child_frame_id=t.child,
                           translation=Vector3(x=float(t.translation[0]), y=float(t.translation[1]),
                                               z=float(t.translation[2])),
                           rotation=Quaternion(x=float(t.rotation[0]), y=float(t.rotation[1]),
                                               z=float(t.rotation[2]), w=float(t.rotation[3])))
            for t in transforms])
        self.transforms.log(message, log_time=stamp_ns)

    def clients(self) -> int:
        with self.listener.lock:
            return len(self.listener.clients)

    def close(self) -> None:
        self.server.stop()
