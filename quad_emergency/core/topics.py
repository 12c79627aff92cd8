"""The topic contract: every topic the components exchange, in one table.

The in-process bus (:mod:`.graph`) and the ROS 2 node graph (``quad_emergency.ros``) both wire
the components by these names, so the two cannot drift; ``docs/ros.md`` documents the same
table (a test holds the two equal).

Each :class:`Topic` names its core signal (:mod:`.signals`), the ROS message type, the QoS
class (``sensor``: best effort, keep last ``depth``; ``command``: reliable, keep last;
``latched``: reliable + transient local, depth 1, so late joiners get the last value;
``events``: reliable + transient local with a deeper history), the nominal rate, the frame,
the publisher and the subscribers.

The ``/quad/*`` topics are the vehicle boundary: the simulator node publishes and subscribes
exactly these (plus ``/clock`` and the simulator-only ``/sim/*``), and a bridge to a real
autopilot that does the same replaces it with no other change.
"""

from dataclasses import dataclass

SENSOR, COMMAND, LATCHED, EVENTS = 'sensor', 'command', 'latched', 'events'

SIMULATOR = 'simulator'
DETECTOR = 'fault_detector'
CONTROLLER = 'trim_controller'
SELECTOR = 'landing_spot_selector'
PLANNER = 'rrt_planner'
GUIDANCE = 'emergency_guidance'
#: Node names, in start-up order.
NODES = (SIMULATOR, DETECTOR, CONTROLLER, SELECTOR, PLANNER, GUIDANCE)


@dataclass(frozen=True)
class Topic:
    """One row of the contract (see the module docstring)."""

    name: str
    signal: str            # class name in core.signals ('' for /clock, /map/obstacles, /gvd)
    msg_type: str          # ROS 2 type, 'package/Message'
    qos: str               # SENSOR, COMMAND, LATCHED or EVENTS
    depth: int
    rate: str              # nominal rate, for the docs ('1 kHz', 'on change', ...)
    frame: str             # frame_id of the header ('' if none)
    publisher: str
    subscribers: tuple
    description: str


CLOCK = '/clock'
IMU = '/quad/imu'
ODOM = '/quad/odom'
ROTOR_SPEEDS = '/quad/rotor_speeds'
ROTOR_COMMAND = '/quad/rotor_command'
BATTERY = '/quad/battery'
SETPOINT = '/quad/setpoint'
FAULT = '/emergency/fault'
TRIM = '/emergency/trim'
PLAN_REQUEST = '/emergency/plan_request'
LANDING_SPOT = '/emergency/landing_spot'
PATH = '/emergency/path'
STATUS = '/emergency/status'
STATE = '/emergency/state'
GVD = '/emergency/gvd'
OBSTACLES = '/map/obstacles'
TRUTH = '/sim/truth'
TRUTH_ROTORS = '/sim/rotor_speeds'
TOUCHDOWN = '/sim/touchdown'
DIAGNOSTICS = '/diagnostics'
#: Publisher of /diagnostics (not a node name: every node publishes its own report there).
EVERY_NODE = 'every node'

