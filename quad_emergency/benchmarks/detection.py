"""Benchmark: rotor-failure detection latency, false alarms, wrong isolations, landing effect.

Every run goes through the scenario runner (:func:`~quad_emergency.core.scenario.run_scenario`)
with the simulator's noisy IMU and ESC telemetry and the flight controller in the loop:

* latency: each rotor x {hover, 5 m/s cruise, aggressive manoeuvre, gusty wind} x seeds, the
  failure at a random time in [1.0, 1.5] s; the detector observes (``detection: none``) so the
  nominal law keeps flying until the end of the short run. Instant stops (IMU only, and with
  ESC telemetry) and 20 ms motor-lag spin-downs are reported separately.
* false alarms: long noisy nominal flights of setpoint steps that saturate the cascade's tilt
  and rate limits, in turbulence, constant wind and a 1-cosine gust.
* landing: altitude lost after the failure with the detector in the loop vs. the truth
  declared at the injection (``oracle``, zero delay).

Runs are spread over the cores with :mod:`multiprocessing` (each worker builds the controller's
gain schedules once).
"""

from dataclasses import replace
import math
import multiprocessing
import os
import statistics
import time

import numpy as np

from ..core.control import FlightController, load_controller_config
from ..core.detection import RotorFailureDetector, load_detection_config
from ..core.scenario import Scenario, run_scenario
from ..core.vehicle import load_vehicle
from .timing import md_table

TITLE = 'Rotor-failure detection and isolation'
GOAL_MEDIAN_MS = 15.0
GOAL_MAX_MS = 30.0
CONDITIONS = ('hover', 'cruise', 'manoeuvre', 'gusts')     # of the latency runs
ROTOR_SETS = ((1,), (2,), (3,), (4,))
START = (0.0, 0.0, 50.0)            # [m]
RUN_AFTER = 0.25                    # [s] simulated after the failure in a latency run


class ManoeuvreController:
    """Fly a random sequence of setpoint steps around ``start`` (aggressive manoeuvres).

    Steps of up to ``reach`` [m] per axis every ``interval`` [s] make the nominal cascade
    saturate its tilt (0.6 rad) and rate (8 rad/s) limits, so the commanded rotor speeds and
    body rates change hard and often. After a declared failure the last setpoint is held.

    Parameters
    ----------
    inner : FlightController
    start : sequence of 3 floats [m; world ENU]
    seed : int
    first : float
        Time of the first step [s].
    interval : (float, float)
        Range of the time between steps [s].
    reach : sequence of 3 floats
        Half-width of the box the setpoints are drawn from [m].
    """

    def __init__(self, inner, start, seed, first=0.3, interval=(0.4, 0.9),
                 reach=(4.0, 4.0, 1.5)):
        self.inner = inner
        self.period = inner.period
        self.start = np.asarray(start, dtype=float)
        self._rng = np.random.default_rng(seed)
        self._times = [first]
        self._points = [self.start + self._rng.uniform(-1.0, 1.0, 3) * reach]
        self._interval = interval
        self._reach = np.asarray(reach, dtype=float)
        self.frozen = None

    def setpoint(self, t):
        """Return the setpoint at time ``t`` [s; world ENU]."""
        if self.frozen is not None:
            return self.frozen
        if t < self._times[0]:
            return self.start
        while t >= self._times[-1]:
            self._times.append(self._times[-1] + self._rng.uniform(*self._interval))
            self._points.append(self.start + self._rng.uniform(-1.0, 1.0, 3) * self._reach)
        k = int(np.searchsorted(self._times, t, side='right')) - 1
        return self._points[k]

    def update(self, t, odom, setpoint_w, velocity_w=None):
        """Return the inner controller's command for the manoeuvre's setpoint."""
        return self.inner.update(t, odom, self.setpoint(t), np.zeros(3))

    def declare_failure(self, failed_rotors, t):
        """Hold the current setpoint and pass the failure on."""
        self.frozen = self.setpoint(t)
        self.inner.declare_failure(failed_rotors, t)


