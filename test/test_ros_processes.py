"""ProcessGroup, the domain lock and python_node_argv (quad_emergency.ros), real children."""

import io
import signal
import sys
import threading
import time

import pytest

from quad_emergency.ros import domain
from quad_emergency.ros.processes import SIGINT_EXIT_CODES, ProcessGroup, python_node_argv

PY = sys.executable
IGNORE_SIGINT = ('import signal, sys, time\n'
                 'signal.signal(signal.SIGINT, signal.SIG_IGN)\n'
                 'print("ignoring", flush=True)\n'
                 'while True: time.sleep(1)\n')
IGNORE_ALL = IGNORE_SIGINT.replace('signal.signal(signal.SIGINT, signal.SIG_IGN)',
                                   'signal.signal(signal.SIGINT, signal.SIG_IGN); '
                                   'signal.signal(signal.SIGTERM, signal.SIG_IGN)')
# a child whose own child (same process group, ignoring SIGINT) would outlive it
GRANDPARENT = ('import subprocess, sys\n'
               'p = subprocess.Popen([sys.executable, "-c", "import signal, time; '
               'signal.signal(signal.SIGINT, signal.SIG_IGN); time.sleep(60)"])\n'
               'print("grandchild", p.pid, flush=True)\n'
               'p.wait()\n')


def gone(pid, timeout=2.0):
    """Return True once ``pid`` is dead (a zombie awaiting its reaper counts as dead)."""
    deadline = time.monotonic() + timeout
    while True:
        try:
            with open(f'/proc/{pid}/stat') as stat:
                if stat.read().rsplit(')', 1)[1].split()[0] == 'Z':
                    return True
        except FileNotFoundError:
            return True
        if time.monotonic() > deadline:
            return False
        threading.Event().wait(0.01)   # re-check the condition; a killed process dies fast


def test_output_is_prefixed_and_env_is_set():
    out = io.StringIO()
    with ProcessGroup(domain_id=42, output=out) as group:
        group.start('talker', [PY, '-c', 'import os, sys; print("hi"); '
                               'print(os.environ["ROS_DOMAIN_ID"], '
                               'os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"], file=sys.stderr)'])
        assert group.wait('talker') == 0
    assert out.getvalue().splitlines() == ['[talker] hi', '[talker] 42 LOCALHOST']


def test_poll_reports_a_dead_child_with_its_exit_code():
    with ProcessGroup(output=io.StringIO()) as group:
        group.start('crasher', [PY, '-c', 'import sys; sys.exit(3)'])
        group.start('sleeper', [PY, '-c', 'import time; print("up", flush=True); time.sleep(60)'])
        group.wait_for_line('sleeper', 'up')
        group.wait('crasher')
        assert group.poll() == [('crasher', 3)]
        codes = group.stop(timeout=5.0)
    assert codes['sleeper'] in SIGINT_EXIT_CODES and codes['crasher'] == 3


def test_stop_escalates_from_sigint_to_sigterm_and_sigkill():
    with ProcessGroup(output=io.StringIO()) as group:
        group.start('stubborn', [PY, '-c', IGNORE_SIGINT])
        group.start('deaf', [PY, '-c', IGNORE_ALL])
        group.wait_for_line('stubborn', 'ignoring')
        group.wait_for_line('deaf', 'ignoring')
        pids = [group.pid(n) for n in group.names]
        codes = group.stop(timeout=0.5)
    assert codes == {'stubborn': -signal.SIGTERM, 'deaf': -signal.SIGKILL}
    assert group.escalated == {'stubborn': 'SIGTERM', 'deaf': 'SIGKILL'}
    assert all(gone(pid) for pid in pids)


def test_no_orphans_when_the_leader_exits_on_sigint():
    with ProcessGroup(output=io.StringIO()) as group:
        group.start('parent', [PY, '-c', GRANDPARENT])
        line = group.wait_for_line('parent', 'grandchild')
        grandchild = int(line.split()[1])
        group.stop(timeout=2.0)
    assert gone(grandchild), f'grandchild {grandchild} outlived the group'


def test_context_manager_stops_children_on_an_exception():
    with pytest.raises(RuntimeError, match='boom'):
        with ProcessGroup(output=io.StringIO()) as group:
            group.start('sleeper', [PY, '-c', 'import time; print("up", flush=True); '
                                    'time.sleep(60)'])
            group.wait_for_line('sleeper', 'up')
            pid = group.pid('sleeper')
            raise RuntimeError('boom')
    assert gone(pid) and group.poll()[0][1] in SIGINT_EXIT_CODES


def test_wait_for_line_names_the_child_on_timeout():
    with ProcessGroup(output=io.StringIO()) as group:
        group.start('quiet', [PY, '-c', 'print("nothing useful")'])
        with pytest.raises(TimeoutError, match=r'^quiet: no matching output.*nothing useful'):
            group.wait_for_line('quiet', 'ready', timeout=5.0)


def test_python_node_argv():
    argv = python_node_argv('pkg.mod', 'n1', {'gain': 2.0, 'on': True, 'v': [1, 2]}, 'p.yaml')
    assert argv == [PY, '-m', 'pkg.mod', '--ros-args', '-r', '__node:=n1', '--params-file',
                    'p.yaml', '-p', 'gain:=2.0', '-p', 'on:=true', '-p', 'v:=[1,2]']


