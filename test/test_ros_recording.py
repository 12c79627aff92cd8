"""flight.mcap pieces without a flight: schema text, QoS metadata, the Foxglove layout,
replay's bad input, and the times the launcher's listener scores with.

The recording of a real launched flight, and its replay, are tested in test_ros_graph.py.
"""

import json
import os
import re

import yaml
from geometry_msgs.msg import PoseStamped

from quad_emergency import cli
from quad_emergency.core import topics
from quad_emergency.core.vehicle import _find_data_file
from quad_emergency.ros import bag, recording
from quad_emergency.ros.qos import profile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def test_the_schema_is_the_ros2msg_text_with_every_dependency_once():
    text = bag.message_definition(bag.type_name(PoseStamped))
    with open(bag.msg_file('geometry_msgs', 'PoseStamped'), encoding='utf-8') as f:
        assert text.startswith(f.read())
    deps = [line[5:] for line in text.splitlines() if line.startswith('MSG: ')]
    assert sorted(deps) == ['builtin_interfaces/Time', 'geometry_msgs/Point',
                            'geometry_msgs/Pose', 'geometry_msgs/Quaternion', 'std_msgs/Header']
    lines = text.splitlines()
    for i, line in enumerate(lines):
        if line.startswith('MSG: '):
            assert lines[i - 1] == '=' * 80, line
    assert bag.type_name(PoseStamped) == 'geometry_msgs/msg/PoseStamped'


def test_offered_qos_is_rosbag2_yaml_of_the_contract_profile():
    for name in (topics.IMU, topics.ROTOR_COMMAND, topics.PATH):
        offered = yaml.safe_load(bag.offered_qos_yaml(profile(name)))
        qos = profile(name)
        assert offered[0]['reliability'] == qos.reliability.name.lower()
        assert offered[0]['durability'] == qos.durability.name.lower()
        assert offered[0]['history'] == 'keep_last' and offered[0]['depth'] == qos.depth
        assert offered[0]['deadline'] == {'sec': 9223372036, 'nsec': 854775807}


def replay_error(capfd, path, tmp_path):
    """Return the stderr lines of a replay of ``path``, which must exit 2."""
    code = cli.main(['replay', str(path), '--out', str(tmp_path / 'out')])
    err = capfd.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and err[0].startswith('quad-emergency replay: error: '), \
        (code, err)
    assert not (tmp_path / 'out').exists()
    return err[0]


def test_replay_refuses_a_missing_file_and_a_file_that_is_no_mcap(capfd, tmp_path):
    assert 'no such file' in replay_error(capfd, tmp_path / 'none.mcap', tmp_path)
    text = tmp_path / 'notes.mcap'
    text.write_text('not a recording\n')
    assert 'not a readable MCAP file' in replay_error(capfd, text, tmp_path)
    assert 'is a folder' in replay_error(capfd, tmp_path, tmp_path)


def test_replay_refuses_a_recording_without_the_scenario_or_the_truth(capfd, tmp_path):
    path = tmp_path / 'clock_only.mcap'
    writer = bag.BagWriter(str(path), {t: recording.recorded_topics()[t]
                                       for t in (topics.CLOCK,)})
    writer.write(topics.CLOCK, b'\x00\x01\x00\x00' + bytes(8), 1)
    writer.close()
    assert 'not written by quad-emergency launch --record' in replay_error(capfd, path,
                                                                           tmp_path)
    path = tmp_path / 'no_truth.mcap'
    writer = bag.BagWriter(str(path), recording.recorded_topics())
    writer.add_metadata(recording.SCENARIO_METADATA, {
        'map_file': json.dumps('single_box.yaml'), 'vehicle_file': json.dumps(''),
        'start': json.dumps([20.0, 20.0, 30.0]), 'failed_rotors': json.dumps([4]),
        'failure_time': '1.0', 'seed': '0', 'wind': 'null', 'mode': json.dumps('lockstep'),
        'duration': '90.0'})
    with open(_find_data_file('maps', 'single_box.yaml'), 'rb') as f:
        writer.add_attachment(recording.MAP_ATTACHMENT, 'application/yaml', f.read())
    writer.close()
    message = replay_error(capfd, path, tmp_path)
    assert f'no messages on {topics.TRUTH}' in message and 'topics with messages: none' in \
        message, message


def _layout_panels(node):
    """Yield the panel ids of a Foxglove layout tree."""
    if isinstance(node, str):
        yield node
    else:
        yield from _layout_panels(node['first'])
        yield from _layout_panels(node['second'])


def _message_paths(config):
    """Yield every message path (or topic) a Foxglove panel config names."""
    for key, value in config.items():
        if key in ('topicPath', 'value') and isinstance(value, str):
            yield value
        elif key == 'topics' and isinstance(value, dict):
            yield from value
        elif isinstance(value, dict):
            yield from _message_paths(value)
        elif isinstance(value, list):
            for item in value:
                if isinstance(item, dict):
                    yield from _message_paths(item)


def test_the_foxglove_layout_shows_only_recorded_topics_and_every_panel_is_placed():
    path = os.path.join(ROOT, 'docs', 'foxglove', 'emergency_landing.json')
    with open(path, encoding='utf-8') as f:
        layout = json.load(f)
    placed = sorted(_layout_panels(layout['layout']))
    assert placed == sorted(layout['configById']), placed
    recorded = recording.recorded_topics()
    named = set()
    for config in layout['configById'].values():
        for message_path in _message_paths(config):
            topic = re.match(r'(/[A-Za-z0-9_/]+?)(?:\.|\[|$)', message_path).group(1)
            assert topic in recorded, (message_path, sorted(recorded))
            named.add(topic)
    for topic in (topics.OBSTACLES, topics.GVD, topics.LANDING_SPOT, topics.PATH,
                  recording.FLOWN_PATH, recording.SPIN_AXIS, topics.TRUTH_ROTORS, topics.FAULT,
                  topics.STATE):
        assert topic in named, topic


def test_the_listener_dates_a_message_by_its_publication_not_its_arrival():
    """A declaration the recorder's reader heard late (after later truth samples) keeps the
    wall and simulated time at which it was published: the launch's timing figures are the
    graph's, not the recorder's (its reader may match the writer a second late)."""
    import numpy as np
    from quad_emergency.core.signals import FaultStatus, OdometrySample
    from quad_emergency.ros.launcher import FlightListener, LaunchOptions, flight_scoring
    from quad_emergency.core.maps import load_map
    from quad_emergency.core.vehicle import load_vehicle
    box = _find_data_file('maps', 'single_box.yaml')
    opts = LaunchOptions(map_file=box, start=(20.0, 20.0, 30.0), failure_time=1.0, out='')
    _, _, listener = flight_scoring(opts, load_map(box), load_vehicle())
    assert isinstance(listener, FlightListener)
    for k in range(5):                                # truth at 100 Hz, 1 s .. 1.04 s
        t = 1.0 + 0.01 * k
        listener(topics.TRUTH, OdometrySample(t, np.array([20.0, 20.0, 30.0]), np.zeros(3),
                                              np.array([1.0, 0.0, 0.0, 0.0]), np.zeros(3)),
                 100.0 + 0.005 * k)
    fault = FaultStatus(1.006, (4,), 1.0, 1.006, 1.006)
    listener(topics.FAULT, fault, 100.012)            # published between truth 2 and 3
    wall, sim, sample = listener.first(topics.FAULT, lambda s: s.fault)
    assert (wall, sim, sample) == (100.012, 1.02, fault)
    assert listener.sim_at(99.0) is None and listener.sim_at(101.0) == 1.04
