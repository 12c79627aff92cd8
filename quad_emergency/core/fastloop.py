"""Drive an in-process bus with the compiled closed loop between the steps that need Python.

:class:`FastLoop` takes the components of a simulated flight on an
:class:`~quad_emergency.core.graph.InProcessBus` and advances them with
:func:`quad_emergency.core.kernels.closed_loop.run`: the same kernels, the same order of
delivery, the same random streams as ``bus.run``, so a flight is the same flight either way
(test/test_reference_trajectories.py holds both to the stored references). Python runs:

* the setpoint source at the ticks the loop does not take itself (it re-stamps a steady
  setpoint and samples the guidance's timed path, :func:`.kernels.path.sample`) and the
  recorder at its log ticks when a map must be checked (their samples are built from the
  loop's arrays and delivered to their subscribers, as the bus would);
* a whole ``bus.spin_once`` for a step that needs the graph: a scheduled failure, the oracle's
  declaration, ground contact, a diverging state (the loop stops before such a step).

Supported graphs (:func:`unsupported` says why another one is not): the simulator (every
sample published), an optional oracle detector or detector node (a
:class:`~quad_emergency.core.detection.RotorFailureDetector`), a scenario setpoint source or
the guidance, the controller node with a
:class:`~quad_emergency.core.control.FlightController`, the slow components and the recorder.

The detector node: the loop feeds it the step's IMU sample (:func:`.kernels.detection.
imu_step`), telemetry and command in the bus's order and keeps its heartbeat, while what it
publishes stays what it published (so a heartbeat changes nothing for its subscribers) and
telemetry flags no rotor; else the bus steps. When the detector needs Python for an input
(an ``imu_step`` code, a flag count reached), the loop ends that step and Python feeds the
step's remaining inputs through ``DetectorComponent.handle`` and delivers its outputs.
"""

import math

import numpy as np

from .control.supervisor import FAULT_TOLERANT
from .components import (ControllerComponent, DetectorComponent, LandingSpotComponent,
                         OracleDetectorComponent, PlannerComponent, ScenarioSetpointComponent,
                         SimulatorComponent, _same_fault)
from .mission import HOLD, GuidanceComponent
from .kernels import closed_loop as _loop
from .recorder import FlightRecorder
from .signals import BatterySample, ImuSample, OdometrySample, RotorSpeeds, Setpoint
from .topics import BATTERY, FAULT, IMU, ODOM, ROTOR_COMMAND, ROTOR_SPEEDS, SETPOINT, TRUTH, \
    TRUTH_ROTORS

_ROLES = {SimulatorComponent: 'sim', OracleDetectorComponent: 'oracle',
          DetectorComponent: 'detector',
          ScenarioSetpointComponent: 'setpoint', GuidanceComponent: 'setpoint',
          ControllerComponent: 'controller', FlightRecorder: 'recorder',
          LandingSpotComponent: 'slow', PlannerComponent: 'slow'}
#: steps per kernel call at most (bounds the time between checks of the stop condition)
CHUNK = 100_000
#: rows the loop logs before it hands them to the recorder
LOG_BLOCK = 4096
#: the loop's path arguments when the setpoint source flies no timed path
_NO_PATH = (np.zeros((1, 3)), np.zeros(1), np.zeros(1))


def unsupported(components):
    """Return why these components cannot run on the compiled loop, or None if they can."""
    from .control import FlightController
    roles = {}
    for c in components:
        role = _ROLES.get(type(c))
        if role is None:
            return f'{type(c).__name__} ({c.name}) is not part of the compiled loop'
        if role in roles and role != 'slow':
            return f'two {role} components'
        roles[role] = c
    for role in ('sim', 'setpoint', 'controller', 'recorder'):
        if role not in roles:
            return f'no {role} component'
    sim_comp = roles['sim']
    if any(e.period is not None for e in (sim_comp._odom, sim_comp._battery, sim_comp._truth)):
        return 'the simulator component decimates its outputs'
    if type(roles['controller'].controller) is not FlightController:
        return 'the controller is not a FlightController'
    det = roles.get('detector')
    if det is not None:
        from .detection import RotorFailureDetector
        if type(det.detector) is not RotorFailureDetector:
            return 'the detector node does not hold a RotorFailureDetector'
    if any(c.period for c in components):
        return 'a component with a periodic tick'
    return None


