"""Record a launched flight into ``flight.mcap``, and score a recording again (``replay``).

:class:`FlightRecording` rides on the launcher's probe (:mod:`.probe`): the topics the
launcher already subscribes for scoring are tapped (their messages serialized again with
``rclpy.serialization``); every other topic of the graph is subscribed as raw CDR bytes,
never deserialized, by a node of the recording's own (own Context, deep history, drained
every 20 ms by a thread instead of an executor's callback per message). Each message is
written with its receive time as log time (for the scored topics the very wall time the
live scoring sees, for the others the DDS receive timestamp) and the DDS source timestamp
as publish time, on the :class:`~.bag.BagWriter`'s own thread. The scenario of the run (metadata
``quad_emergency.scenario``), the map and vehicle files (attachments) and, at the end, the
nodes' exit codes and the launch's wall time (metadata ``quad_emergency.launch``) make the
file enough to score the flight again.

:func:`replay` reads such a file and feeds the recorded messages, in the order they arrived,
through the same :func:`~.launcher.flight_scoring` and :func:`~.launcher.score_flight` as the
live launch: one place scores a flight.
"""

import json
import math
import threading
import time
from typing import NamedTuple

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped, Vector3, Vector3Stamped
from nav_msgs.msg import Path
from rcl_interfaces.msg import Log
from rclpy.context import Context
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message, serialize_message
from rclpy.signals import SignalHandlerOptions

from ..core import topics
from ..core.rotation import quat_to_rotmat
from . import convert
from .bag import BagWriter, RecordingError, open_recording, type_name
from .node import DIAGNOSTICS
from .qos import profile

RECORDING_FILE = 'flight.mcap'
SCENARIO_METADATA = 'quad_emergency.scenario'
LAUNCH_METADATA = 'quad_emergency.launch'
MAP_ATTACHMENT = 'map.yaml'
VEHICLE_ATTACHMENT = 'vehicle.yaml'
ROSOUT = '/rosout'
#: The scenario fields of LaunchOptions a replay needs (JSON values in the metadata).
SCENARIO_FIELDS = ('map_file', 'vehicle_file', 'start', 'failed_rotors', 'failure_time',
                   'seed', 'wind', 'mode', 'duration')
#: rcl's /rosout profile: reliable, transient local, 1000 deep, 10 s lifespan.
ROSOUT_QOS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.TRANSIENT_LOCAL,
                        lifespan=Duration(seconds=10))
#: What node.py's /diagnostics publishers offer.
DIAGNOSTICS_QOS = QoSProfile(depth=10)
#: Channels the recording derives from /sim/truth (not on the wire; replay ignores them):
#: what Foxglove cannot compute from the topics themselves.
FLOWN_PATH = '/recording/flown_path'    # nav_msgs/Path of the truth positions so far [m; map]
SPIN_AXIS = '/recording/spin_axis'      # geometry_msgs/Vector3Stamped: n_bar in the world
FLOWN_PATH_STEP = 0.2                   # [s] simulated time between two flown-path points
FLOWN_PATH_PERIOD = 1.0                 # [s] simulated time between two flown-path messages


def recorded_topics():
    """Return ``{topic: (message class, offered QoSProfile)}`` of everything recorded.

    Every contract topic (core.topics), each node's /diagnostics and the nodes' log /rosout.
    """
    out = {t.name: (convert.converter(t.name).msg_type, profile(t.name))
           for t in topics.TOPICS}
    out[DIAGNOSTICS] = (DiagnosticArray, DIAGNOSTICS_QOS)
    out[ROSOUT] = (Log, ROSOUT_QOS)
    out[FLOWN_PATH] = (Path, profile(topics.PATH))
    out[SPIN_AXIS] = (Vector3Stamped, profile(topics.TRUTH))
    return out


