"""Reference trajectories of the closed loop, frozen from the pure-Python implementation.

Each case runs the scenario runner (simulator, detector or oracle, controller on the
in-process bus) and keeps the recorder's truth log (t, pos_w, vel_w, quat_wxyz, omega_b,
rotor speeds; 17 columns) plus the declaration. ``trajectories.npz`` holds the result of
:func:`run_case` for every case as produced on 2026-12-15 by the numpy/float implementation,
before the compiled kernels; test_reference_trajectories.py runs the same cases with the
current code and compares. Regenerate only for an intended change of the physics or the laws
(``python test/reference/trajectories.py``), and say so in the commit.

The slow components' latency is fixed (not measured wall time) so that a run is a function of
its seed alone. The sensors and the controller are those of 2026-12-15 (:data:`IDEAL_SENSORS`:
a gyro that never saturates, the sensor at the centre of mass, no odometry latency;
:data:`CONTROLLER`: no ESC telemetry, no yaw model, no integrals); the realistic defaults
added later have their own tests (test_robustness.py).
"""

import os

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
STORE = os.path.join(HERE, 'trajectories.npz')
SLOW_LATENCY = 0.05      # [s] the selector's and the planner's answer delay (fixed)
DURATION = 10.0          # [s] every closed-loop case but the mission
#: the simulator's sensors when the references were frozen (SimConfig overrides)
IDEAL_SENSORS = {'gyro_range': 0.0, 'odometry_latency': 0.0}
#: the controller file of then (the later additions off)
CONTROLLER = os.path.join(HERE, 'controller_2026-12-15.yaml')

#: name -> (scenario file, overrides); noise on uses the scenario's seed (or 0)
CASES = {}
for _noise in (False, True):
    _tag = 'noise' if _noise else 'clean'
    CASES[f'hover_{_tag}'] = ('nominal_hover', dict(
        noise=_noise, seed=1, sim=IDEAL_SENSORS, controller_config=CONTROLLER))
    CASES[f'step_{_tag}'] = ('step', dict(
        noise=_noise, seed=0, sim=IDEAL_SENSORS, controller_config=CONTROLLER))
    for _k in (1, 2, 3, 4):
        CASES[f'fail_r{_k}_{_tag}'] = ('failure_at_hover', dict(
            noise=_noise, seed=0, failed_rotor=(_k,), detection='detector', sim=IDEAL_SENSORS,
            controller_config=CONTROLLER))
MISSION = 'mission_noise'
STREAMS = 'sensor_streams'
STREAM_STEPS = 1000


def sensor_streams():
    """Return (STREAM_STEPS, 23) IMU, odometry and ESC samples of a vehicle at rest.

    The vehicle starts on the ground with its motors off: the truth state is frozen at the
    first step, so every sample is that fixed truth plus bias plus a draw of the noise
    streams, and the table pins the generators and their draw order to the last bit.
    """
    from quad_emergency.core.dynamics import make_state
    from quad_emergency.core.sim import SimConfig, Simulator
    from quad_emergency.core.vehicle import load_vehicle
    sim = Simulator(load_vehicle(), SimConfig(seed=7, **IDEAL_SENSORS),
                    make_state((1.0, 2.0, 0.0)))
    rows = []
    for _ in range(STREAM_STEPS):
        sim.step((0.0, 0.0, 0.0, 0.0))
        imu, odom, esc = sim.imu(), sim.odometry(), sim.esc_telemetry()
        rows.append(np.concatenate([imu.gyro_b, imu.accel_b, odom.pos_w, odom.vel_w,
                                    odom.quat_wxyz, odom.omega_b, esc.speeds]))
    return np.array(rows)


def run_case(name):
    """Return {'log': (n, 17), 'declared': [t or nan, rotors...]} for case ``name``."""
    if name == MISSION:
        from quad_emergency.core.mission import run_mission
        from quad_emergency.core.sim import load_sim_config
        sim = load_sim_config().with_overrides(**IDEAL_SENSORS)
        result, _ = run_mission(noise=True, seed=0, slow_latency=SLOW_LATENCY, sim_config=sim,
                                controller_config=CONTROLLER)
    else:
        from quad_emergency.core.scenario import load_scenario, run_scenario
        scenario_name, overrides = CASES[name]
        scenario = load_scenario(scenario_name).with_overrides(duration=DURATION, **overrides)
        result = run_scenario(scenario, slow_latency=SLOW_LATENCY)
    if result.error:
        raise RuntimeError(f'reference case {name} failed: {result.error}')
    declared = [np.nan if result.fault_declared_at is None else result.fault_declared_at]
    declared += list(result.declared_rotors or ())
    return {'log': np.asarray(result.log, dtype=float),
            'declared': np.asarray(declared, dtype=float)}


def all_cases():
    """Return every case name (the mission last)."""
    return list(CASES) + [MISSION]


def load(name):
    """Return the stored reference of case ``name`` (same layout as :func:`run_case`)."""
    with np.load(STORE) as data:
        if name == STREAMS:
            return data[STREAMS]
        return {'log': data[f'{name}/log'], 'declared': data[f'{name}/declared']}


def main():
    """Run every case and write trajectories.npz."""
    out = {STREAMS: sensor_streams()}
    for name in all_cases():
        ref = run_case(name)
        out[f'{name}/log'] = ref['log']
        out[f'{name}/declared'] = ref['declared']
        print(f'{name}: {ref["log"].shape[0]} rows, declared {ref["declared"].tolist()}',
              flush=True)
    np.savez_compressed(STORE, **out)


if __name__ == '__main__':
    main()
