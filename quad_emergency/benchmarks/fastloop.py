"""Benchmark: the compiled kernels against the pure-Python/numpy code they replaced, same run.

The same measurement (:func:`measure`, public API only) runs twice: in this process on the
current code, and in a child process on the last commit before the kernels
(:data:`BASELINE_COMMIT`, exported from git into a temporary folder), so every ratio compares
two figures taken minutes apart on the same machine. Without git history (a shallow clone or
an installed package) the baseline column says why it is missing.

Run alone: ``quad-emergency bench --suite fastloop``; or ``python fastloop.py --measure`` for
the raw JSON of the code on ``PYTHONPATH``.
"""

import itertools
import json
import os
import statistics
import subprocess
import sys
import tarfile
import tempfile
import time

TITLE = 'Fast closed loop: compiled kernels against the numpy implementation'
#: the last commit whose simulator, dynamics and rotor model were plain Python/numpy
BASELINE_COMMIT = '7ca4942'
GOAL_CLOSED = 200.0      # x real time, simulator + controller + detector armed (one core)
GOAL_AFTER = 500.0       # x real time after the detection


def per_call(fn, n, repeat):
    """Return (median, min) seconds per call of ``fn`` over ``repeat`` blocks of ``n`` calls.

    One call first (a kernel's first call loads or compiles it). Defined here, not in
    ``timing``, because :func:`measure` also runs against the baseline tree.
    """
    fn()
    samples = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(n):
            fn()
        samples.append((time.perf_counter() - t0) / n)
    return statistics.median(samples), min(samples)


def measure(quick=False):
    """Return {case: microseconds per call, or x real time} for the code on the import path."""
    import numpy as np
    import quad_emergency
    from quad_emergency.core.control import FlightController
    from quad_emergency.core.dynamics import QuadrotorModel, make_state
    from quad_emergency.core.scenario import load_scenario, run_scenario
    from quad_emergency.core.sim import SimConfig, Simulator
    from quad_emergency.core.trim import nominal_hover_speeds, solve_relaxed_hover
    from quad_emergency.core.vehicle import load_vehicle
    vehicle = load_vehicle()
    model = QuadrotorModel(vehicle)
    sol = solve_relaxed_hover(vehicle, (4,), 0.0)
    x2 = make_state((0.0, 0.0, 50.0), omega_b=sol.omega_body, rotor_speed=sol.rotor_speeds)
    s2, c2 = x2.tolist(), [float(c) for c in sol.rotor_speeds]
    hover = nominal_hover_speeds(vehicle)
    sim = Simulator(vehicle, SimConfig(), make_state((0.0, 0.0, 50.0), rotor_speed=hover))
    sim.step(hover)
    n, repeat = (300, 5) if quick else (2000, 11)
    out = {'package': os.path.dirname(quad_emergency.__file__)}
    out['rk4_us'] = 1e6 * per_call(lambda: model.rk4(s2, 1e-3, c2), n, repeat)[0]

    def step_and_read():
        sim.step(hover)
        sim.imu()
        sim.odometry()
        sim.esc_telemetry()
    out['sim_step_us'] = 1e6 * per_call(lambda: sim.step(hover), n, repeat)[0]
    out['sim_step_read_us'] = 1e6 * per_call(step_and_read, n, repeat)[0]

    base = FlightController(vehicle)
    setpoint = np.array([0.0, 0.0, 50.0])
    clock = itertools.count()           # a new time each call: the laws integrate over dt
    odom = sim.odometry()
    nominal = FlightController(vehicle, schedules=base.schedules).nominal
    out['nominal_update_us'] = 1e6 * per_call(
        lambda: nominal.update(0.002 * next(clock), odom, setpoint), n, repeat)[0]
    spun = Simulator(vehicle, SimConfig(), x2)
    spun.step(c2)
    odom_spin = spun.odometry()
    flight = FlightController(vehicle, schedules=base.schedules)
    flight.declare_failure((4,), 0.0)
    law = flight.fault_tolerant
    out['ft_update_us'] = 1e6 * per_call(
        lambda: law.update(0.002 * next(clock), odom_spin, setpoint), n, repeat)[0]
    duration = 4.0 if quick else 10.0
    for key, detection in (('closed_loop_oracle_x', 'oracle'),
                           ('closed_loop_detector_x', 'detector')):
        sc = load_scenario('failure_at_hover').with_overrides(
            duration=duration, detection=detection, noise=True)
        out[key] = _closed_loop(run_scenario, sc, vehicle, FlightController, base,
                                1 if quick else 3, {})
        out[key.replace('_x', '_engine')] = getattr(
            run_scenario(sc.with_overrides(duration=0.1, failure_time=0.05), vehicle,
                         controller=FlightController(vehicle, schedules=base.schedules)),
            'engine', 'bus')
    try:        # the compiled loop (absent before it was built)
        out['bus_detector_x'] = _closed_loop(
            run_scenario, load_scenario('failure_at_hover').with_overrides(
                duration=duration, detection='detector', noise=True),
            vehicle, FlightController, base, 1 if quick else 3, {'engine': 'bus'})
        compiled = {'engine': 'compiled'}
        sc = load_scenario('failure_at_hover').with_overrides(
            duration=duration, detection='oracle', noise=True)
        out['compiled_oracle_x'] = _closed_loop(run_scenario, sc, vehicle, FlightController,
                                                base, 1 if quick else 3, compiled)
        after = sc.with_overrides(failure_time=0.0, detection_delay=0.0)
        out['compiled_after_x'] = _closed_loop(run_scenario, after, vehicle,
                                               FlightController, base, 1 if quick else 3,
                                               compiled)
        out['many_runs_x'] = _many_runs(run_scenario, sc, vehicle, FlightController, base,
                                        4 if quick else 12, 1 if quick else 3)
        out['many_runs_detector_x'] = _many_runs(
            run_scenario, sc.with_overrides(detection='detector'), vehicle, FlightController,
            base, 4 if quick else 12, 1 if quick else 3)
        out.update(_paper_mission(vehicle, 'oracle'))
        out.update(_paper_mission(vehicle, 'detector'))
    except TypeError:
        pass
    return out