class _Derived:
    """The flown path and the spin axis in the world, from each /sim/truth message.

    ``n_bar_b`` is the FlightRecorder's spin axis [body FLU]: the z component of
    ``R(q) n_bar_b`` is the cosine of the tilt the summary's ``peak_tilt`` is the largest of.
    """

    def __init__(self, n_bar_b, frames=convert.DEFAULT_FRAMES):
        self.n_bar_b = np.asarray(n_bar_b, dtype=float)
        self.frame = frames.map
        self.path = Path()
        self.path.header.frame_id = self.frame
        self.next_point = self.next_path = -math.inf

    def __call__(self, msg):
        """Return [(topic, message)] derived from one /sim/truth Odometry."""
        t = convert.time_from_msg(msg.header.stamp)
        q = msg.pose.pose.orientation
        axis = quat_to_rotmat((q.w, q.x, q.y, q.z)) @ self.n_bar_b
        out = [(SPIN_AXIS, Vector3Stamped(header=msg.header, vector=Vector3(
            x=float(axis[0]), y=float(axis[1]), z=float(axis[2]))))]
        if t >= self.next_point:
            self.next_point = t + FLOWN_PATH_STEP
            self.path.poses.append(PoseStamped(header=msg.header, pose=msg.pose.pose))
        if t >= self.next_path:
            self.next_path = t + FLOWN_PATH_PERIOD
            self.path.header.stamp = msg.header.stamp
            out.append((FLOWN_PATH, self.path))
        return out


def _ns(wall_s):
    return int(round(wall_s * 1e9))


def _publish_ns(info, wall_s):
    stamp = (info or {}).get('source_timestamp')
    return int(stamp) if stamp else _ns(wall_s)


class FlightRecording:
    """Write every topic of the graph on ``domain_id`` to ``path`` (see the module docstring).

    Parameters
    ----------
    probe : Probe
        The launcher's probe: the topics it subscribes already (for scoring) are tapped there,
        in the order the scoring sees them.
    path : str
        The ``.mcap`` file to write.
    opts : LaunchOptions
        The run's scenario, written as metadata with the map and vehicle files attached.
    n_bar_b : array (3,)
        The FlightRecorder's spin axis [body FLU], for the derived /recording/spin_axis.
    domain_id : int
        ROS_DOMAIN_ID of the graph: the other topics are subscribed as raw CDR bytes by a node
        of the recording's own (own Context, history ``RAW_DEPTH`` deep), on no executor: a
        thread takes everything waiting every ``DRAIN_PERIOD``, and the log time is the DDS
        receive timestamp.
    """

    #: History depth of the raw subscriptions (about 1 s of IMU).
    RAW_DEPTH = 1000
    #: [s] wall time between two takes of everything waiting in them.
    DRAIN_PERIOD = 0.02

    def __init__(self, probe, path, opts, domain_id, n_bar_b):
        channels = recorded_topics()
        self._derived = _Derived(n_bar_b)
        self.path = path
        self.writer = BagWriter(path, channels)
        self.writer.add_metadata(SCENARIO_METADATA, {
            key: json.dumps(_plain(getattr(opts, key))) for key in SCENARIO_FIELDS})
        for name, source in ((MAP_ATTACHMENT, opts.map_file),
                             (VEHICLE_ATTACHMENT, opts.vehicle_file)):
            if source:
                with open(source, 'rb') as f:
                    self.writer.add_attachment(name, 'application/yaml', f.read())
        self._lock = threading.Lock()
        self._frozen = False
        self.counts = None
        probe.tap(self._typed)
        tapped = set(probe.subscribed())
        self._context = Context()
        rclpy.init(args=[], context=self._context, domain_id=int(domain_id),
                   signal_handler_options=SignalHandlerOptions.NO)
        self._node = Node('launch_bag', context=self._context)
        self._raw = [(topic, self._node.create_subscription(
            msg_type, topic, _never_called, _deep(qos, self.RAW_DEPTH), raw=True))
            for topic, (msg_type, qos) in channels.items() if topic not in tapped]
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._drain_every, daemon=True,
                                        name='launch-bag-drain')
        self._thread.start()

    def _typed(self, topic, msg, wall, info):
        data = msg if isinstance(msg, bytes) else None
        if topic in self.writer.counts:
            self.writer.write(topic, data or serialize_message(msg), _ns(wall),
                              _publish_ns(info, wall))
        if topic == topics.TRUTH:
            if data is not None:
                msg = deserialize_message(data, convert.converter(topic).msg_type)
            for name, derived in self._derived(msg):
                self.writer.write(name, serialize_message(derived), _ns(wall))

    def _drain_every(self):
        while not self._stop.wait(self.DRAIN_PERIOD):
            self._drain()

    def _drain(self):
        """Take every message waiting in the raw subscriptions and queue it for the file.

        The node is on no executor: an executor's wake-up, wait-set and callback per message
        cost several times what taking the bytes does, at ~3000 messages per simulated second.
        """
        with self._lock:
            if self._frozen:
                return
            for topic, sub in self._raw:
                while True:
                    with sub.handle:
                        taken = sub.handle.take_message(sub.msg_type, sub.raw)
                    if taken is None:
                        break
                    data, info = taken
                    received = info.get('received_timestamp') or time.time_ns()
                    self.writer.write(topic, data, received,
                                      info.get('source_timestamp') or received)

    def freeze(self):
        """Take what has arrived on the raw topics, then nothing more (the flight is over)."""
        self._drain()
        with self._lock:
            self._frozen = True

    def close(self, exit_codes=None, launch_wall_time=None, restarts=()):
        """Write the end of the run (exit codes, wall time [s], the supervisor's restart
        report) and close; return the counts."""
        if self.counts is None:
            self.freeze()
            self._stop.set()
            self._thread.join(5.0)
            self._node.destroy_node()
            self._context.try_shutdown()
            if exit_codes is not None:
                self.writer.add_metadata(LAUNCH_METADATA, {
                    'exit_codes': json.dumps(exit_codes),
                    'launch_wall_time': json.dumps(launch_wall_time),
                    'restarts': json.dumps(list(restarts))})
            self.counts = self.writer.close()
        return self.counts