def test_reserved_domains_are_distinct_and_freed_on_release():
    first, lock1 = domain.reserve_domain_id()
    second, lock2 = domain.reserve_domain_id()
    assert first != second and {first, second} <= set(domain.DOMAIN_IDS)
    with pytest.raises(RuntimeError, match='no free ROS domain id'):
        domain.reserve_domain_id(candidates=[first])
    lock1.release()
    again, lock3 = domain.reserve_domain_id(candidates=[first])
    assert again == first
    lock2.release()
    lock3.release()


def test_restart_reruns_the_command_line_of_a_child_that_exited():
    with ProcessGroup(output=io.StringIO()) as group:
        group.start('once', [PY, '-c', 'import os; print("pid", os.getpid(), flush=True)'])
        assert group.wait('once') == 0
        first = group.pid('once')
        with pytest.raises(ValueError, match='has exited'):
            group.start('twice', [PY, '-c', 'import time; time.sleep(60)'])
            group.restart('twice')              # still running
        group.restart('once')
        assert group.wait('once') == 0 and group.pid('once') != first
        assert group.starts('once') == 2
        assert [line for line in group.output('once') if line.startswith('pid')] == \
            [f'pid {first}', f'pid {group.pid("once")}']


def test_the_supervisor_restarts_with_a_doubling_backoff_then_gives_up():
    from quad_emergency.ros.supervision import (FATAL, RESTART, NodeLost, RestartLimits,
                                                Supervisor)
    lines = []
    limits = RestartLimits(max_restarts=2, backoff=0.05, max_backoff=0.08)
    assert [limits.delay(k) for k in range(3)] == [0.05, 0.08, 0.08]
    with ProcessGroup(output=io.StringIO()) as group:
        group.start('flaky', [PY, '-c', 'import sys; sys.exit(5)'])
        supervisor = Supervisor(group, limits, lines.append, lambda: 1.5,
                                policy={'flaky': RESTART, 'vital': FATAL, 'misconfigured':
                                        RESTART})
        deadline = time.monotonic() + 30.0
        while len(supervisor.events) < 3 and time.monotonic() < deadline:
            supervisor.check()
            threading.Event().wait(0.01)
        assert [e['action'] for e in supervisor.events] == ['restart', 'restart', 'gave_up']
        assert all(e['exit_code'] == 5 and e['died_sim'] == 1.5 for e in supervisor.events)
        assert group.starts('flaky') == 3 and supervisor.restarts() == {'flaky': 2}
        gaps = [e['restarted_wall'] - e['died_wall'] for e in supervisor.events[:2]]
        assert gaps[0] >= 0.05 and gaps[1] >= 0.08, gaps
        group.start('misconfigured', [PY, '-c', 'import sys; sys.exit(2)'])
        group.wait('misconfigured')
        with pytest.raises(NodeLost, match=r'misconfigured exited with code 2 \(its '
                                           r'configuration is bad\)'):
            supervisor.check()
        group.start('vital', [PY, '-c', 'import sys; sys.exit(1)'])
        group.wait('vital')
        with pytest.raises(NodeLost, match=r'node vital exited with code 1 \(policy: fatal\)'):
            supervisor.check()


def test_launch_refuses_an_out_that_is_a_file_before_starting_anything(tmp_path):
    from quad_emergency.core.vehicle import _find_data_file
    from quad_emergency.ros.launcher import LaunchError, LaunchOptions, launch
    afile = tmp_path / 'not_a_folder'
    afile.write_text('x')
    opts = LaunchOptions(map_file=_find_data_file('maps', 'single_box.yaml'),
                         start=(20.0, 20.0, 30.0), out=str(afile))
    with pytest.raises(LaunchError, match='is an existing file, not a folder'):
        launch(opts, log=lambda *_: None)
    assert afile.read_text() == 'x'


def test_the_launch_points_fast_dds_at_the_shipped_profile_which_it_accepts(monkeypatch):
    import os
    import subprocess
    from quad_emergency.ros.launcher import FASTDDS_PROFILE_VARIABLES, use_fastdds_profile
    for name in FASTDDS_PROFILE_VARIABLES:
        monkeypatch.delenv(name, raising=False)
    use_fastdds_profile()
    path = os.environ[FASTDDS_PROFILE_VARIABLES[0]]
    assert path.endswith(os.path.join('config', 'fastdds.xml')) and os.path.isfile(path)
    assert all(os.environ[name] == path for name in FASTDDS_PROFILE_VARIABLES)
    monkeypatch.setenv(FASTDDS_PROFILE_VARIABLES[0], '/mine.xml')   # the user's own: kept
    use_fastdds_profile()
    assert os.environ[FASTDDS_PROFILE_VARIABLES[0]] == '/mine.xml'
    # Fast DDS parses it: a reliable publisher is created without an XML parser error
    code = ('import rclpy; from std_msgs.msg import Int32; rclpy.init(); '
            'n = rclpy.create_node("xml_check"); n.create_publisher(Int32, "/x", 1); '
            'n.destroy_node(); rclpy.shutdown()')
    env = dict(os.environ, **{name: path for name in FASTDDS_PROFILE_VARIABLES},
               ROS_DOMAIN_ID=str(domain.reserve_domain_id()[0]))
    done = subprocess.run([sys.executable, '-c', code], env=env, capture_output=True, text=True,
                          timeout=60)
    log = done.stdout + done.stderr                  # Fast DDS logs its errors to stdout
    assert done.returncode == 0, log
    assert 'XMLPARSER' not in log and 'Error' not in log, log