def _paper_mission(vehicle, detection):
    """Return the paper mission's loop and set-up wall times [s] (noise on, seed 0)."""
    from quad_emergency.core.mission import run_mission
    t0 = time.perf_counter()
    res, _ = run_mission(vehicle=vehicle, detection=detection, noise=True, seed=0)
    total = time.perf_counter() - t0
    loop = res.summary['wall_time']
    return {f'mission_{detection}_loop_s': loop, f'mission_{detection}_setup_s': total - loop,
            f'mission_{detection}_engine': res.engine}


def _closed_loop(run_scenario, scenario, vehicle, controller_class, base, runs, kwargs):
    """Return the median real-time factor of ``runs`` runs (schedules prebuilt: set-up)."""
    rtf = []
    for _ in range(runs):
        res = run_scenario(scenario, vehicle, controller=controller_class(
            vehicle, schedules=base.schedules), **kwargs)
        rtf.append(res.summary['real_time_factor'])
    return statistics.median(rtf)


def _many_runs(run_scenario, scenario, vehicle, controller_class, base, runs, batches=3):
    """Return simulated seconds per wall second over ``runs`` seeds, set-up included.

    As a campaign would run them: the configuration files read once, the gain schedules
    built once; each run builds its simulator, controller and graph. The median of
    ``batches`` batches of ``runs`` runs (the machine's load comes and goes).
    """
    from quad_emergency.core.sim import load_sim_config
    sim_config = load_sim_config()
    rates = []
    for _ in range(batches):
        t0 = time.perf_counter()
        simulated = 0.0
        for seed in range(runs):
            res = run_scenario(scenario.with_overrides(seed=seed), vehicle,
                               sim_config=sim_config,
                               controller=controller_class(vehicle, base.config,
                                                           schedules=base.schedules),
                               engine='compiled')
            simulated += res.summary['sim_time']
        rates.append(simulated / (time.perf_counter() - t0))
    return statistics.median(rates)


#: a short compiled flight: imports, schedules, simulator, both laws, the loop, the detector
_FIRST_FLIGHT = (
    'import time; t0 = time.perf_counter()\n'
    'from quad_emergency.core.scenario import load_scenario, run_scenario\n'
    'from quad_emergency.core.detection import RotorFailureDetector\n'
    'from quad_emergency.core.vehicle import load_vehicle\n'
    'sc = load_scenario("failure_at_hover").with_overrides(duration=2.2, detection="oracle")\n'
    'run_scenario(sc, load_vehicle())\n'
    'run_scenario(sc.with_overrides(detection="detector"), load_vehicle())\n'
    'print(time.perf_counter() - t0)\n')


def _start_up():
    """Return (cold s, cached s): a first short flight with an empty kernel cache, then again.

    The cold run compiles every kernel into a fresh ``NUMBA_CACHE_DIR``; the second run loads
    them from it. Both include the imports and the R4 gain schedule (about 1 s).
    """
    with tempfile.TemporaryDirectory(prefix='qe-numba-') as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        out = []
        for _ in range(2):
            done = subprocess.run([sys.executable, '-c', _FIRST_FLIGHT], env=env,
                                  capture_output=True, text=True, check=True)
            out.append(float(done.stdout.strip().splitlines()[-1]))
        return tuple(out)


def _baseline(quick):
    """Return (measurements, None) of :data:`BASELINE_COMMIT`, or (None, why not)."""
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    with tempfile.TemporaryDirectory(prefix='qe-baseline-') as tmp:
        archive = os.path.join(tmp, 'tree.tar')
        try:
            subprocess.run(['git', '-C', root, 'archive', '-o', archive, BASELINE_COMMIT],
                           check=True, capture_output=True, text=True)
        except (OSError, subprocess.CalledProcessError) as exc:
            why = getattr(exc, 'stderr', '') or str(exc)
            return None, f'baseline commit {BASELINE_COMMIT} not available: {why.strip()}'
        tree = os.path.join(tmp, 'tree')
        with tarfile.open(archive) as tar:
            tar.extractall(tree, filter='data')
        env = dict(os.environ, PYTHONPATH=tree)
        argv = [sys.executable, os.path.abspath(__file__), '--measure'] + \
            (['--quick'] if quick else [])
        done = subprocess.run(argv, env=env, capture_output=True, text=True, cwd=tree)
        if done.returncode != 0:
            return None, f'baseline run failed: {done.stderr.strip()[-500:]}'
        data = json.loads(done.stdout.strip().splitlines()[-1])
        if not data['package'].startswith(tree):
            return None, f'baseline imported the wrong package ({data["package"]})'
        return data, None