def make_run(condition, seed, failed=(), failure_time=1.0, decay='instant', duration=None,
             detection='none'):
    """Return (Scenario, manoeuvre flag) of one benchmark condition.

    ``hover``: hold START; ``cruise``: 5 m/s along +x; ``manoeuvre``: setpoint steps (the
    caller wraps the controller in :class:`ManoeuvreController`); ``gusts``: hold START in
    3 m/s wind with turbulence (1.5 m/s std) and a 1-cosine gust of (4, -3, 1) m/s peaking at
    the failure time; ``mixed`` (long nominal flights): the manoeuvre in that wind and
    turbulence, with the gust at a seeded random time.
    """
    kw = dict(name=f'{condition}-{seed}', start=START, noise=True, seed=seed,
              detection=detection, detection_delay=0.0, log_rate=100.0,
              duration=duration if duration is not None else failure_time + RUN_AFTER)
    if failed:
        kw.update(failed_rotor=tuple(failed), failure_time=failure_time, failure_decay=decay)
    sim = {}
    if condition == 'cruise':
        kw.update(start_velocity=(5.0, 0.0, 0.0), cruise_velocity=(5.0, 0.0, 0.0))
    elif condition in ('gusts', 'mixed'):
        gust = failure_time - 0.4
        if condition == 'mixed':
            gust = float(np.random.default_rng(seed).uniform(0.5, max(1.0, kw['duration'] - 2)))
        sim = dict(wind=[3.0, 0.0, 0.0], turbulence_std=[1.5, 1.5, 0.5],
                   gust_amplitude=[4.0, -3.0, 1.0], gust_start=max(0.0, gust),
                   gust_duration=0.8)
    elif condition != 'hover' and condition != 'manoeuvre':
        raise ValueError(f'unknown condition {condition!r}; known: {CONDITIONS}')
    kw['sim'] = sim
    return Scenario(**kw), condition in ('manoeuvre', 'mixed')


class ImuOnlyDetector:
    """Wrap a detector so that ESC telemetry is not used (the IMU channel alone)."""

    def __init__(self, detector):
        self.detector = detector

    def update_imu(self, sample):
        """Pass the IMU sample on."""
        return self.detector.update_imu(sample)

    def update_command(self, rotor_speeds):
        """Pass the command on."""
        return self.detector.update_command(rotor_speeds)

    def update_telemetry(self, rotor_speeds):
        """Drop the telemetry sample."""
        return True

    def status(self):
        """Return the detector's status."""
        return self.detector.status()


# -- one run (in a worker) ------------------------------------------------------------------------
_WORKER = {}


def _context(need_schedules):
    """Return the worker's vehicle, controller config and (once built) gain schedules."""
    if 'vehicle' not in _WORKER:
        _WORKER['vehicle'] = load_vehicle()
        _WORKER['config'] = load_controller_config()
        _WORKER['schedules'] = {}
    if need_schedules and not _WORKER['schedules']:
        _WORKER['schedules'] = FlightController(_WORKER['vehicle'], _WORKER['config']).schedules
    return _WORKER['vehicle'], _WORKER['config'], _WORKER['schedules']


def controller_for(vehicle, config, schedules, manoeuvre, seed):
    """Return a FlightController (wrapped for a manoeuvre) sharing prebuilt schedules."""
    if not schedules:
        config = replace(config, precompute_failures=())
    inner = FlightController(vehicle, config, schedules=schedules)
    return ManoeuvreController(inner, START, seed + 1000) if manoeuvre else inner


