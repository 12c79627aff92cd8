"""The core is ROS-free: importing every core module loads neither rclpy nor a ROS message."""

import os
import pkgutil
import subprocess
import sys

import quad_emergency.core as core


def test_core_imports_no_ros():
    names = [m.name for m in pkgutil.walk_packages(core.__path__, 'quad_emergency.core.')]
    assert 'quad_emergency.core.trim' in names and 'quad_emergency.core.control.lqr' in names
    ros = ('rclpy', 'geometry_msgs', 'nav_msgs', 'sensor_msgs', 'std_msgs', 'rosidl_runtime_py')
    code = ('import importlib, sys\n'
            f'for n in {names!r}: importlib.import_module(n)\n'
            f'bad = sorted(m for m in sys.modules if m.split(".")[0] in {ros!r})\n'
            'print(",".join(bad))\n')
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         timeout=120, env=dict(os.environ))
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == '', f'core modules pulled in ROS: {out.stdout}'
