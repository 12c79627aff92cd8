"""The package builds in a colcon workspace and its nodes start as ``ros2 run`` starts them."""

import os
import shutil
import subprocess
import sys

import pytest

from quad_emergency.core.topics import NODES

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
COLCON = shutil.which('colcon', path=os.path.dirname(sys.executable) + os.pathsep
                      + os.environ.get('PATH', ''))


@pytest.fixture(scope='module')
def workspace(tmp_path_factory):
    """Build the checkout (its git-tracked files) in a fresh workspace; return its path."""
    if COLCON is None:
        pytest.fail('colcon is not installed (the test extra installs colcon-core and '
                    'colcon-ros)')
    ws = tmp_path_factory.mktemp('ws')
    src = ws / 'src' / 'quad_emergency'
    files = subprocess.run(['git', 'ls-files'], cwd=ROOT, capture_output=True, text=True,
                           check=True).stdout.split()
    for name in files:
        (src / name).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(os.path.join(ROOT, name), src / name)
    env = dict(os.environ, PATH=os.path.dirname(sys.executable) + os.pathsep + os.environ['PATH'])
    build = subprocess.run([COLCON, 'build', '--base-paths', 'src'], cwd=ws, env=env,
                           capture_output=True, text=True, timeout=300)
    assert build.returncode == 0, build.stdout[-2000:] + build.stderr[-2000:]
    return ws


@pytest.mark.ros
def test_colcon_installs_every_node_where_ros2_run_looks(workspace):
    lib = workspace / 'install' / 'quad_emergency' / 'lib' / 'quad_emergency'
    assert sorted(os.listdir(lib)) == sorted(NODES + ('quad-emergency',))
    share = workspace / 'install' / 'quad_emergency' / 'share' / 'quad_emergency'
    for name in ('package.xml', 'config/mission.yaml', 'maps/paper_city.yaml'):
        assert (share / name).is_file(), name
    index = workspace / 'install' / 'quad_emergency' / 'share' / 'ament_index' / \
        'resource_index' / 'packages' / 'quad_emergency'
    assert index.is_file()


@pytest.mark.ros
def test_an_installed_node_starts_with_ros_args_as_ros2_run_would(workspace):
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.qos import QoSProfile
    from quad_emergency.ros.domain import reserve_domain_id
    from quad_emergency.ros.probe import Probe
    domain, lock = reserve_domain_id()
    node = workspace / 'install' / 'quad_emergency' / 'lib' / 'quad_emergency' / 'rrt_planner'
    script = (f'. {workspace}/install/setup.sh && exec {node} --ros-args '
              f'-p map_file:={ROOT}/maps/single_box.yaml -p margin:=5.0')
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    proc = subprocess.Popen(['sh', '-c', script], env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, start_new_session=True)
    try:
        with Probe(domain) as probe:
            probe.subscribe('/diagnostics', DiagnosticArray, QoSProfile(depth=10))
            msg = probe.wait_for('/diagnostics', timeout=60.0, raw=True,
                                 predicate=lambda m: m.status[0].name == 'rrt_planner')
            assert msg.status[0].level == b'\x00', msg      # OK: the node runs
    finally:
        os.killpg(proc.pid, 2)
        out = proc.communicate(timeout=20)[0]
        lock.release()
    assert proc.returncode in (0, 130, -2), out