class FastLoop:
    """Run a supported bus (see :func:`unsupported`) with the compiled loop.

    Parameters
    ----------
    bus : InProcessBus

    Raises
    ------
    ValueError
        If the bus's components are not supported (the message says why).
    """

    def __init__(self, bus):
        why = unsupported(bus.components)
        if why:
            raise ValueError(f'the compiled loop cannot run this graph: {why}')
        self.bus = bus
        by_role = {_ROLES[type(c)]: c for c in bus.components}   # one each, but 'slow'
        self.sim_comp = by_role['sim']
        self.sim = self.sim_comp.sim
        self.oracle = by_role.get('oracle')
        self.setpoint_comp = by_role['setpoint']
        self.ctrl_comp = by_role['controller']
        self.fc = self.ctrl_comp.controller
        self.recorder = by_role['recorder']
        self.det_comp = by_role.get('detector')
        self.det = None if self.det_comp is None else self.det_comp.detector
        self.kernel_steps = 0          # steps taken by the compiled loop
        self.bus_steps = 0             # steps taken by the bus (events)
        self.calls = 0                 # kernel calls
        sim = self.sim
        self.log_rows = np.empty((LOG_BLOCK, 18))
        self.log_sps = np.empty((LOG_BLOCK, 3))
        self.log_tilts = np.empty(LOG_BLOCK)
        self._streams = (sim._noise_imu[0], sim._noise_imu[1], sim._noise_odom,
                         sim._noise_esc, sim._noise_wind)
        self._tickers = (sim._ticks['imu'], sim._ticks['odom'], sim._ticks['esc'])

    # -- state between Python objects and the loop's arrays ---------------------------------
    def _load(self):
        """Copy the objects' state into the loop's arrays (after the bus stepped)."""
        sim, c = self.sim, self.sim.config
        sv = np.zeros(_loop.SIM_SIZE)
        sv[_loop.T], sv[_loop.T_BASE], sv[_loop.N_BASE] = sim._t, sim._t_base, sim._n_base
        sv[_loop.DT], sv[_loop.ENERGY], sv[_loop.POWER] = c.dt, sim._energy, sim._power
        sv[_loop.CAPACITY], sv[_loop.STOP_SPEED] = c.battery_energy, c.motor_stop_speed
        sv[_loop.GROUND], sv[_loop.STEPS] = c.ground_height, sim._steps
        sv[_loop.NOISY] = 1.0 if c.noise else 0.0
        sv[_loop.WIND_VARIES] = 1.0 if sim._wind_varies else 0.0
        sv[_loop.GYRO_LIMIT] = c.gyro_limit
        sv[_loop.ODOM_LATENCY] = c.odometry_latency
        self.wind = sim._wind_a.copy()             # samples taken keep the simulator's array
        sv[_loop.GYRO_SD:_loop.ESC_SD + 1] = (c.gyro_noise, c.accel_noise, c.position_noise,
                                              c.velocity_noise, c.attitude_noise,
                                              c.rate_noise, c.esc_noise)
        self.sv = sv
        self.s = sim._s.copy()
        self.sim_cmd = np.array(sim._cmd, dtype=float)
        self.ticks = np.array([tk.tick for tk in self._tickers])
        self.idx = np.array([n._i for n in self._streams], dtype=np.int64)
        self.rows = [n._rows for n in self._streams]
        self.imu, self.odom, self.esc = np.full(7, np.nan), np.full(14, np.nan), \
            np.full(5, np.nan)                       # NaN stamps: not sampled by the loop yet
        self._fresh = 0                              # loop steps since this load
        self._loaded = True
        fc, comp = self.fc, self.ctrl_comp
        cv = np.full(_loop.CTRL_SIZE, np.nan)
        cv[_loop.T_LAST] = np.nan if fc.t_last is None else fc.t_last
        cv[_loop.PERIOD] = fc.period
        cv[_loop.MODE] = 1.0 if fc.mode == FAULT_TOLERANT else 0.0
        cv[_loop.NEXT_TICK], cv[_loop.CONTROL_PERIOD] = comp.next_tick, comp._control_period
        cv[_loop.CMD_COUNT] = 0.0
        self._set_setpoint(cv, comp.setpoint)
        cv[_loop.CMD_T] = np.nan if self.sim_comp.command_t is None else \
            self.sim_comp.command_t
        self.cv = cv
        self.scratch = np.empty(_loop.SCRATCH)         # the loop's working arrays
        sp_comp, rec = self.setpoint_comp, self.recorder
        t = self.sim._t
        self.spv = np.full(_loop.SPV_SIZE, math.inf)
        self.spv[_loop.SPV_NEXT], self.spv[_loop.SPV_PERIOD] = sp_comp.next_tick, \
            sp_comp.tick_period
        self.spv[_loop.SPV_TICKS] = 0.0
        self._hints(t)
        self.logv = np.array([rec._next_log, rec.log_period, 1.0 if rec.map is None else 0.0,
                              0.0])
        self.cmd_held = np.array(self.sim_comp.command, dtype=float)
        self.fc_command = np.array(fc.command, dtype=float)
        self._load_detector()
        ft = fc.fault_tolerant if cv[_loop.MODE] == 1.0 else None
        self._ft = ft
        if ft is None:
            self.f_args = (np.zeros(1), np.zeros((1, 1)), np.zeros(1), np.zeros(1))
        else:
            self.f_args = (ft.cfg, ft.schedule.table, ft.state, ft._diag)

    @staticmethod
    def _set_setpoint(cv, sp):
        if sp is None:
            cv[_loop.SP_T] = np.nan
            return
        cv[_loop.SP_T] = sp.t
        cv[_loop.SP_POS:_loop.SP_POS + 3] = sp.pos_w
        cv[_loop.SP_VEL:_loop.SP_VEL + 3] = sp.vel_w

    # -- the detector node ------------------------------------------------------------------
    def _load_detector(self):
        """Copy the detector node's Python state into ``dv`` (and the kernel's arrays)."""
        dv = np.zeros(_loop.DV_SIZE)
        self.dv = dv
        det, comp = self.det, self.det_comp
        if det is None:
            self.det_args = (np.zeros(1), np.zeros(1), np.zeros(1, dtype=np.int64),
                             np.zeros((1, 5)), np.zeros(1), np.zeros(1), np.zeros(1))
            return
        c, motor = det.config, det._motor
        dv[_loop.DV_ON] = 1.0
        dv[_loop.DV_DECLARE] = 1.0 if comp.declare else 0.0
        dv[_loop.DV_BEAT_NEXT], dv[_loop.DV_BEAT_PERIOD] = comp._beat.next, comp._beat.period
        dv[_loop.DV_COMP_CMD_T] = math.nan if comp.command_t is None else comp.command_t
        dv[_loop.DV_CMD_PERIOD], dv[_loop.DV_MAX_WAIT] = comp.command_period, comp.max_wait
        dv[_loop.DV_ESC_FLOOR] = det.thresholds.esc_z * c.esc_noise
        dv[_loop.DV_ESC_REL], dv[_loop.DV_ESC_SAMPLES] = c.esc_relative_tolerance, \
            c.esc_samples
        dv[_loop.DV_ESC_DELAY] = c.esc_delay_uncertainty
        dv[_loop.DV_HAS_W0] = 0.0 if det._w_measured is None else 1.0
        dv[_loop.DV_WARMUP] = c.warmup
        dv[_loop.DV_SPIN:_loop.DV_SPIN + 4] = motor.spin_a
        self.det_args = (det._vp, det._fw, det._iw, motor.queue, det._st, motor.state,
                         motor._w0)
        self.det_ok = self._detector_in_loop()

    def _detector_in_loop(self):
        """Return True if the loop can feed the detector node (else the bus steps).

        The loop feeds it while the status it publishes stays the one published (so a
        heartbeat changes nothing for its subscribers), nothing waits for a command, the
        motor model runs and ESC telemetry flags no rotor.
        """
        det, comp = self.det, self.det_comp
        if comp.waiting or det.imu_fault or det._motor.t is None or not det._esc_seen \
                or det._esc_flag or det._esc_col is not None:
            return False
        from .kernels import detection as _kd
        st = det._st
        if st[_kd.ST_FLOOR] != det.thresholds.detect or \
                st[_kd.ST_SCREEN_ONLY] != float(bool(det.decisions)):
            return False                       # _sync_esc would change them
        if not comp.declare:
            return True
        if comp.published is None or not _same_fault(det.status(), comp.published):
            return False
        if det.decisions:
            rotors = det.failed_rotors
            if self.ctrl_comp.declared != rotors or self.recorder.declared_at is None:
                return False
            sp = self.setpoint_comp
            if isinstance(sp, GuidanceComponent) and \
                    (sp.phase == HOLD or sp.failed_rotors != rotors):
                return False
        return True

    def _store_detector(self):
        """Copy ``dv`` back into the detector node and its detector."""
        det, comp, dv = self.det, self.det_comp, self.dv
        if det is None:
            return
        ct = dv[_loop.DV_COMP_CMD_T]
        comp.command_t = None if math.isnan(ct) else float(ct)
        late = int(dv[_loop.DV_LATE])
        if late:
            det.rejected['late_command'] += late
            dv[_loop.DV_LATE] = 0.0
        beats = int(dv[_loop.DV_BEATS])
        if beats:
            comp._beat.next = float(dv[_loop.DV_BEAT_NEXT])
            comp.published = det._status_at(float(dv[_loop.DV_BEAT_T]),
                                            dv[_loop.DV_BEAT_ARMED] != 0.0,
                                            float(dv[_loop.DV_BEAT_MAX]))
            self.bus.counts[FAULT] = self.bus.counts.get(FAULT, 0) + beats
            dv[_loop.DV_BEATS] = 0.0

    def _feed_detector(self):
        """Feed the detector node the step's inputs the loop left (as the bus would).

        Called with the objects holding the state (after :meth:`_store`); returns its outputs.
        """
        comp, det, sim = self.det_comp, self.det, self.sim
        pend = int(self.dv[_loop.DV_PENDING])
        self.dv[_loop.DV_PENDING] = 0.0
        t = sim._t
        out = []
        if pend & _loop.PEND_IMU_CODE:
            det._finish_imu(int(self.dv[_loop.DV_IMU_CODE]), sim._imu)
            out += comp._status()
        elif pend & _loop.PEND_IMU:
            out += comp.handle(IMU, sim._imu, t)
        if pend & _loop.PEND_ESC:
            out += comp.handle(ROTOR_SPEEDS, sim._esc, t)
        if pend & _loop.PEND_CMD:
            out += comp.handle(ROTOR_COMMAND, RotorSpeeds(self.sim_comp.command_t,
                                                          np.array(self.sim_comp.command)), t)
        return out

    def _hints(self, t):
        """Ask the setpoint source what the loop may skip from time ``t`` [s] on."""
        comp, spv = self.setpoint_comp, self.spv
        spv[_loop.SPV_STEADY_UNTIL] = comp.steady_until(t)
        spv[_loop.SPV_WAKE] = comp.wake_at(t)
        spv[_loop.SPV_SPIN_AFTER], spv[_loop.SPV_SPIN_RATE] = comp.wake_on_spin(t)
        spv[_loop.SPV_TRACK_Z] = 1.0 if comp.tracks_altitude() else 0.0
        path = comp.timed_path(t)
        spv[_loop.SPV_PATH] = 0.0 if path is None else 1.0
        spv[_loop.SPV_PATH_ERR] = -math.inf
        if path is None:
            self.path_args = _NO_PATH
        else:
            spv[_loop.SPV_PATH_T0] = path.t0
            self.path_args = (path.points, path.times, path.speeds)

    def _observed(self, odom):
        """Tell the setpoint source of the odometry the loop kept from it (and its lowest z)."""
        self.setpoint_comp.observe(odom, float(self.spv[_loop.SPV_Z_MIN]))
        self.spv[_loop.SPV_Z_MIN] = math.inf

    def _flush_log(self):
        n = int(self.logv[_loop.LOG_COUNT])
        if n:
            self.recorder.extend_log(self.log_rows[:n], self.log_sps[:n], self.log_tilts[:n])
            self.logv[_loop.LOG_COUNT] = 0.0
        self.recorder._next_log = float(self.logv[_loop.LOG_NEXT])

    def _odometry(self):
        o = self.odom.copy()
        return OdometrySample(float(o[0]), o[1:4], o[4:7], o[7:11], o[11:14])

    def _truth(self):
        s = self.s.copy()
        return OdometrySample(float(self.sv[_loop.T]), s[0:3], s[3:6], s[6:10], s[10:13])

    def _battery(self):
        c, sv = self.sim.config, self.sv
        return BatterySample(float(sv[_loop.T]), max(0.0, c.battery_energy - sv[_loop.ENERGY]),
                             c.battery_energy, c.battery_voltage, float(sv[_loop.POWER]))

    def _store(self):
        """Copy the loop's arrays back into the objects (before the bus steps, at the end)."""
        sim, sv = self.sim, self.sv
        sim._s = self.s.copy()
        sim._t, sim._n_base = float(sv[_loop.T]), int(sv[_loop.N_BASE])
        sim._energy, sim._power = float(sv[_loop.ENERGY]), float(sv[_loop.POWER])
        sim._steps, sim._cmd = int(sv[_loop.STEPS]), self.sim_cmd.copy()
        sim._set_wind(tuple(self.wind.tolist()))
        for tk, row in zip(self._tickers, self.ticks):
            tk.tick[:] = row
        for n, i in zip(self._streams, self.idx):
            n.advance(i)
        comp = self.sim_comp
        if not math.isnan(self.imu[0]):
            sim._imu = ImuSample(float(self.imu[0]), self.imu[1:4].copy(), self.imu[4:7].copy())
            comp._seen[IMU] = sim._imu.t
        if not math.isnan(self.esc[0]):
            sim._esc = RotorSpeeds(float(self.esc[0]), self.esc[1:5].copy())
            comp._seen[ROTOR_SPEEDS] = sim._esc.t
        cv, fc = self.cv, self.fc
        if not math.isnan(self.odom[0]):
            sim._odom = self._odometry()
            comp._seen[ODOM] = sim._odom.t
            self.ctrl_comp.odom = sim._odom
            self._observed(sim._odom)
        comp.command = self.cmd_held.copy()
        comp.command_t = None if math.isnan(cv[_loop.CMD_T]) else float(cv[_loop.CMD_T])
        self.ctrl_comp.next_tick = float(cv[_loop.NEXT_TICK])
        if not math.isnan(cv[_loop.T_LAST]):
            fc.t_last = float(cv[_loop.T_LAST])
            (self._ft or fc.nominal)._has_status = True
        fc.command = self.fc_command.copy()
        self._flush_log()
        self._sync_setpoint()
        self._store_detector()
        if self._fresh:                         # the recorder's newest truth sample
            self._deliver([(BATTERY, self._battery()),
                           (TRUTH_ROTORS, RotorSpeeds(sim._t, sim._s[13:17].copy())),
                           (TRUTH, self._truth())])
        self.bus.t = sim._t

    def _sync_setpoint(self):
        """Hand the setpoint ticks the loop took to the objects (the last one is in ``cv``).

        Silent ticks re-stamped the setpoint, path ticks sampled the source's timed path
        (their largest tracking error goes to the source): the controller and the recorder
        get the newest setpoint, the bus counts them, the source its next tick.
        """
        spv, cv = self.spv, self.cv
        ticks = int(spv[_loop.SPV_TICKS])
        if not ticks:
            return
        sp = Setpoint(float(cv[_loop.SP_T]), cv[_loop.SP_POS:_loop.SP_POS + 3].copy(),
                      cv[_loop.SP_VEL:_loop.SP_VEL + 3].copy())
        self.ctrl_comp.setpoint = self.recorder.setpoint = sp
        self.setpoint_comp.next_tick = spv[_loop.SPV_NEXT]
        self.bus.counts[SETPOINT] = self.bus.counts.get(SETPOINT, 0) + ticks
        spv[_loop.SPV_TICKS] = 0.0
        if spv[_loop.SPV_PATH] != 0.0 and spv[_loop.SPV_PATH_ERR] > -math.inf:
            self.setpoint_comp.observe_path(float(spv[_loop.SPV_PATH_ERR]))
            spv[_loop.SPV_PATH_ERR] = -math.inf

    def _deliver(self, samples):
        """Deliver the simulator's samples to their subscribers as the bus does.

        Counted in :meth:`_advance` (one per loop step), not here.
        """
        self.bus._queue.extend(samples)
        self.bus._deliver(float(self.sv[_loop.T]))

    # -- running ----------------------------------------------------------------------------
    def run(self, until, stop=None):
        """Advance to time ``until`` [s] or until ``stop()``; return the end time [s].

        Raises whatever ``bus.spin_once`` raises in a step it takes (SimulationDiverged, the
        controller's ControlDesignError), and ControlDesignError for a non-finite command
        inside the loop, with the bus's message.
        """
        bus = self.bus
        if bus.t is None:
            bus.start()
        self._load()
        try:
            while bus.t < until - 1e-9 and not (stop and stop()):
                if self.ctrl_comp.setpoint is None or \
                        self.setpoint_comp.needs_every_odometry() or \
                        (self.det is not None and not self.det_ok):
                    self._bus_step()          # the loop needs a setpoint to extrapolate
                    continue
                code, taken = self._advance(until)
                if code & _loop.STOP_COMMAND:
                    from .control import ControlDesignError
                    raise ControlDesignError(
                        f'non-finite rotor command at t = {self.cv[_loop.T_LAST]}: '
                        f'{self.fc_command.tolist()}')
                if code & _loop.STOP_NOISE:
                    for k, n in enumerate(self._streams):
                        n.advance(self.idx[k])
                        self.rows[k], self.idx[k] = n.ready()
                if code & _loop.STOP_LOG_FULL:
                    self._flush_log()
                if code & _loop.STOP_LOG:
                    self._sync_setpoint()            # the recorder logs the newest setpoint
                    t = float(self.sv[_loop.T])
                    self._deliver([(BATTERY, self._battery()),
                                   (TRUTH_ROTORS, RotorSpeeds(t, self.s[13:17].copy())),
                                   (TRUTH, self._truth())])
                    self.logv[_loop.LOG_NEXT] = self.recorder._next_log
                if code & _loop.STOP_DETECTOR:
                    self._store()
                    self._loaded = False
                    out = self._feed_detector()
                    if code & _loop.STOP_SETPOINT:
                        self._setpoint_tick(out)
                    else:
                        bus._publish(self.det_comp, out)
                        bus._deliver(bus.t)
                    self._load()
                elif code & _loop.STOP_SETPOINT:
                    self._setpoint_tick()
                if code & _loop.STOP_BUS:
                    self._bus_step()
                else:
                    bus.t = float(self.sv[_loop.T])
        finally:
            if self._loaded:                    # not after a bus step that raised
                self._store()
        return bus.t

    def _bus_step(self):
        """Let the bus take one step (the objects hold the state meanwhile)."""
        self._store()
        self._loaded = False
        self.bus.spin_once()
        self.bus_steps += 1
        self._load()

    def _advance(self, until):
        sim, cv = self.sim, self.cv
        events = sim._events
        oracle = self.oracle
        bus_at = oracle.at if oracle is not None and not oracle.done else math.inf
        if self.bus._delayed:
            bus_at = min(bus_at, self.bus._delayed[0][0] + 1e-9)
        code, taken = _loop.run(
            sim._vp, self.sv, self.s, self.sim_cmd, self.wind, sim._eff_a, sim._running,
            sim._gyro_bias, sim._accel_bias, self.ticks, self.rows[0], self.rows[1],
            self.rows[2], self.rows[3], sim._wv, sim._turb, self.rows[4], self.idx, self.imu,
            self.odom, self.esc, cv,
            self.cmd_held, self.fc_command, self.fc.nominal.cfg, self.fc.nominal.state,
            self.fc.nominal._diag, *self.f_args, self.fc.motor.state, self.recorder.metrics,
            float(until), CHUNK, events[0].t if events else math.inf,
            bus_at, self.spv, self.logv, self.log_rows, self.log_sps, self.log_tilts, self.dv,
            *self.det_args, *self.path_args, sim._odom_ring, sim._odom_ring_idx,
            self.scratch)
        self.calls += 1
        self.kernel_steps += taken
        self._fresh += taken
        counts = self.bus.counts
        for name in (IMU, ODOM, ROTOR_SPEEDS, BATTERY, TRUTH, TRUTH_ROTORS):
            counts[name] = counts.get(name, 0) + taken
        counts[ROTOR_COMMAND] = counts.get(ROTOR_COMMAND, 0) + int(cv[_loop.CMD_COUNT])
        cv[_loop.CMD_COUNT] = 0.0
        return code, taken

    def _setpoint_tick(self, faults=()):
        """Give the setpoint source the step's odometry and deliver its setpoint.

        ``faults``: the detector node's outputs of the step (queued before the setpoint's,
        as on the bus).
        """
        odom = self._odometry()
        comp, spv, bus = self.setpoint_comp, self.spv, self.bus
        self._sync_setpoint()
        comp.next_tick = spv[_loop.SPV_NEXT]                # after the loop's own ticks
        self._observed(odom)
        out = comp.handle(ODOM, odom, odom.t)
        if faults:
            bus._publish(self.det_comp, faults)
        bus._publish(comp, out)
        bus._deliver(odom.t)                     # setpoint, state, requests (slow: delayed)
        self._set_setpoint(self.cv, self.ctrl_comp.setpoint)
        spv[_loop.SPV_NEXT] = comp.next_tick
        self._hints(odom.t)


__all__ = ['CHUNK', 'FastLoop', 'unsupported']