TOPICS = (
    Topic(CLOCK, '', 'rosgraph_msgs/Clock', SENSOR, 1, '20 Hz (clock_period)', '',
          SIMULATOR, (DETECTOR, CONTROLLER, SELECTOR, PLANNER, GUIDANCE),
          'simulated time; every other node runs with use_sim_time'),
    Topic(IMU, 'ImuSample', 'sensor_msgs/Imu', SENSOR, 50, '1 kHz', 'base_link',
          SIMULATOR, (DETECTOR,),
          'gyro [rad/s] and specific force [m/s^2] (REP-145: +g at rest), body FLU'),
    Topic(ODOM, 'OdometrySample', 'nav_msgs/Odometry', SENSOR, 5, '500 Hz', 'map',
          SIMULATOR, (CONTROLLER, GUIDANCE),
          'state estimate: pose map -> base_link (ENU), twist in base_link (REP-105)'),
    Topic(ROTOR_SPEEDS, 'RotorSpeeds', 'sensor_msgs/JointState', SENSOR, 50, '1 kHz', '',
          SIMULATOR, (DETECTOR, CONTROLLER),
          'ESC telemetry: rotor_1..rotor_4, signed velocity [rad/s] about body z'),
    Topic(ROTOR_COMMAND, 'RotorSpeeds', 'sensor_msgs/JointState', COMMAND, 10, '500 Hz',
          '', CONTROLLER, (SIMULATOR, DETECTOR),
          'rotor_1..rotor_4 signed speed commands [rad/s], stamped with the time they hold '
          'from'),
    Topic(BATTERY, 'BatterySample', 'sensor_msgs/BatteryState', SENSOR, 1, '10 Hz', '',
          SIMULATOR, (SELECTOR,), 'voltage [V], charge [Ah] left, capacity [Ah]'),
    Topic(SETPOINT, 'Setpoint', 'trajectory_msgs/MultiDOFJointTrajectory', COMMAND, 1,
          '100 Hz', 'map', GUIDANCE, (CONTROLLER,),
          'one point: position [m] and velocity feed-forward [m/s], world ENU'),
    Topic(FAULT, 'FaultStatus', 'diagnostic_msgs/DiagnosticArray', LATCHED, 1,
          'on change, 40 Hz heartbeat', '', DETECTOR, (CONTROLLER, GUIDANCE),
          'failed rotors, detection time, confidence, IMU trust'),
    Topic(TRIM, 'TrimStatus', 'diagnostic_msgs/DiagnosticArray', LATCHED, 1, 'on a fault',
          '', CONTROLLER, (DETECTOR, SELECTOR, GUIDANCE),
          'the relaxed hover flown: yaw rate [rad/s], power [W], spin axis, rotor speeds'),
    Topic(PLAN_REQUEST, 'PlanRequest', 'geometry_msgs/PoseStamped', LATCHED, 1,
          'on a fault, on replanning', 'map', GUIDANCE, (SELECTOR, PLANNER),
          'start of the emergency path [m]; its stamp identifies the request'),
    Topic(LANDING_SPOT, 'LandingSpotSample', 'geometry_msgs/PoseStamped', LATCHED, 1,
          'per request', 'map', SELECTOR, (PLANNER, GUIDANCE),
          'GVD spot of least J = a/r + b d within the energy horizon [m]'),
    Topic(PATH, 'PathSample', 'nav_msgs/Path', LATCHED, 1, 'per request', 'map', PLANNER,
          (GUIDANCE,), 'RRT* path, shortened, from the request start to the spot [m]'),
    Topic(STATUS, 'ComponentStatus', 'diagnostic_msgs/DiagnosticArray', EVENTS, 10,
          'per result', '', f'{SELECTOR}, {PLANNER}', (GUIDANCE,),
          'typed results (OK / ERROR with a code) answering each plan request'),
    Topic(STATE, 'GuidanceState', 'std_msgs/String', LATCHED, 1, 'on change', '', GUIDANCE,
          (), 'guidance phase: hold, stabilize, follow, descend, safe_hold, touchdown'),
    Topic(GVD, '', 'nav_msgs/OccupancyGrid', LATCHED, 1, 'once', 'map', SELECTOR, (),
          'ground grid: 100 under obstacles, 0 on the GVD, 50 elsewhere'),
    Topic(OBSTACLES, '', 'visualization_msgs/MarkerArray', LATCHED, 1, 'once', 'map',
          SELECTOR, (), 'the cuboid obstacles of the map'),
    Topic(TRUTH, 'OdometrySample', 'nav_msgs/Odometry', SENSOR, 10, '100 Hz', 'map',
          SIMULATOR, (), 'simulator only: noise-free state, for recording and scoring'),
    Topic(TRUTH_ROTORS, 'RotorSpeeds', 'sensor_msgs/JointState', SENSOR, 10, '100 Hz', '',
          SIMULATOR, (), 'simulator only: true rotor speeds [rad/s], with /sim/truth'),
    Topic(TOUCHDOWN, 'TouchdownSample', 'nav_msgs/Odometry', LATCHED, 1, 'once', 'map',
          SIMULATOR, (), 'simulator only: position and world velocity at first contact'),
    Topic(DIAGNOSTICS, 'ComponentStatus', 'diagnostic_msgs/DiagnosticArray', COMMAND, 10,
          '1 Hz', '', EVERY_NODE, (),
          "each node's health: OK / WARN (rejected input) / ERROR (failed handler); "
          'messages received, published, rejected per topic, the last problem'),
)

BY_NAME = {t.name: t for t in TOPICS}

#: The vehicle boundary: what a simulator or an autopilot bridge publishes / subscribes.
VEHICLE_OUTPUTS = (IMU, ODOM, ROTOR_SPEEDS, BATTERY)
VEHICLE_INPUTS = (ROTOR_COMMAND,)


def topic(name):
    """Return the :class:`Topic` called ``name`` (raise KeyError naming it if unknown)."""
    try:
        return BY_NAME[name]
    except KeyError:
        raise KeyError(f'unknown topic {name!r}; known: {", ".join(BY_NAME)}') from None


def published_by(node):
    """Return the topics ``node`` publishes, in table order."""
    return tuple(t.name for t in TOPICS if node in [p.strip() for p in t.publisher.split(',')])


def subscribed_by(node):
    """Return the topics ``node`` subscribes to, in table order."""
    return tuple(t.name for t in TOPICS if node in t.subscribers)


def publishers_of(name):
    """Return the node names the contract gives as publishers of topic ``name``."""
    row = topic(name)
    return () if row.publisher == EVERY_NODE else \
        tuple(p.strip() for p in row.publisher.split(','))


def peers(node, nodes):
    """Return the contract endpoints ``node`` must be matched with among ``nodes``.

    ``({input topic: its publishers among nodes}, {output topic: its subscribers among
    nodes})``, topics without any left out; ``node`` itself does not count.
    """
    others = set(nodes) - {node}
    inputs = {name: sum(p in others for p in publishers_of(name))
              for name in subscribed_by(node)}
    outputs = {name: sum(s in others for s in topic(name).subscribers)
               for name in published_by(node)}
    return ({k: n for k, n in inputs.items() if n}, {k: n for k, n in outputs.items() if n})


_QOS_TEXT = {SENSOR: 'best effort, keep last {d}', COMMAND: 'reliable, keep last {d}',
             LATCHED: 'reliable, transient local, keep last {d}',
             EVENTS: 'reliable, transient local, keep last {d}'}


def markdown_table():
    """Return the contract as the Markdown table of docs/ros.md (a test holds them equal)."""
    rows = ['| topic | type | QoS | rate | frame | publisher | subscribers | carries |',
            '|---|---|---|---|---|---|---|---|']
    for t in TOPICS:
        rows.append(f'| `{t.name}` | {t.msg_type} | {_QOS_TEXT[t.qos].format(d=t.depth)} | '
                    f'{t.rate} | {t.frame or "-"} | {t.publisher} | '
                    f'{", ".join(t.subscribers) or "(recorders, tools)"} | {t.description} |')
    return '\n'.join(rows) + '\n'
