"""The compiled kernels: the same floats with and without numba, and against closed forms."""

import json
import os
import subprocess
import sys

import numpy as np

from quad_emergency.core.dynamics import make_state
from quad_emergency.core.kernels import params, rigid_body, rotor
from quad_emergency.core.sim import SimConfig, Simulator

SCRIPT = """
import json
from quad_emergency.core.dynamics import make_state
from quad_emergency.core.sim import SimConfig, Simulator
from quad_emergency.core.trim import solve_relaxed_hover
from quad_emergency.core.vehicle import load_vehicle
v = load_vehicle()
sol = solve_relaxed_hover(v, (4,), 0.0)
sim = Simulator(v, SimConfig(seed=3, turbulence_std=(0.5, 0.5, 0.2)),
                make_state((0.0, 0.0, 30.0), omega_b=sol.omega_body,
                           rotor_speed=sol.rotor_speeds))
for _ in range(300):
    sim.step(sol.rotor_speeds)
imu = sim.imu()
print(json.dumps([float(c).hex() for c in list(sim.state) + list(imu.accel_b)]))
"""


def _run(disable_jit):
    env = dict(os.environ, NUMBA_DISABLE_JIT='1' if disable_jit else '0')
    done = subprocess.run([sys.executable, '-c', SCRIPT], env=env, capture_output=True,
                          text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout.strip().splitlines()[-1])


def test_numba_disabled_runs_the_same_code_to_the_last_bit():
    assert _run(disable_jit=True) == _run(disable_jit=False)


def test_hover_speeds_balance_the_weight_and_the_yaw_moment(vehicle):
    vp = params.pack_vehicle(vehicle)
    f = vehicle.mass * vehicle.gravity / 4.0 / np.cos(0.4)     # shipped tilts are +-0.4 rad
    speeds = np.array([rotor.speed_for_thrust(vp, f, i, 0.0, 0.0) for i in range(4)])
    out = np.zeros(10)
    rotor.wrench(vp, speeds, 0.0, 0.0, 0.0, np.ones(4), out)
    np.testing.assert_allclose(out[6:], f, rtol=1e-12)              # eq. (prop_f) inverted
    np.testing.assert_allclose(out[2], vehicle.mass * vehicle.gravity, rtol=1e-12)
    np.testing.assert_allclose(out[3:6], 0.0, atol=1e-12)            # symmetric: no moment


def test_free_fall_from_rest_follows_the_closed_form(vehicle):
    vp = params.pack_vehicle(vehicle)
    s = make_state((0.0, 0.0, 100.0))
    out, sf = np.empty(17), np.empty(3)
    rigid_body.rk4(vp, s, 0.1, np.zeros(4), np.zeros(3), np.ones(4), out, sf,
                   np.empty(rigid_body.RK4_WORK))
    # z = z0 - g t^2 / 2 but for the drag of the speed gained within the step...
    assert abs(out[2] - (100.0 - 0.5 * vehicle.gravity * 0.01)) < 1e-3
    np.testing.assert_allclose(sf, 0.0, atol=0)                      # ...and nothing to feel


def test_command_limit_respects_spin_stop_and_nan(vehicle):
    sim = Simulator(vehicle, SimConfig(), make_state((0.0, 0.0, 10.0)))
    wmax = vehicle.max_rotor_speed
    spin = vehicle.spin
    cmd = (2 * wmax * spin[0], -100.0 * spin[1], float('nan'), 300.0 * spin[3])
    assert sim.limit_command(cmd) == (wmax * spin[0], 0.0, 0.0, 300.0 * spin[3])
    sim.schedule_failure((4,), 0.0)
    sim.step(cmd)
    assert sim.rotor_command[3] == 0.0


