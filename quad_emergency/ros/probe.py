"""A probe node on its own rclpy Context and executor thread, for tests and conformance checks.

It subscribes contract topics with their contract type and QoS, keeps every message with its
conversion (or the MessageError it raised), and waits on conditions with timeouts, never with
fixed sleeps. A tap sees every message first (the launcher's recording); a freeze ends the
listening at once, for the callbacks, the tap and the kept messages alike::

    with Probe(domain_id) as probe:
        probe.subscribe(ROTOR_SPEEDS)
        probe.wait_for_subscribers(ROTOR_COMMAND)
        probe.publish(ROTOR_COMMAND, RotorSpeeds(t=1.0, speeds=np.ones(4)))
        sample = probe.wait_for(ROTOR_SPEEDS, lambda s: s.t == 1.0)
"""

import threading
import time

import rclpy
from rclpy.context import Context
from rclpy.node import Node
from rclpy.qos import QoSProfile
from rclpy.serialization import deserialize_message
from rclpy.signals import SignalHandlerOptions

from . import convert
from .executor import DrainingExecutor
from .node import spin_until_shutdown
from .qos import profile

_POLL = 0.02   # s, re-check interval of the discovery waits


class _Received:
    """A message, the receive time (wall clock [s]) and its conversion or MessageError.

    On a raw topic (:func:`.convert.takes_raw`) the CDR bytes are kept and turned into the
    message object only if someone asks for it (:attr:`msg`).
    """

    __slots__ = ('_msg', 'msg_type', 'time', 'sample', 'error')

    def __init__(self, msg, time_s, sample, error, msg_type=None):
        self._msg, self.msg_type = msg, msg_type
        self.time, self.sample, self.error = time_s, sample, error

    @property
    def msg(self):
        if isinstance(self._msg, bytes):
            self._msg = deserialize_message(self._msg, self.msg_type)
        return self._msg


