"""Record live topics into a rosbag2 bag (a minimal ``ros2 bag record`` over rosbags).

:class:`BagRecorder` subscribes to the given topics with raw (serialized)
subscriptions, so nothing is deserialized on the hot path, and writes each
message as it arrives with rosbags' writer (atomically: the bag appears only
when :meth:`BagRecorder.close` succeeds; :meth:`BagRecorder.abort` or any
exception leaves nothing behind).

Bag timestamps are the receive time on the recording node's clock; with
``use_sim_time`` that is the simulation time published on ``/clock`` (as
``ros2 bag record --use-sim-time``).  A message received before the first
``/clock`` (the clock reads 0: a node's start-up status, say) is written, in
order, when the next message comes, with that message's time: stamped 0, it made
a bag of a few minutes start in 1970 and last 54 years.  The node's outputs
carry their own stamps in their headers where the message type has one.
"""

from __future__ import annotations

import threading
from pathlib import Path
from typing import Mapping

from cable_buoy_ros.bags.bag_io import BagWriter, message_class, qos_latched, qos_reliable, qos_sensor_data

__all__ = ["BagRecorder", "INPUT_TOPICS"]

INPUT_TOPICS = {
    "/current": "geometry_msgs/msg/TwistStamped",
    "/buoy_parameters": "std_msgs/msg/String",
}
_DEFAULT_OFFERED = {
    "/current": qos_sensor_data(),
    "/buoy_parameters": qos_reliable(10, transient_local=True),
}


class BagRecorder:
    """Subscribe to ``topics`` (name -> type) through ``node`` and write them to ``path``.

    ``offered`` maps topic -> rosbags Qos the publishers offer (stored in
    metadata.yaml, as ``ros2 bag record`` does, so ``ros2 bag play`` replays with
    it); default: the node's output profile (reliable, transient local, depth 1),
    sensor data for ``/current``, reliable transient local for
    ``/buoy_parameters``.  Each subscription requests the offered reliability,
    volatile durability and a deep queue (keep last 1000).  Spin ``node`` (any
    executor) while recording.
    """

    def __init__(self, node, path: str | Path, topics: Mapping[str, str], *,
                 storage: str = "sqlite3", offered: Mapping[str, object] | None = None,
                 overwrite: bool = False) -> None:
        self.node = node
        self.path = Path(path)
        self.counts: dict[str, int] = {t: 0 for t in topics}
        self._lock = threading.Lock()
        self._writer = BagWriter(self.path, storage, overwrite=overwrite)
        self._writer.open()
        self._subs = []
        self._closed = False
        self._before_clock: list[tuple[str, bytes]] = []
        offered = dict(offered or {})
        try:
            for topic, msgtype in topics.items():
                profile = offered.get(topic) or _DEFAULT_OFFERED.get(topic) or qos_latched()
                self._writer.add_topic(topic, msgtype, profile)
                sub = node.create_subscription(message_class(msgtype), topic,
                                               self._callback(topic), _requested(profile),
                                               raw=True)
                self._subs.append(sub)
        except BaseException:
            self.abort()
            raise

    def _callback(self, topic: str):
        def on_message(data: bytes) -> None:
            stamp = self.node.get_clock().now().nanoseconds
            with self._lock:
                if self._closed:
                    return
                self.counts[topic] += 1
                if stamp == 0:            # simulation time, before the first /clock
                    self._before_clock.append((topic, data))
                    return
                for early_topic, early_data in self._before_clock:
                    self._writer.write(early_topic, stamp, early_data)
                self._before_clock.clear()
                self._writer.write(topic, stamp, data)
        return on_message

    def publisher_counts(self) -> dict[str, int]:
        """Matched publishers per recorded topic."""
        return {s.topic_name: s.get_publisher_count() for s in self._subs}

    def matched(self, topics=None) -> bool:
        """True when every recorded topic (or each of ``topics``) has a matched publisher."""
        counts = self.publisher_counts()
        names = counts if topics is None else topics
        return all(counts.get(t, 0) > 0 for t in names)

    def _destroy_subscriptions(self) -> None:
        for sub in self._subs:
            try:
                self.node.destroy_subscription(sub)
            except Exception:
                pass
        self._subs = []

    def close(self) -> Path:
        """Stop recording and move the finished bag into place."""
        with self._lock:
            self._closed = True
            for topic, data in self._before_clock:   # the clock never came: time 0 it is
                self._writer.write(topic, 0, data)
            self._before_clock.clear()
        self._destroy_subscriptions()
        return self._writer.close()

    def abort(self) -> None:
        """Stop recording and discard the bag."""
        with self._lock:
            self._closed = True
        self._destroy_subscriptions()
        self._writer.abort()


def _requested(offered):
    """Subscription QoS for a publisher offering ``offered`` (rosbags Qos)."""
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    best_effort = offered.reliability.name == "BEST_EFFORT"
    # volatile matches volatile and transient-local publishers alike; start recording
    # before the publishers publish (as the demo does) to miss nothing.
    return QoSProfile(
        depth=1000,
        reliability=ReliabilityPolicy.BEST_EFFORT if best_effort else ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.VOLATILE)