DETECTOR_SCRIPT = """
import json
import numpy as np
from quad_emergency.core.detection import RotorFailureDetector
from quad_emergency.core.signals import ImuSample, RotorSpeeds
from quad_emergency.core.trim import nominal_hover_speeds
from quad_emergency.core.vehicle import load_vehicle
v = load_vehicle()
det = RotorFailureDetector(v)
hover = np.array(nominal_hover_speeds(v))
rng = np.random.default_rng(5)
det.update_telemetry(RotorSpeeds(0.0, hover.copy()))          # before the motor model starts
out = []
for k in range(1, 400):
    t = 0.001 * k
    if k % 2 == 1:
        out.append(det.update_command(RotorSpeeds(t, hover * rng.uniform(0.9, 1.1, 4))))
    if k % 5 == 0:
        slow = hover * np.array([1.0, 1.0, 1.0, 0.2 if k > 300 else 1.0])
        out.append(det.update_telemetry(RotorSpeeds(t, slow)))
    out.append(det.update_imu(ImuSample(t, rng.normal(0.0, 0.01, 3),
                                        np.array([0.0, 0.0, 9.81]) + rng.normal(0.0, 0.1, 3))))
out.append(det.update_command(RotorSpeeds(0.1, hover)))        # out of order: refused
out.append(det.update_telemetry(RotorSpeeds(0.1, hover)))
print(json.dumps([out, det._esc_count, det.rejected, det._t_esc, det._t_cmd, det._armed_at,
                  float(det.max_statistic).hex(), det.residual]))
"""


def test_numba_disabled_runs_the_detector_s_bookkeeping_the_same():
    """Commands, telemetry (deficit counts, order checks) and IMU samples, with and without JIT."""
    runs = []
    for disable in ('1', '0'):
        done = subprocess.run([sys.executable, '-c', DETECTOR_SCRIPT],
                              env=dict(os.environ, NUMBA_DISABLE_JIT=disable),
                              capture_output=True, text=True, timeout=600)
        assert done.returncode == 0, done.stderr
        runs.append(json.loads(done.stdout.strip().splitlines()[-1]))
    assert runs[0] == runs[1]
    out, counts, rejected = runs[1][:3]
    assert out[-2:] == [False, False] and rejected['out_of_order'] == 2
    assert counts[3] > 0 and counts[:3] == [0, 0, 0]            # rotor 4 reads slow


def test_c_view_is_a_c_ordered_view_compiled_and_not():
    from numba import njit

    from quad_emergency.core.kernels.jit import c_view

    @njit
    def compiled(flat):
        view = c_view(flat[2:14], (2, 3, 2))
        view[1, 2, 1] = -1.0
        return view.copy()
    flat = np.arange(16.0)
    expected = flat[2:14].reshape(2, 3, 2).copy()
    expected[1, 2, 1] = -1.0
    np.testing.assert_array_equal(compiled(flat), expected)
    assert flat[13] == -1.0                                     # written through the view
    np.testing.assert_array_equal(c_view(flat[2:14], (2, 3, 2)), expected)


def test_borrow_is_the_same_array_without_reference_counts():
    import re

    from numba import njit

    from quad_emergency.core.kernels.jit import borrow

    @njit(inline='always')
    def branchy(a, out, flag):          # a branch: numba's pruning keeps the counts here
        if flag > 0:
            for j in range(3):
                out[j] = 2.0 * a[j]
        else:
            out[0] = -1.0

    def loop(borrowed):
        @njit
        def run(x, y, n):
            if borrowed:
                x, y = borrow(x), borrow(y)
            for k in range(n):
                branchy(x[1:4], y[::2], k & 1)
        return run
    counts = []
    for borrowed in (False, True):
        x, y = np.arange(6.0), np.zeros(8)
        run = loop(borrowed)
        run(x, y, 2)
        np.testing.assert_array_equal(y, [2.0, 0.0, 4.0, 0.0, 6.0, 0.0, 0.0, 0.0])
        body = next(iter(run.inspect_llvm().values())).split('define ')[1]
        counts.append(len(re.findall(r'call void @NRT_(?:incref|decref)', body)))
    assert counts[0] > 0 and counts[1] == 0, counts
    a = np.arange(3.0)
    assert borrow(a) is a                                       # Python: the array itself


def test_the_kernel_cache_is_keyed_on_every_kernel_source(tmp_path):
    import numba
    from quad_emergency.core.kernels import jit
    # the running process caches where cache_dir() says, named by the sources as they are now
    assert numba.config.CACHE_DIR == jit.cache_dir()
    assert os.path.basename(jit.cache_dir()) == 'numba-' + jit.source_key()
    (tmp_path / 'a.py').write_text('x = 1\n')
    (tmp_path / 'b.py').write_text('y = 2\n')
    key = jit.source_key(str(tmp_path))
    assert jit.source_key(str(tmp_path)) == key                  # deterministic
    (tmp_path / 'b.py').write_text('y = 3\n')                   # a change in any file ...
    assert jit.source_key(str(tmp_path)) != key                 # ... is a new cache
    assert jit.cache_dir(str(tmp_path), base='/c') == f'/c/numba-{jit.source_key(str(tmp_path))}'
