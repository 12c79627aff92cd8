"""QoS profiles of the contract topics (core.topics), one per QoS class.

A publisher and every subscriber of a topic take the same profile from :func:`profile`, so
their QoS is compatible by construction (a best-effort subscriber on a reliable publisher
would work, the reverse would silently deliver nothing).
"""

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from ..core import topics

_POLICIES = {
    topics.SENSOR: (ReliabilityPolicy.BEST_EFFORT, DurabilityPolicy.VOLATILE),
    topics.COMMAND: (ReliabilityPolicy.RELIABLE, DurabilityPolicy.VOLATILE),
    topics.LATCHED: (ReliabilityPolicy.RELIABLE, DurabilityPolicy.TRANSIENT_LOCAL),
    topics.EVENTS: (ReliabilityPolicy.RELIABLE, DurabilityPolicy.TRANSIENT_LOCAL),
}


def profile(topic_name):
    """Return the QoSProfile of contract topic ``topic_name`` (keep last, the table's depth).

    Raises
    ------
    KeyError
        If the topic is not in the contract or its QoS class is unknown.
    """
    row = topics.topic(topic_name)
    try:
        reliability, durability = _POLICIES[row.qos]
    except KeyError:
        raise KeyError(f'{topic_name}: unknown QoS class {row.qos!r}') from None
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=row.depth,
                      reliability=reliability, durability=durability)