def _never_called(_msg):
    """Callback of the raw subscriptions, which no executor serves (they are drained)."""
    raise AssertionError('the raw recording subscriptions are taken from, not spun')


def _deep(qos, depth):
    """Return ``qos`` with a history of at least ``depth`` (same policies, so it matches the
    same publishers): a recorder that falls behind for a moment catches up."""
    if qos.depth >= depth:
        return qos
    return QoSProfile(depth=depth, reliability=qos.reliability, durability=qos.durability,
                      history=qos.history)


def _plain(value):
    """Return ``value`` with tuples as lists (JSON round trip gives lists back)."""
    return list(value) if isinstance(value, tuple) else value


# -- replay --------------------------------------------------------------------------------------

def _scenario(recording):
    """Return the LaunchOptions, ObstacleMap and Vehicle recorded in ``recording``."""
    from ..core.fileio import parse_yaml
    from ..core.maps import map_from_mapping
    from ..core.vehicle import load_vehicle, vehicle_from_mapping
    from .launcher import LaunchOptions
    meta = recording.metadata.get(SCENARIO_METADATA)
    if meta is None or MAP_ATTACHMENT not in recording.attachments:
        raise RecordingError(f'{recording.path!r}: no {SCENARIO_METADATA} metadata or map '
                             f'attachment (not written by quad-emergency launch --record)')
    try:
        values = {key: json.loads(meta[key]) for key in SCENARIO_FIELDS}
    except (KeyError, ValueError) as exc:
        raise RecordingError(f'{recording.path!r}: {SCENARIO_METADATA} metadata is incomplete '
                             f'or not JSON: {exc}') from None
    for key in ('start', 'failed_rotors', 'wind'):
        if values[key] is not None:
            values[key] = tuple(values[key])
    opts = LaunchOptions(**values)
    where = f'{recording.path}: attachment {MAP_ATTACHMENT}'
    obstacle_map = map_from_mapping(parse_yaml(recording.attachments[MAP_ATTACHMENT].decode()),
                                    where=where)
    vehicle_text = recording.attachments.get(VEHICLE_ATTACHMENT)
    vehicle = load_vehicle() if vehicle_text is None else vehicle_from_mapping(
        parse_yaml(vehicle_text.decode()), where=f'{recording.path}: {VEHICLE_ATTACHMENT}')
    return opts, obstacle_map, vehicle