def run_one(job):
    """Run one benchmark job (a dict); return a dict of results."""
    kind = job['kind']
    landing = kind == 'landing'
    vehicle, config, schedules = _context(landing)
    scenario, manoeuvre = make_run(job['condition'], job['seed'], job.get('failed', ()),
                                   job.get('failure_time', 1.0), job.get('decay', 'instant'),
                                   job.get('duration'), job.get('detection', 'none'))
    controller = controller_for(vehicle, config, schedules, manoeuvre, job['seed'])
    detector = RotorFailureDetector(vehicle, screen=job.get('screen', True))
    feed = detector if job.get('esc', True) else ImuOnlyDetector(detector)
    if landing and job.get('detection') == 'oracle':
        feed = None
    wall = time.perf_counter()
    res = run_scenario(scenario, vehicle, controller=controller, detector=feed)
    out = dict(job, wall=time.perf_counter() - wall, sim_time=res.summary['sim_time'],
               error=res.error, summary=res.summary)
    d = detector.decision
    t_inj = res.summary['fault_injected_at']
    out['decision'] = None if d is None else dict(
        rotors=list(d.rotors), t=d.t, mode=d.mode, window=d.window, confidence=d.confidence,
        channel=d.channel, esc_agrees=d.esc_agrees, loss_fraction=d.loss_fraction)
    out['latency'] = None if d is None or t_inj is None else d.t - t_inj
    out['clean_time'] = (t_inj if t_inj is not None else res.summary['sim_time'])
    out['peak_statistic'] = detector.peak_statistic
    out['rejected'] = sum(detector.rejected.values())
    log = res.log
    pre = log[:, 0] < (t_inj if t_inj is not None else math.inf)
    out['max_rate'] = float(np.max(np.abs(log[pre, 11:13]))) if pre.any() else None
    out['max_tilt'] = float(np.max(res.tilt[pre])) if pre.any() else None
    return out


def run_jobs(jobs, processes=None):
    """Run jobs on ``processes`` workers (default: all cores); return results in order."""
    processes = processes or min(len(jobs), os.cpu_count() or 1)
    if processes <= 1:
        return [run_one(j) for j in jobs]
    ctx = multiprocessing.get_context('fork' if 'fork' in multiprocessing.get_all_start_methods()
                                      else None)
    with ctx.Pool(processes) as pool:
        return pool.map(run_one, jobs, chunksize=1)


# -- the suite ------------------------------------------------------------------------------------
def plan(quick=False):
    """Return the list of jobs of the suite."""
    rng = np.random.default_rng(20261213)
    seeds = range(1) if quick else range(5)
    jobs = []

    def t_fail():
        return round(float(rng.uniform(1.0, 1.5)), 3)

    for cond in CONDITIONS:
        for rotors in ROTOR_SETS:
            for seed in seeds:
                jobs.append(dict(kind='latency', condition=cond, failed=rotors, seed=seed,
                                 failure_time=t_fail(), decay='instant', esc=False))
                if not quick or cond == 'hover':
                    jobs.append(dict(kind='latency-esc', condition=cond, failed=rotors,
                                     seed=seed, failure_time=t_fail(), decay='instant',
                                     esc=True))
                if not quick or cond == 'hover':
                    if seed < 3:
                        jobs.append(dict(kind='latency-lag', condition=cond, failed=rotors,
                                         seed=seed, failure_time=t_fail(), decay='lag',
                                         esc=False))
    for pair in ((1, 3), (2, 4)):
        for decay in ('instant', 'lag'):
            for seed in range(1 if quick else 3):
                jobs.append(dict(kind='latency-pair', condition='hover', failed=pair, seed=seed,
                                 failure_time=t_fail(), decay=decay, esc=False))
    n_nominal, n_exact, length = (2, 1, 25.0) if quick else (20, 4, 60.0)
    for seed in range(n_nominal):       # the first n_exact evaluate every g (no screen)
        jobs.append(dict(kind='nominal', condition='mixed', seed=100 + seed, duration=length,
                         screen=seed >= n_exact))
    landing_cases = [((4,), 'hover')] if quick else \
        [((k,), c) for c in ('hover', 'cruise') for k in (1, 2, 3, 4)]
    for rotors, cond in landing_cases:
        for detection in ('detector', 'oracle'):
            jobs.append(dict(kind='landing', condition=cond, failed=rotors, seed=7,
                             failure_time=2.0, decay='lag', detection=detection,
                             duration=9.0, esc=True))
    return jobs


def _ms(x):
    return f'{x * 1e3:.1f}' if x is not None and math.isfinite(x) else 'missed'


