"""Benchmark: the simulator's real-time factor at 1 kHz, open loop and with the controller."""

import cProfile
import io
import os
import pstats
import statistics
import time

from ..core.dynamics import QuadrotorModel, make_state
from ..core.scenario import load_scenario, run_scenario
from ..core.sim import SimConfig, Simulator
from ..core.trim import nominal_hover_speeds
from ..core.trim import solve_relaxed_hover
from ..core.vehicle import load_vehicle
from .fastloop import per_call
from .timing import md_table

TITLE = 'Simulator real-time factor'
GOAL = 50.0     # x real time at 1 kHz with the controller in the loop (issue 3)


class _TimedController:
    """Wrap a controller and accumulate the wall time spent in its ``update``."""

    def __init__(self, inner):
        self.inner, self.period, self.seconds, self.calls = inner, inner.period, 0.0, 0

    def update(self, *args):
        t0 = time.perf_counter()
        out = self.inner.update(*args)
        self.seconds += time.perf_counter() - t0
        self.calls += 1
        return out

    def declare_failure(self, rotors, t):
        self.inner.declare_failure(rotors, t)


def run(quick=False):
    """Time the dynamics, the bare simulator and closed-loop scenarios; return Markdown."""
    from ..core.control import FlightController
    vehicle = load_vehicle()
    model = QuadrotorModel(vehicle)
    repeat = 5 if quick else 15
    n = 300 if quick else 2000
    hover = nominal_hover_speeds(vehicle)
    sol = solve_relaxed_hover(vehicle, (4,), 0.0)
    x4 = make_state((0.0, 0.0, 50.0), rotor_speed=hover)
    x2 = make_state((0.0, 0.0, 50.0), omega_b=sol.omega_body, rotor_speed=sol.rotor_speeds)
    s4, s2 = x4.tolist(), x2.tolist()
    c2 = tuple(float(c) for c in sol.rotor_speeds)     # Python floats: see rates()

    rows = []

    def add(label, fn, calls=n):
        med, lo = per_call(fn, calls, repeat)
        rows.append((label, f'{med * 1e6:.1f}', f'{lo * 1e6:.1f}',
                     f'{1e-3 / med:.0f}' if 'step' in label or 'RK4' in label else ''))
        minima[label] = lo
        return med

    minima = {}

    add('derivative, ndarray front-end (4 rotors)', lambda: model.derivative(x4, hover))
    add('rates, list front-end (4 rotors)', lambda: model.rates(s4, hover))
    label4 = 'RK4 step, list front-end (4 rotors)'
    new4 = add(label4, lambda: model.rk4(s4, 1e-3, hover))
    add('RK4 step, list front-end (relaxed hover: 2 rotors)', lambda: model.rk4(s2, 1e-3, c2))
    sim = Simulator(vehicle, SimConfig(), x4)
    label = 'Simulator.step, open loop (sensors sampled, not read)'
    open_loop = add(label, lambda: sim.step(hover))
    open_min = minima[label]
    sim_r = Simulator(vehicle, SimConfig(), x4)

    def step_and_read():
        sim_r.step(hover)
        sim_r.imu()
        sim_r.odometry()
        sim_r.esc_telemetry()
    add('Simulator.step + IMU, odometry, ESC read every step', step_and_read)
    table = md_table(('case (1 kHz, noise on)', 'median us', 'min us', 'x real time'), rows)

    # closed loop: the runner with the controller engineer's FlightController
    base = FlightController(vehicle)
    closed = []
    duration = 4.0 if quick else 10.0
    runs = 1 if quick else 3
    for name, label, detection in (
            ('nominal_hover', 'nominal hover, noise, oracle', 'oracle'),
            ('failure_at_hover', 'R4 fails at 2 s in hover, oracle', 'oracle'),
            ('failure_at_hover', 'R4 fails at 2 s in hover, detector', 'detector')):
        sc = load_scenario(name).with_overrides(duration=duration, detection=detection)
        rtf, ctrl_share, per_update = [], [], []
        for _ in range(runs):
            ctrl = _TimedController(FlightController(vehicle, schedules=base.schedules))
            res = run_scenario(sc, vehicle, controller=ctrl, engine='bus')
            wall = res.summary['wall_time']
            rtf.append(res.summary['real_time_factor'])
            ctrl_share.append(ctrl.seconds / wall)
            per_update.append(ctrl.seconds / ctrl.calls)
        med_rtf = statistics.median(rtf)
        closed.append((f'{label}, {duration:g} s, {runs} run(s)', f'{med_rtf:.1f}',
                       f'{max(rtf):.1f}', f'{1e6 / (med_rtf * 1e3):.1f}',
                       f'{statistics.median(per_update) * 1e6:.0f}',
                       f'{100 * statistics.median(ctrl_share):.0f} %',
                       f'{statistics.median(rtf) / (1 - statistics.median(ctrl_share)):.0f}'))
    closed_table = md_table(('closed loop (controller 500 Hz, sim 1 kHz)', 'x real time',
                             'best', 'us per sim step', 'us per controller call',
                             'controller share', 'x real time without the controller'), closed)

    # profile of one closed-loop run: where the time goes
    sc = load_scenario('failure_at_hover').with_overrides(duration=4.0 if quick else 6.0,
                                                          detection='oracle')
    ctrl = FlightController(vehicle, schedules=base.schedules)
    prof = cProfile.Profile()
    prof.enable()
    run_scenario(sc, vehicle, controller=ctrl, engine='bus')
    prof.disable()
    stream = io.StringIO()
    stats = pstats.Stats(prof, stream=stream)
    total = stats.total_tt
    hot = []
    for (fname, line, func), (_, calls, tt, ct, _) in sorted(
            stats.stats.items(), key=lambda kv: -kv[1][2])[:10]:
        where = fname.split('quad_emergency/')[-1] if 'quad_emergency' in fname else \
            fname.split('/')[-1]
        hot.append((f'`{where}:{line}({func})`', calls, f'{100 * tt / total:.1f} %',
                    f'{100 * ct / total:.1f} %'))
    hot_table = md_table(('function (cProfile, R4 failure run)', 'calls', 'own time',
                          'cumulative'), hot)

    verdict = 'reached' if min(float(row[1]) for row in closed) >= GOAL else 'NOT reached'
    load = ', '.join(f'{v:.1f}' for v in os.getloadavg())
    return (
        f'Load average during the run: {load} (2 cores shared with other jobs: medians suffer; '
        f'the minima are the cost of the code).\n\n'
        f'{table}\n\nThe physics is compiled (core/kernels, numba); these rows call it through '
        f'the Python front-ends, whose argument conversion is most of what they cost: one RK4 '
        f'step takes {new4 * 1e6:.1f} us here (median; {minima[label4] * 1e6:.1f} us minimum), '
        f'about 1.4 us inside a compiled loop. The bare simulator runs at '
        f'{1e-3 / open_loop:.0f}x real time at 1 kHz (median; {1e-3 / open_min:.0f}x at the '
        f'minimum step time).\n\n'
        f'{closed_table}\n\n'
        f'These closed loops run on the in-process bus step by step (`engine=\'bus\'`); the '
        f'compiled loop (suite `fastloop`) runs the oracle scenarios several times faster. '
        f'Goal: >= {GOAL:g}x real time at 1 kHz with the controller in the loop on the bus: '
        f'**{verdict}** (median of every case). The last column is what the loop would reach '
        f'if the controller cost nothing (the detector, when in the loop, is counted with the '
        f'simulator there).\n\n{hot_table}\n\n'
        'Reading the profile: with the physics and the laws compiled, the bus itself (sample '
        'objects, delivery, the recorder) is most of the time. cProfile inflates small '
        'functions; the timing tables above are without it.\n')