class Replayed(NamedTuple):
    """A recording scored again: what ``launch`` returns, with the recorded scenario."""

    result: object          # ScenarioResult, its summary as summary.json
    report: dict            # the launch's own summary keys
    options: object         # LaunchOptions of the recorded run
    obstacle_map: object    # ObstacleMap of the attached map file


def replay(path):
    """Score the flight recorded in ``path`` again; return a :class:`Replayed`.

    The recorded messages of the scored topics go, in the order they were received and with
    their publish times (as the live listener takes them), through the launcher's
    FlightListener, FlightRecorder and
    :func:`~.launcher.score_flight`; /diagnostics gives the nodes' message counts and the
    ``quad_emergency.launch`` metadata the exit codes and the launch's wall time.

    Raises
    ------
    FileNotFoundError
        If ``path`` does not exist.
    RecordingError
        If the file is not an MCAP recording of a launch, a topic has the wrong type, or a
        topic the scoring needs (/sim/truth) carried nothing.
    """
    from .launcher import RECORDED, flight_scoring, score_flight, node_message_counts
    recording = open_recording(path)
    opts, obstacle_map, vehicle = _scenario(recording)
    scenario, recorder, listener = flight_scoring(opts, obstacle_map, vehicle)
    scored = tuple(recorder.inputs) + tuple(RECORDED)
    expected = {t: type_name(convert.converter(t).msg_type) for t in scored}
    expected[DIAGNOSTICS] = type_name(DiagnosticArray)
    for topic, name in expected.items():
        got = recording.types.get(topic)
        if got is not None and got != name:
            raise RecordingError(f'{path!r}: {topic} has type {got}, expected {name}')
    if not recording.counts.get(topics.TRUTH):
        carried = ', '.join(t for t, n in recording.counts.items() if n) or 'none'
        raise RecordingError(f'{path!r}: no messages on {topics.TRUTH} (the scoring needs the '
                             f"simulator's truth; topics with messages: {carried})")
    classes = {t: convert.converter(t).msg_type for t in scored}
    diagnostics = []
    for topic, data, _log_ns, publish_ns in recording.messages(tuple(expected)):
        if topic == DIAGNOSTICS:
            diagnostics.append(deserialize_message(data, DiagnosticArray))
            continue
        wall = publish_ns / 1e9         # as the live listener: when it was published
        try:
            sample = convert.from_msg(topic, deserialize_message(data, classes[topic]),
                                      convert.DEFAULT_FRAMES, wall)
        except convert.MessageError:
            continue                    # the live probe did not pass it on either
        listener(topic, sample, wall)
    end = recording.metadata.get(LAUNCH_METADATA, {})
    codes = json.loads(end.get('exit_codes', '{}'))
    total_wall = json.loads(end.get('launch_wall_time', 'null'))
    restarts = json.loads(end.get('restarts', '[]'))
    counts = {t: recording.counts.get(t, 0) for t in scored}
    result, report = score_flight(scenario, recorder, listener, obstacle_map, counts,
                                  node_message_counts(diagnostics), codes, total_wall,
                                  restarts)
    return Replayed(result, report, opts, obstacle_map)