def _latency_table(results, kinds, by_rotor=False):
    rows = []
    groups = {}
    for r in results:
        if r['kind'] not in kinds:
            continue
        key = (r['condition'], tuple(r['failed'])) if by_rotor else r['condition']
        groups.setdefault(key, []).append(r)
    for key, rs in groups.items():
        lat = [r['latency'] if r['latency'] is not None else math.inf for r in rs]
        wrong = sum(1 for r in rs if r['decision'] is not None
                    and tuple(r['decision']['rotors']) != tuple(r['failed']))
        missed = sum(1 for r in rs if r['decision'] is None)
        finite = [x for x in lat if math.isfinite(x)]
        med = statistics.median(lat) if lat else math.nan
        label = key if isinstance(key, str) else f'{key[0]}, rotors {"+".join(map(str, key[1]))}'
        rows.append((label, len(rs), _ms(med), _ms(max(lat)), _ms(min(finite) if finite else None),
                     wrong, missed))
    return rows


def summarize(results, wall, quick):
    """Return the Markdown section from the job results."""
    head = ('condition', 'runs', 'median ms', 'max ms', 'min ms', 'wrong rotor', 'missed')
    lines = []
    inst = [r for r in results if r['kind'] == 'latency']
    all_lat = [r['latency'] if r['latency'] is not None else math.inf for r in inst]
    med_all, max_all = statistics.median(all_lat), max(all_lat)
    ok = med_all <= GOAL_MEDIAN_MS * 1e-3 and max_all <= GOAL_MAX_MS * 1e-3
    lines.append('### Isolation latency, instant stop, IMU only\n')
    lines.append('Sim time from the injection (start of the step in which the rotor stops) to '
                 'the correct latched decision; each rotor 1-4 x seeds per condition, failure '
                 'at a random time in [1.0, 1.5] s, sensor noise and biases of config/sim.yaml '
                 '(gyro 0.11 rad/s, accelerometer 0.5 m/s^2 per sample at 1 kHz).\n')
    lines.append(md_table(head, _latency_table(results, ('latency',))))
    lines.append(f'\nAll {len(inst)} runs: median {_ms(med_all)} ms, max {_ms(max_all)} ms '
                 f'(goal <= {GOAL_MEDIAN_MS:g} ms median, <= {GOAL_MAX_MS:g} ms max: '
                 f'{"met" if ok else "NOT met"}). Anchors: PX4 attitude check 300 ms, ESC '
                 f'current check 100 ms; prototype sliding-window gyro test 9-10 ms.\n')
    lines.append('Per rotor (all conditions):\n')
    per_rotor = {}
    for r in inst:
        per_rotor.setdefault(tuple(r['failed']), []).append(
            r['latency'] if r['latency'] is not None else math.inf)
    lines.append(md_table(('rotor', 'runs', 'median ms', 'max ms'),
                          [(k[0], len(v), _ms(statistics.median(v)), _ms(max(v)))
                           for k, v in sorted(per_rotor.items())]))
    for kind, title in (('latency-esc', 'Instant stop, IMU + ESC telemetry'),
                        ('latency-lag', 'Rotor spinning down with the 20 ms motor lag '
                                        '(IMU only)'),
                        ('latency-pair', 'Two opposing rotors (hover, IMU only)')):
        rs = [r for r in results if r['kind'] == kind]
        if not rs:
            continue
        lines.append(f'\n### {title}\n')
        lines.append(md_table(head, _latency_table(results, (kind,), kind == 'latency-pair')))
        if kind == 'latency-esc':
            agree = sum(1 for r in rs if r['decision'] and r['decision']['esc_agrees'])
            silent = sum(1 for r in rs if r['decision'] and r['decision']['esc_agrees'] is None)
            via = sum(1 for r in rs if r['decision'] and r['decision']['channel'] == 'imu+esc')
            lines.append(f'\nAt the decision ESC telemetry flagged the same rotor in {agree} of '
                         f'{len(rs)} runs, nothing yet in {silent}, another rotor in '
                         f'{len(rs) - agree - silent}; {via} decisions used the lowered '
                         f'(ESC-confirmed) threshold.')
        if kind == 'latency-pair':
            modes = {}
            for r in rs:
                modes.setdefault(r['decay'], []).append(r['latency'] or math.inf)
            lines.append('\n' + ', '.join(f'{k}: median {_ms(statistics.median(v))} ms, max '
                                          f'{_ms(max(v))} ms' for k, v in modes.items()))
    nominal = [r for r in results if r['kind'] == 'nominal']
    clean = sum(r['clean_time'] for r in results)
    alarms_nominal = sum(1 for r in nominal if r['decision'] is not None)
    early = sum(1 for r in results if r['kind'].startswith('latency') and r['decision']
                and r['latency'] is not None and r['latency'] < 0)
    nominal_time = sum(r['sim_time'] for r in nominal)
    exact = [r for r in nominal if not r.get('screen', True)]
    lines.append('\n### False alarms\n')
    lines.append(md_table(
        ('flights', 'simulated', 'false alarms', 'largest g (unscreened flights)',
         'threshold h', 'max |p|,|q| rad/s', 'max tilt deg'),
        [(f'{len(nominal)} nominal (setpoint steps, turbulence, gust)',
          f'{nominal_time / 60:.1f} min', alarms_nominal,
          f'{max(r["peak_statistic"] for r in exact):.1f}' if exact else '-',
          f'{_threshold():.1f}', f'{max(r["max_rate"] for r in nominal):.1f}',
          f'{max(r["max_tilt"] for r in nominal):.1f}')]))
    lines.append(f'\nNominal flights: 60 s each (quick: 25 s) of random setpoint steps of up '
                 f'to 4 m (x, y) and 1.5 m (z) every 0.4-0.9 s, in 3 m/s wind with '
                 f'Gauss-Markov turbulence (1.5 m/s std) and a (4, -3, 1) m/s 1-cosine gust; '
                 f'{len(exact)} of them evaluate every hypothesis at every sample (no screen) '
                 f'for the "largest g" column, the rest run as deployed. All failure-free '
                 f'flight time in the suite (nominal flights plus every run before its '
                 f'injection): {clean / 3600:.3f} h, false alarms {alarms_nominal + early}.\n')
    wrong = sum(1 for r in results if r['decision'] is not None and r.get('failed')
                and tuple(r['decision']['rotors']) != tuple(r['failed']))
    lines.append(f'Wrong isolations in the whole suite: **{wrong}**.\n')
    land = [r for r in results if r['kind'] == 'landing']
    if land:
        lines.append('### Effect on the landing\n')
        lines.append('Rotor fails (20 ms motor-lag spin-down) at t = 2 s at (0, 0, 50) m, '
                     'noisy sensors; the fault-tolerant controller is switched on by the '
                     'detector vs. by the truth at the injection (oracle, 0 ms delay). '
                     'Altitude loss = max(z_inj - z) over the 7 s after the injection '
                     '(spin-up to the relaxed hover included).\n')
        rows = []
        pairs = {}
        for r in land:
            pairs.setdefault((r['condition'], r['failed'][0]), {})[r['detection']] = r
        for (cond, rotor), d in sorted(pairs.items()):
            det, ora = d.get('detector'), d.get('oracle')
            rows.append((cond, rotor,
                         _ms((det['summary']['fault_detected_at'] or math.nan)
                             - det['summary']['fault_injected_at']) if det else '-',
                         det['summary']['isolated_rotor'] if det else '-',
                         f'{det["summary"]["max_altitude_loss"]:.3f}' if det else '-',
                         f'{ora["summary"]["max_altitude_loss"]:.3f}' if ora else '-',
                         f'{det["summary"]["peak_tilt"]:.1f}' if det else '-',
                         f'{ora["summary"]["peak_tilt"]:.1f}' if ora else '-',
                         det['summary']['outcome'] if det else '-'))
        lines.append(md_table(('condition', 'rotor', 'detected after ms', 'isolated',
                               'alt. loss m (detector)', 'alt. loss m (truth)',
                               'peak tilt deg (detector)', 'peak tilt deg (truth)',
                               'outcome (detector)'), rows))
    errors = [r for r in results if r['error']]
    if errors:
        lines.append(f'\n{len(errors)} run(s) stopped with an error: ' + '; '.join(
            f'{r["kind"]} {r["condition"]} {r.get("failed")}: {r["error"]}' for r in errors[:5]))
    sim_total = sum(r['sim_time'] for r in results)
    lines.append(f'\n{len(results)} runs, {sim_total / 60:.1f} min simulated in {wall:.0f} s '
                 f'wall on {min(len(results), os.cpu_count() or 1)} processes.')
    return '\n'.join(lines) + '\n'


