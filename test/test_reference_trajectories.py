"""The closed loop against its stored reference trajectories (test/reference/).

The references were produced by the pure-Python implementation before the compiled kernels;
the compiled code must reproduce them: to <= 1e-9 m noise-free, and with noise to the last
bit of the random streams (same generators, same draw order) with the trajectory within the
rounding drift of a closed loop.
"""

import os
import sys

import numpy as np
import pytest

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), 'reference'))
import trajectories  # noqa: E402

#: [m] noise-free: the floats of the compiled code differ from the original in the last bits
#: only (operand order), which a stable closed loop keeps far below this over 10 s
CLEAN_POS_TOL = 1e-9
#: [m] with noise the same draws perturb the loop; the detector's decision must not move
NOISY_POS_TOL = 1e-6
FAST = [name for name in trajectories.CASES]


def _compare(name, tolerance):
    ref = trajectories.load(name)
    run = trajectories.run_case(name)
    assert run['log'].shape == ref['log'].shape, name
    np.testing.assert_array_equal(run['log'][:, 0], ref['log'][:, 0])        # log times
    np.testing.assert_allclose(run['declared'], ref['declared'], rtol=0, atol=1e-12,
                               err_msg=f'{name}: declaration (time, rotors) moved')
    pos_err = np.max(np.abs(run['log'][:, 1:4] - ref['log'][:, 1:4]))
    assert pos_err <= tolerance, f'{name}: position differs by {pos_err:.3g} m'
    scale = np.maximum(1.0, np.max(np.abs(ref['log']), axis=0))
    state_err = np.max(np.abs(run['log'] - ref['log']) / scale)
    assert state_err <= 1e3 * tolerance, f'{name}: state differs by {state_err:.3g} (scaled)'
    return pos_err


@pytest.mark.parametrize('name', FAST)
def test_closed_loop_reproduces_its_reference(name):
    _compare(name, CLEAN_POS_TOL if name.endswith('clean') else NOISY_POS_TOL)


@pytest.mark.slow
def test_the_paper_mission_reproduces_its_reference():
    _compare(trajectories.MISSION, NOISY_POS_TOL)


def test_sensor_noise_streams_are_bitwise_the_reference():
    np.testing.assert_array_equal(trajectories.sensor_streams(),
                                  trajectories.load(trajectories.STREAMS))