ROWS = (
    ('rk4_us', 'RK4 step, relaxed hover (us)', False),
    ('sim_step_us', 'Simulator.step, noise on (us)', False),
    ('sim_step_read_us', 'Simulator.step + IMU, odometry, ESC read (us)', False),
    ('nominal_update_us', 'nominal law, one update (us)', False),
    ('ft_update_us', 'fault-tolerant law (R4 failed), one update (us)', False),
    ('closed_loop_oracle_x', 'closed loop, R4 fails, oracle (x real time)', True),
    ('closed_loop_detector_x', 'closed loop, R4 fails, detector (x real time)', True),
    ('bus_detector_x', 'the same on the bus, step by step (x real time)', True),
    ('compiled_oracle_x', 'compiled loop, R4 fails at 2 s, oracle (x real time)', True),
    ('compiled_after_x', 'compiled loop after the detection (FT law from t = 0)', True),
    ('many_runs_x', 'many runs, compiled, oracle (simulated s per wall s, 1 core)', True),
    ('many_runs_detector_x', 'many runs, compiled, detector (simulated s per wall s)', True),
    ('mission_oracle_loop_s', 'paper mission (215 s), oracle: loop wall time (s)', False),
    ('mission_oracle_setup_s', 'paper mission, oracle: set-up (GVD, schedules, trims; s)',
     False),
    ('mission_detector_loop_s', 'paper mission, detector: loop wall time (s)', False),
    ('mission_detector_setup_s', 'paper mission, detector: set-up (s)', False),
    ('compile_cold_s', 'first short flight, empty kernel cache (s: compiles)', False),
    ('startup_cached_s', 'the same flight again, kernels cached (s)', False),
)


def run(quick=False):
    """Measure the current code and the baseline in the same run; return Markdown."""
    from quad_emergency.benchmarks.timing import md_table
    now = measure(quick)
    now['compile_cold_s'], now['startup_cached_s'] = _start_up()
    before, why = _baseline(quick)
    rows = []
    for key, label, higher_better in ROWS:
        new = now[key]
        old = None if before is None else before.get(key)
        if old is None:
            ratio = ''
        else:
            ratio = f'{(new / old) if higher_better else (old / new):.1f}x'
        if key not in now:
            continue
        rows.append((label, '' if old is None else f'{old:.2f}', f'{new:.2f}', ratio))
    table = md_table(('case', f'numpy ({BASELINE_COMMIT})', 'compiled kernels', 'speed-up'),
                     rows)
    armed = now['closed_loop_detector_x']
    after = now['compiled_after_x']
    load = ', '.join(f'{v:.1f}' for v in os.getloadavg())
    note = '' if why is None else f'\n\nBaseline: {why}.'
    return (f'Load average during the run: {load}.\n\n{table}{note}\n\n'
            f'Goals: closed loop with the detector armed >= {GOAL_CLOSED:g}x real time: '
            f'**{"reached" if armed >= GOAL_CLOSED else "NOT reached"}** ({armed:.1f}x, '
            f'{now["closed_loop_detector_engine"]} engine; on the bus '
            f'{now.get("bus_detector_x", float("nan")):.1f}x); after the '
            f'detection >= {GOAL_AFTER:g}x: '
            f'**{"reached" if after >= GOAL_AFTER else "NOT reached"}** ({after:.1f}x); many '
            f'runs >= 800 simulated s per wall s (10-s runs, set-up included, the median of '
            f'three batches of 12): '
            f'**{"reached" if now["many_runs_x"] >= 800 else "NOT reached"}** '
            f'({now["many_runs_x"]:.0f}; with the detector {now["many_runs_detector_x"]:.0f}); '
            f'the paper mission in <= 1.5 s of loop time: '
            f'{now["mission_oracle_loop_s"]:.2f} s with the oracle '
            f'({now["mission_oracle_engine"]} engine), {now["mission_detector_loop_s"]:.1f} s '
            f'with the detector ({now["mission_detector_engine"]} engine). The compiled loop '
            f'samples the guidance\'s timed path itself and returns to Python at log ticks '
            f'with a map to check (20 Hz in the mission), at the setpoint ticks it cannot take '
            f'and for the steps that need the graph. Wall times: compare with the load '
            f'average above (2 cores).\n')


if __name__ == '__main__':
    if '--measure' in sys.argv:
        print(json.dumps(measure(quick='--quick' in sys.argv)))
    else:
        print(run(quick='--quick' in sys.argv))