class _Recorder:
    """Feed a detector and keep its residual after every IMU sample (for the trace figure)."""

    def __init__(self, detector, esc=False):
        self.detector = detector
        self.esc = esc
        self.rows = []

    def update_imu(self, sample):
        """Pass the sample on and record (t, D, e)."""
        ok = self.detector.update_imu(sample)
        self.rows.append([sample.t] + self.detector.residual)
        return ok

    def update_command(self, rotor_speeds):
        """Pass the command on."""
        return self.detector.update_command(rotor_speeds)

    def update_telemetry(self, rotor_speeds):
        """Pass telemetry on if enabled."""
        return self.detector.update_telemetry(rotor_speeds) if self.esc else True

    def status(self):
        """Return the detector's status."""
        return self.detector.status()


def _traced_run(rotors, decay, noise, seed=0, failure_time=1.0, after=0.06):
    """Run a hover failure with a recording detector; return (detector, recorder, result)."""
    vehicle, config, schedules = _context(False)
    scenario, _ = make_run('hover', seed, rotors, failure_time, decay, failure_time + after)
    scenario = scenario.with_overrides(noise=noise)
    cfg = load_detection_config()
    if not noise:           # noise-free: never decide, so the statistic is traced throughout
        cfg = cfg.with_overrides(false_alarm_rate=1e-200)
    det = RotorFailureDetector(vehicle, cfg, screen=False, record=True)
    rec = _Recorder(det)
    res = run_scenario(scenario, vehicle, controller=controller_for(vehicle, config, {},
                                                                    False, seed),
                       detector=rec)
    return det, rec, res