class Probe:
    """A node of its own (own Context, own executor thread) that records and publishes.

    Parameters
    ----------
    domain_id : int
        ROS_DOMAIN_ID of the context.
    name : str
        Node name.
    frames : convert.Frames
        Frame ids expected in messages.
    """

    def __init__(self, domain_id, name='probe', frames=convert.DEFAULT_FRAMES):
        self.frames = frames
        self.context = Context()
        rclpy.init(args=[], context=self.context, domain_id=int(domain_id),
                   signal_handler_options=SignalHandlerOptions.NO)
        self.node = Node(name, context=self.context)
        self.executor = DrainingExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._received = {}
        self._subscriptions = {}
        self._callbacks = {}              # topic -> (callback or None, publication times)
        self._publishers = {}
        self._changed = threading.Condition()
        self._tap = None
        self._frozen = False
        self._thread = threading.Thread(target=self._spin, daemon=True, name=f'{name}-spin')
        self._thread.start()

    def _spin(self):
        spin_until_shutdown(self.executor, self.context)

    def subscribe(self, topic, msg_type=None, qos=None, callback=None, published=False):
        """Record ``topic`` (contract type and QoS unless given; required for other topics).

        ``callback(topic, sample, wall_time)`` is called on the probe's executor thread for
        every message of a contract topic that converts (e.g. to feed a recorder);
        ``wall_time`` [s, time.time()] is when it was received, or with ``published`` when its
        writer published it (the DDS source timestamp, same clock on one machine; the receive
        time if the middleware gives none): a figure such as "fault -> path" must not depend
        on when the probe's own reader matched the writers.
        """
        if topic in self._received:
            return
        contract = msg_type is None
        msg_type = convert.converter(topic).msg_type if contract else msg_type
        qos = qos or (profile(topic) if contract else QoSProfile(depth=10))
        self._received[topic] = []
        self._callbacks[topic] = (callback, bool(published))
        raw = contract and convert.takes_raw(topic)      # CDR bytes, as the nodes take them
        self._subscriptions[topic] = self.node.create_subscription(
            msg_type, topic,
            lambda msg, info: self._record(topic, msg, contract, info, msg_type), qos, raw=raw)

    def subscribed(self):
        """Return the topics subscribed so far."""
        return tuple(self._subscriptions)

    def tap(self, callback):
        """Call ``callback(topic, msg, wall_time, info)`` for every message of the subscribed
        topics, before it is converted and kept (e.g. to record it); ``msg`` is the CDR bytes
        on a raw topic (:func:`.convert.takes_raw`), else the message object."""
        self._tap = callback

    def freeze(self):
        """Ignore every message from now on (callbacks, tap and :meth:`messages` stay as they
        are), so what was kept and what was passed on cannot differ."""
        with self._changed:
            self._frozen = True

    def _record(self, topic, msg, contract, info=None, msg_type=None):
        with self._changed:                 # one message at a time, all or nothing (freeze)
            if self._frozen:
                return
            now = time.time()
            if self._tap is not None:
                self._tap(topic, msg, now, info)
            sample = error = None
            if contract:
                try:
                    sample = convert.decode(topic, msg, self.frames, now)
                except (convert.MessageError, NotImplementedError) as exc:
                    error = exc
            callback, published = self._callbacks.get(topic, (None, False))
            if callback is not None and sample is not None:
                stamp = (info or {}).get('source_timestamp') if published else None
                callback(topic, sample, stamp / 1e9 if stamp else now)
            self._received[topic].append(_Received(msg, now, sample, error, msg_type))
            self._changed.notify_all()

    def messages(self, topic, raw=False):
        """Return what arrived on ``topic``: converted samples (default) or raw messages.

        Converted: only the messages that converted (see :meth:`errors` for the others).
        """
        with self._changed:
            items = list(self._received[topic])
        return [r.msg for r in items] if raw else [r.sample for r in items if r.error is None]

    def errors(self, topic):
        """Return the MessageErrors of the messages on ``topic`` that did not convert."""
        with self._changed:
            return [r.error for r in self._received[topic] if r.error is not None]

    def wait_for(self, topic, predicate=None, timeout=10.0, raw=False):
        """Return the first message on ``topic`` (sample, or raw msg) satisfying ``predicate``.

        Messages received before the call count too. Subscribes first if needed.

        Raises
        ------
        TimeoutError
            Naming the topic, how many messages arrived (and failed to convert) and the last.
        """
        self.subscribe(topic)
        deadline = time.monotonic() + timeout
        checked = 0
        with self._changed:
            while True:
                items = self._received[topic]
                for item in items[checked:]:
                    value = item.msg if raw else item.sample
                    if (raw or item.error is None) and (predicate is None or predicate(value)):
                        return value
                checked = len(items)
                left = deadline - time.monotonic()
                if left <= 0:
                    raise TimeoutError(self._describe(topic, timeout, raw))
                self._changed.wait(left)

    def _describe(self, topic, timeout, raw):
        items = self._received[topic]
        bad = [r.error for r in items if r.error is not None]
        text = f'{topic}: no matching message within {timeout} s; received {len(items)}'
        if bad:
            text += f' ({len(bad)} not convertible, last: {bad[-1]})'
        if items:
            last = items[-1]
            text += f'; last: {last.msg if raw or last.error else last.sample!r}'
        return text

    def publish(self, topic, sample_or_msg, msg_type=None, qos=None):
        """Publish a core sample (converted), a ready ROS message or its CDR bytes on ``topic``."""
        publisher = self._publisher(topic, msg_type, qos)
        msg = sample_or_msg
        if not isinstance(msg, bytes) and not hasattr(msg, 'get_fields_and_field_types'):
            msg = convert.to_msg(topic, sample_or_msg, self.frames, time.time())
        publisher.publish(msg)

    def _publisher(self, topic, msg_type=None, qos=None):
        if topic not in self._publishers:
            contract = msg_type is None
            msg_type = convert.converter(topic).msg_type if contract else msg_type
            qos = qos or (profile(topic) if contract else QoSProfile(depth=10))
            self._publishers[topic] = self.node.create_publisher(msg_type, topic, qos)
        return self._publishers[topic]

    def wait_for_subscribers(self, topic, count=1, timeout=10.0):
        """Create the publisher of ``topic`` and wait until ``count`` subscribers matched it.

        Publishing to a volatile topic before discovery completes loses the message.

        Raises
        ------
        TimeoutError
            Naming the topic and the subscriber count reached.
        """
        publisher = self._publisher(topic)
        self._wait_matched(topic, publisher.get_subscription_count, count, 'subscriber',
                           timeout)

    def wait_for_publishers(self, topic, count=1, timeout=10.0):
        """Subscribe to ``topic`` and wait until ``count`` publishers matched the subscription.

        Raises
        ------
        TimeoutError
            Naming the topic and the publisher count reached.
        """
        self.subscribe(topic)
        self._wait_matched(topic, self._subscriptions[topic].get_publisher_count, count,
                           'publisher', timeout)

    @staticmethod
    def _wait_matched(topic, matched, count, what, timeout):
        deadline = time.monotonic() + timeout
        while matched() < count:
            if time.monotonic() > deadline:
                raise TimeoutError(f'{topic}: {matched()} of {count} {what}(s) matched after '
                                   f'{timeout} s')
            threading.Event().wait(_POLL)   # graph changes give no event to wait on

    def close(self):
        """Stop the executor thread, destroy the node and shut the context down."""
        self.executor.shutdown()
        self._thread.join(5.0)
        self.node.destroy_node()
        self.context.try_shutdown()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