def figures(results, img_dir):
    """Draw docs/img/detection_{trace,noncentrality,latency}.png; return their paths."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    os.makedirs(img_dir, exist_ok=True)
    paths = []
    # 1. a trace: rotor 4 stops at once in hover, noisy sensors
    det, rec, res = _traced_run((4,), 'instant', True, after=0.04)
    t_inj = res.summary['fault_injected_at']
    rows = np.array(rec.rows)
    keep = rows[:, 0] >= t_inj - 0.05
    tr = (rows[keep, 0] - t_inj) * 1e3
    fig, ax = plt.subplots(3, 1, figsize=(7.5, 8.0), sharex=True)
    for k, name in enumerate(('p', 'q', 'r')):
        d = rows[keep, 1 + k]
        ax[0].plot(tr, d - d[tr <= 0][-1], label=f'D_{name}')
    ax[0].set_ylabel('integrated angular\nresidual D [rad/s]')
    for k, name in enumerate(('x', 'y', 'z')):
        ax[1].plot(tr, rows[keep, 4 + k], label=f'e_{name}')
    ax[1].set_ylabel('specific-force\nresidual e [m/s^2]')
    hist_t = np.array([h[0] for h in det.history])
    g = np.array([h[1] for h in det.history])
    sel = hist_t >= t_inj - 0.05
    for j, hyp in enumerate(det.hypotheses):
        ax[2].semilogy((hist_t[sel] - t_inj) * 1e3, np.maximum(g[sel, j], 0.1),
                       label='H ' + '+'.join(map(str, hyp)), lw=2.0 if hyp == (4,) else 1.0)
    ax[2].axhline(det.thresholds.detect, color='k', ls='--', lw=1, label='threshold h')
    ax[2].set_ylabel('GLR g (best window)')
    ax[2].set_xlabel('time since rotor 4 stopped [ms]')
    for a in ax:
        a.axvline(0.0, color='grey', lw=0.8)
        if det.decision is not None:
            a.axvline((det.decision.t - t_inj) * 1e3, color='r', lw=0.8)
        a.legend(fontsize=7, ncol=3, loc='upper left')
        a.grid(alpha=0.3)
    ax[0].set_title('Rotor 4 stops at once in hover (noisy IMU); red: decision')
    fig.tight_layout()
    paths.append(os.path.join(img_dir, 'detection_trace.png'))
    fig.savefig(paths[-1], dpi=110)
    plt.close(fig)
    # 2. noncentrality (the noise-free statistic) vs time since the failure
    fig, ax = plt.subplots(1, 2, figsize=(9.0, 3.8), sharey=True)
    for a, decay in zip(ax, ('instant', 'lag')):
        for rotors in ((1,), (2,), (3,), (4,), (1, 3), (2, 4)):
            det, _, res = _traced_run(rotors, decay, False, after=0.03)
            t_inj = res.summary['fault_injected_at']
            ht = np.array([h[0] for h in det.history]) - t_inj
            j = det.hypotheses.index(rotors)
            g = np.array([h[1][j] for h in det.history])
            sel = (ht > 0) & (ht <= 0.03 + 1e-9)
            a.semilogy(ht[sel] * 1e3, np.maximum(g[sel], 0.1), marker='.', ms=3,
                       label='+'.join(map(str, rotors)))
        h = _threshold()
        a.axhline(h, color='k', ls='--', lw=1, label='h')
        a.axhline((math.sqrt(h) + 2.326) ** 2, color='k', ls=':', lw=1, label='99 % power')
        a.set_title(f'{decay} stop, hover, noise-free statistic')
        a.set_xlabel('time since the failure [ms]')
        a.grid(alpha=0.3, which='both')
        a.legend(fontsize=7, ncol=2)
    ax[0].set_ylabel('noncentrality lambda of the true\nhypothesis (best window)')
    fig.tight_layout()
    paths.append(os.path.join(img_dir, 'detection_noncentrality.png'))
    fig.savefig(paths[-1], dpi=110)
    plt.close(fig)
    # 3. latency distributions of the benchmark
    groups = []
    for kind, label in (('latency', 'instant'), ('latency-esc', 'instant+ESC'),
                        ('latency-lag', 'lag')):
        for cond in CONDITIONS:
            lat = [r['latency'] * 1e3 for r in results if r['kind'] == kind
                   and r['condition'] == cond and r['latency'] is not None]
            if lat:
                groups.append((f'{cond}\n{label}', lat))
    if groups:
        fig, ax = plt.subplots(figsize=(9.0, 3.8))
        ax.boxplot([g for _, g in groups], showfliers=True)
        ax.set_xticks(range(1, len(groups) + 1), [n for n, _ in groups], fontsize=7)
        ax.axhline(GOAL_MEDIAN_MS, color='g', ls='--', lw=1, label='median goal')
        ax.axhline(GOAL_MAX_MS, color='r', ls='--', lw=1, label='max goal')
        ax.set_ylabel('isolation latency [ms]')
        ax.legend(fontsize=8)
        ax.grid(alpha=0.3)
        fig.tight_layout()
        paths.append(os.path.join(img_dir, 'detection_latency.png'))
        fig.savefig(paths[-1], dpi=110)
        plt.close(fig)
    return paths


def _threshold():
    return RotorFailureDetector(load_vehicle()).thresholds.detect


def run(quick=False):
    """Run the detection benchmark; return the Markdown section."""
    jobs = plan(quick)
    wall = time.perf_counter()
    results = run_jobs(jobs)
    text = summarize(results, time.perf_counter() - wall, quick)
    here = os.path.dirname(os.path.abspath(__file__))
    img = os.path.normpath(os.path.join(here, '..', '..', 'docs', 'img'))
    paths = figures(results, img)
    return text + '\nFigures: ' + ', '.join(f'`docs/img/{os.path.basename(p)}`'
                                            for p in paths) + '.\n'
