"""The closed loop compiled: vehicle, sensors, flight controller and scoring for many steps.

:func:`run` advances what the in-process bus would do in one ``spin_once`` per step for the
graph of a simulated flight (simulator, an optional detector node, setpoints, the
controller, the recorder; :mod:`quad_emergency.core.fastloop` wires it), in the same order
and with the same kernels:

1. the vehicle: command limit, RK4 step, ESC cut-off (:func:`.plant.step`), time;
2. the sensors due at the new time, with the simulator's own noise rows;
3. the odometry to the controller when its tick is due: the setpoint extrapolated
   ``pos + vel (t - t_sp)``, the flight controller's rate gate, the nominal or the
   fault-tolerant law (:func:`.nominal.update`, :func:`.fault_tolerant.update`), the command
   held for the next step;
4. the truth to the recorder's score (:func:`.scoring.score_truth`).

With a detector node (``dv[DV_ON]``) the step's new IMU sample goes to
:func:`.detection.imu_step`, its telemetry and the controller's command to
:func:`.detection.telemetry_step` and :func:`.detection.command_step` (the detector's own
bookkeeping, shared with RotorFailureDetector), in the bus's order, and the node's heartbeat
is kept in ``dv``; an input the detector needs Python for ends the loop after the step
(:data:`STOP_DETECTOR`, ``dv[DV_PENDING]`` the inputs still to be fed).

It returns to Python (:data:`STOP_*` bits) *before* a step that needs the bus (a scheduled
failure, the oracle's declaration, ground contact, a non-finite state: the state is left as
it was), when a noise block is used up (before the step), and *after* a step whose odometry
reaches the setpoint source's tick or whose truth reaches the recorder's log tick (Python
delivers those samples), on a non-finite command, at ``until`` or after ``max_steps``.
"""

import math

import numpy as np

from . import fault_tolerant as _ft
from . import nominal as _nominal
from .motor import measure as measure_speeds
from .detection import CMD_OUT_OF_ORDER, QUEUE_FULL, ST_ARMED_AT, ST_MAX, ST_T_IMU, \
    command_step, imu_step, take_telemetry, telemetry_step
from .jit import borrow, njit, njit_inline
from .path import distance, sample as sample_path
from .plant import EPS_T, TICK_NEXT, add_noise, limit_command, ring_deliver, ring_push, \
    sense_imu, sense_odometry, step, ticker_due, turbulent, wind_at
from .rigid_body import RK4_WORK, specific_force
from .scoring import score_truth, truth_row

# stop bits
STOP_UNTIL = 1        # time reached ``until`` or the step budget is spent
STOP_BUS = 2          # the next step needs the bus (not taken)
STOP_NOISE = 4        # a noise block is used up (next step not taken)
STOP_SETPOINT = 8     # the step's odometry reached the setpoint tick (step taken)
STOP_LOG = 16         # the step's truth reached the log tick (step taken)
STOP_COMMAND = 32     # the controller returned a non-finite command (step taken)
STOP_LOG_FULL = 64    # the log buffer is full (step taken)
STOP_DETECTOR = 128   # the detector node needs Python for inputs of the step (step taken)

# simulator scalars ``sv``
T, T_BASE, N_BASE, DT, ENERGY, POWER, CAPACITY, STOP_SPEED, GROUND, STEPS, NOISY = range(11)
GYRO_SD, ACCEL_SD, POS_SD, VEL_SD, ATT_SD, RATE_SD, ESC_SD = range(11, 18)
WIND_VARIES = 18      # 1.0: the wind is updated after every step (turbulence, gust)
GYRO_LIMIT = 19       # [rad/s] the gyro's clipping level (inf: none)
ODOM_LATENCY = 20     # [s] odometry measurement -> delivery
SIM_SIZE = 21
# sensor streams (rows of ``ticks``, entries of ``idx``)
IMU, ODOM, ESC = 0, 1, 2
GYRO_ROW, ACCEL_ROW, ODOM_ROW, ESC_ROW, WIND_ROW = 0, 1, 2, 3, 4
# controller scalars ``cv``
T_LAST = 0            # [s] the flight controller's last law call; NaN: none
PERIOD = 1            # [s] its rate gate
MODE = 2              # 0 nominal, 1 fault-tolerant
NEXT_TICK = 3         # [s] the controller node's next tick on odometry stamps
CONTROL_PERIOD = 4    # [s] between those ticks
SP_T = 5              # [s] stamp of the setpoint in force
SP_POS = 6            # 3 values [m; world ENU]
SP_VEL = 9            # 3 values [m/s; world ENU]
CMD_T = 12            # [s] stamp of the newest command; NaN: none
CMD_COUNT = 13        # commands published here (ROTOR_COMMAND samples)
CTRL_SIZE = 14
# setpoint source ``spv``: its tick on odometry stamps, and how long its output stays put
SPV_NEXT, SPV_PERIOD, SPV_STEADY_UNTIL, SPV_TICKS, SPV_WAKE = range(5)
# ... and a spin-up watch: wake from SPV_SPIN_AFTER [s] once |r| >= SPV_SPIN_RATE [rad/s];
# with SPV_TRACK_Z the lowest odometry altitude [m] the source has not seen is SPV_Z_MIN
SPV_SPIN_AFTER, SPV_SPIN_RATE, SPV_TRACK_Z, SPV_Z_MIN = range(5, 9)
# ... and its timed path: with SPV_PATH the ticks sample the path (start SPV_PATH_T0 [s]) here
# and SPV_PATH_ERR [m] is the largest |odometry position - setpoint| at those ticks
SPV_PATH, SPV_PATH_T0, SPV_PATH_ERR = range(9, 12)
SPV_SIZE = 12
# recorder ``logv``: its log tick, whether rows are logged here (no map to check), rows logged
LOG_NEXT, LOG_PERIOD, LOG_HERE, LOG_COUNT = range(4)
# the detector node ``dv`` (DetectorComponent and what RotorFailureDetector keeps in Python)
DV_ON = 0             # 1.0: a detector node is fed here
DV_DECLARE = 1        # 1.0: it publishes its status (heartbeats)
DV_BEAT_NEXT = 2      # [s] its heartbeat's next tick (Every.next)
DV_BEAT_PERIOD = 3    # [s] the heartbeat
DV_BEATS = 4          # heartbeats published here
DV_BEAT_T = 5         # [s] the newest one's stamp
DV_BEAT_MAX = 6       # the detector's max_statistic then
DV_BEAT_ARMED = 7     # 1.0: the detector was armed then
DV_COMP_CMD_T = 8     # [s] the node's newest command stamp; NaN: none
DV_CMD_PERIOD = 9     # [s] the node's command_period
DV_MAX_WAIT = 10      # [s] the node's max_wait
DV_ESC_FLOOR = 11     # [rad/s] the ESC deficit floor (esc_z esc_noise)
DV_ESC_REL = 12       # esc_relative_tolerance
DV_ESC_SAMPLES = 13   # esc_samples
DV_HAS_W0 = 14        # 1.0: the motor model starts at measured speeds
DV_WARMUP = 15        # [s] warm-up before the tests arm
DV_LATE = 16          # late commands counted here
DV_PENDING = 17       # PEND_* bits: the step's inputs Python still has to feed
DV_IMU_CODE = 18      # imu_step's code of the step's IMU sample (with PEND_IMU_CODE)
DV_SPIN = 19          # the rotors' spin directions (4)
DV_ESC_DELAY = 23     # [s] esc_delay_uncertainty
DV_SIZE = 24
PEND_IMU, PEND_IMU_CODE, PEND_ESC, PEND_CMD = 1, 2, 4, 8
#: floats of :func:`_control`'s scratch
CONTROL_WORK = 10 + max(_ft.WORK_SIZE, _nominal.WORK_SIZE)
#: floats of :func:`run`'s ``scratch`` (its working arrays; the caller keeps one)
SCRATCH = 44 + RK4_WORK + CONTROL_WORK


@njit_inline
def _sample_sensors(vp, sv, s, wind_w, eff, gyro_bias, accel_bias, ticks, gyro_rows,
                    accel_rows, odom_rows, esc_rows, idx, zero, imu, odom, esc, sf, work, ring,
                    ring_idx, measured):
    """Take the samples due at ``sv[T]`` (as Simulator does); return True for new odometry.

    With an odometry latency a measurement goes into ``ring`` (the simulator's own) and
    ``odom`` gets the sample that has become due (``measured``: scratch of 13).
    """
    t = sv[T]
    noisy = sv[NOISY] != 0.0
    limit = sv[GYRO_LIMIT]
    if ticker_due(ticks[IMU], t):
        imu[0] = t
        specific_force(vp, s, wind_w, eff, sf, work)
        if noisy:
            sense_imu(vp, s, sf, gyro_bias, accel_bias, sv[GYRO_SD], sv[ACCEL_SD],
                      gyro_rows[idx[GYRO_ROW]], accel_rows[idx[ACCEL_ROW]], True, limit,
                      imu[1:4], imu[4:7])
            idx[GYRO_ROW] += 1
            idx[ACCEL_ROW] += 1
        else:
            sense_imu(vp, s, sf, gyro_bias, accel_bias, 0.0, 0.0, zero, zero, False, limit,
                      imu[1:4], imu[4:7])
    new_odom = ticker_due(ticks[ODOM], t)
    latency = sv[ODOM_LATENCY]
    if new_odom:
        row = measured if latency > 0.0 else odom[1:14]
        if noisy:
            sense_odometry(vp, s, sv[POS_SD:RATE_SD + 1], odom_rows[idx[ODOM_ROW]], True, limit,
                           row)
            idx[ODOM_ROW] += 1
        else:
            sense_odometry(vp, s, sv[POS_SD:RATE_SD + 1], zero, False, limit, row)
        if latency > 0.0:
            ring_push(ring, ring_idx, t, measured)
        else:
            odom[0] = t
    if latency > 0.0:
        new_odom = ring_deliver(ring, ring_idx, t, latency, odom)
    if ticker_due(ticks[ESC], t):
        esc[0] = t
        if noisy:
            add_noise(s[13:17], zero, sv[ESC_SD], esc_rows[idx[ESC_ROW]], esc[1:5])
            idx[ESC_ROW] += 1
        else:
            esc[1:5] = s[13:17]
    return new_odom


@njit_inline
def _blocks_left(sv, ticks, t_next, gyro_rows, odom_rows, esc_rows, wind_rows, wv, idx):
    """Return False if a sensor due at ``t_next`` [s] or the turbulence has no row left."""
    if sv[WIND_VARIES] != 0.0 and turbulent(wv) and idx[WIND_ROW] >= wind_rows.shape[0]:
        return False
    if sv[NOISY] == 0.0:
        return True
    if t_next >= ticks[IMU, TICK_NEXT] - EPS_T and \
            (idx[GYRO_ROW] >= gyro_rows.shape[0] or idx[ACCEL_ROW] >= gyro_rows.shape[0]):
        return False
    if t_next >= ticks[ODOM, TICK_NEXT] - EPS_T and idx[ODOM_ROW] >= odom_rows.shape[0]:
        return False
    if t_next >= ticks[ESC, TICK_NEXT] - EPS_T and idx[ESC_ROW] >= esc_rows.shape[0]:
        return False
    return True


@njit_inline
def _control(vp, cv, odom, cmd_held, fc_command, n_cfg, n_state, n_diag, f_cfg, f_table,
             f_state, f_diag, motor, work):
    """The controller node on new odometry: tick, rate gate, law; False on a bad command.

    ``work``: :data:`CONTROL_WORK` scratch floats (the setpoint, the command, the law's).
    """
    t = odom[0]
    if t < cv[NEXT_TICK] - EPS_T:
        return True
    dt_sp = max(0.0, t - cv[SP_T])
    sp, cmd, zero, law_work = work[0:3], work[3:7], work[7:10], work[10:CONTROL_WORK]
    for j in range(3):
        sp[j] = cv[SP_POS + j] + cv[SP_VEL + j] * dt_sp
    vel_ff = cv[SP_VEL:SP_VEL + 3]
    t_last = cv[T_LAST]
    if t_last != t_last or not (t - t_last < cv[PERIOD] - 1e-6):
        cv[T_LAST] = t
        pos, vel, quat, omega = odom[1:4], odom[4:7], odom[7:11], odom[11:14]
        if cv[MODE] == 1.0:
            _ft.update(vp, f_cfg, f_table, f_state, motor, t, pos, vel, quat, omega, sp,
                       vel_ff, cmd, f_diag, law_work)
        else:
            zero[:] = 0.0
            _nominal.update(vp, n_cfg, n_state, motor, t, pos, vel, quat, omega, sp, vel_ff,
                            zero, cmd, n_diag, law_work)
        for i in range(4):
            if not math.isfinite(cmd[i]):
                fc_command[:] = cmd
                return False
        fc_command[:] = cmd
    cmd_held[:] = fc_command
    cv[CMD_T] = t
    cv[CMD_COUNT] += 1.0
    cv[NEXT_TICK] = t + cv[CONTROL_PERIOD]
    return True


@njit_inline
def _would_wait(dv, t):
    """Return True if the node would hold a sample at ``t`` [s] for its command."""
    ct = dv[DV_COMP_CMD_T]
    return ct == ct and t > ct + dv[DV_CMD_PERIOD] + EPS_T and 0.0 < dv[DV_MAX_WAIT] - EPS_T


@njit_inline
def _beat(dv, st):
    """The node's status check with the status unchanged: the heartbeat when due."""
    if dv[DV_DECLARE] == 0.0:
        return
    t = st[ST_T_IMU]
    if t != t:
        t = 0.0
    if t >= dv[DV_BEAT_NEXT] - EPS_T:
        dv[DV_BEAT_NEXT] = t + dv[DV_BEAT_PERIOD]
        dv[DV_BEATS] += 1.0
        dv[DV_BEAT_T] = t
        dv[DV_BEAT_MAX] = st[ST_MAX]
        dv[DV_BEAT_ARMED] = 1.0 if st[ST_T_IMU] >= st[ST_ARMED_AT] - EPS_T else 0.0


@njit_inline
def _det_telemetry(dvp, dv, st, ms, queue, esc, counts):
    """The detector's telemetry while nothing is flagged (:func:`.detection.telemetry_step`).

    Returns False, having changed nothing, if the sample is out of order, the motor model
    has not started or a rotor reaches the flag count: Python's (``update_telemetry``).
    """
    top = telemetry_step(dvp, st, ms, queue, esc[0], esc[1:5], dv[DV_SPIN:DV_SPIN + 4],
                         dv[DV_ESC_FLOOR], dv[DV_ESC_REL], dv[DV_ESC_DELAY], counts)
    if top < 0 or top >= dv[DV_ESC_SAMPLES]:
        return False
    take_telemetry(st, esc[0], counts)
    return True


@njit_inline
def _det_command(dvp, dv, st, ms, queue, w0, t, cmd):
    """The node's command (:func:`.detection.command_step`); False: Python's (nothing done)."""
    done = command_step(dvp, st, ms, queue, t, cmd, w0, dv[DV_HAS_W0] != 0.0, dv[DV_WARMUP])
    if done == CMD_OUT_OF_ORDER or done == QUEUE_FULL:
        return False
    if done == 0:
        dv[DV_LATE] += 1.0
    ct = dv[DV_COMP_CMD_T]
    dv[DV_COMP_CMD_T] = t if ct != ct else max(ct, t)
    return True


@njit
def run(vp, sv, s, sim_cmd, wind_w, eff, running, gyro_bias, accel_bias, ticks, gyro_rows,
        accel_rows, odom_rows, esc_rows, wv, turb, wind_rows, idx, imu, odom, esc, cv,
        cmd_held, fc_command,
        n_cfg, n_state, n_diag, f_cfg, f_table, f_state, f_diag, motor, metrics, until,
        max_steps, next_event_t, bus_at, spv, logv, log_rows, log_sps, log_tilts, dv, dvp, fw,
        iw, queue, det_st, det_ms, det_w0, path_points, path_times, path_speeds, odom_ring,
        odom_ring_idx, scratch):
    """Advance the closed loop (see the module docstring); return (stop bits, steps taken).

    Every array is updated in place: ``s`` (17) the truth state, ``sv`` the simulator
    scalars, ``wind_w`` (3) and ``turb`` (3) the wind and its turbulence (``wv`` the wind
    parameters of :func:`.plant.wind_at`, ``wind_rows`` its noise), ``sim_cmd`` (4) the
    limited command of the last step, ``ticks`` (3, 3) and ``idx`` (5) the sample instants
    and noise-row indices, ``imu`` (7), ``odom`` (14) and
    ``esc`` (5) the latest samples (stamp first), ``cv`` the controller scalars,
    ``cmd_held`` (4) the command the vehicle holds, ``fc_command`` (4) the flight
    controller's last output, the laws' state vectors and ``motor``, and ``metrics``.
    Thresholds [s]: ``until`` (stop when reached), ``next_event_t`` (a failure scheduled, it
    applies at the start of a step), ``bus_at`` (the bus must take the step that reaches it:
    the oracle's declaration, a delayed answer of a slow component); ``inf`` for none.
    ``spv``: the setpoint source's tick; a tick before ``SPV_STEADY_UNTIL`` (its output is
    constant with zero velocity until then) only re-stamps the setpoint here, with
    ``SPV_PATH`` a tick samples the timed path ``path_points``, ``path_times``,
    ``path_speeds`` (:func:`.path.sample`) here unless the step returns at a log tick or a
    wake (the source takes that tick), a later one returns, and so does odometry at
    ``SPV_WAKE`` or the spin-up watch's (the source must see it). ``logv``: the recorder's
    log tick; with ``LOG_HERE`` the rows go into ``log_rows``, ``log_sps``,
    ``log_tilts`` (``LOG_COUNT`` of them), else the loop returns at the tick. ``dv``: the
    detector node (``DV_*``; ``DV_ON`` 0 for none), ``dvp``, ``fw``, ``iw`` the detector's
    vehicle parameters and workspace, ``queue``, ``det_st``, ``det_ms``, ``det_w0`` its
    pending commands, state vector, motor state and the measured start speeds.
    """
    # the arrays without reference counts (:func:`.jit.borrow`): the caller holds them
    vp, sv, s, sim_cmd, wind_w, eff = borrow(vp), borrow(sv), borrow(s), borrow(sim_cmd), \
        borrow(wind_w), borrow(eff)
    running, gyro_bias, accel_bias, ticks = borrow(running), borrow(gyro_bias), \
        borrow(accel_bias), borrow(ticks)
    gyro_rows, accel_rows, odom_rows, esc_rows = borrow(gyro_rows), borrow(accel_rows), \
        borrow(odom_rows), borrow(esc_rows)
    wv, turb, wind_rows, idx = borrow(wv), borrow(turb), borrow(wind_rows), borrow(idx)
    imu, odom, esc, cv = borrow(imu), borrow(odom), borrow(esc), borrow(cv)
    cmd_held, fc_command = borrow(cmd_held), borrow(fc_command)
    n_cfg, n_state, n_diag = borrow(n_cfg), borrow(n_state), borrow(n_diag)
    f_cfg, f_table, f_state, f_diag = borrow(f_cfg), borrow(f_table), borrow(f_state), \
        borrow(f_diag)
    motor, metrics, spv, logv = borrow(motor), borrow(metrics), borrow(spv), borrow(logv)
    log_rows, log_sps, log_tilts = borrow(log_rows), borrow(log_sps), borrow(log_tilts)
    dv, dvp, fw, iw, queue = borrow(dv), borrow(dvp), borrow(fw), borrow(iw), borrow(queue)
    det_st, det_ms, det_w0 = borrow(det_st), borrow(det_ms), borrow(det_w0)
    path_points, path_times, path_speeds = borrow(path_points), borrow(path_times), \
        borrow(path_speeds)
    odom_ring, odom_ring_idx = borrow(odom_ring), borrow(odom_ring_idx)
    scratch = borrow(scratch)
    s_new, cmd_lim, measured, zero = scratch[0:17], scratch[17:21], scratch[21:34], \
        scratch[34:38]
    sf, sf_imu, work = scratch[38:41], scratch[41:44], scratch[44:44 + RK4_WORK]
    control_work = scratch[44 + RK4_WORK:SCRATCH]
    zero[:] = 0.0
    counts = np.zeros(4, dtype=np.int64)
    dt = sv[DT]
    taken = 0
    while taken < max_steps:
        t = sv[T]
        if t >= until - EPS_T:
            return STOP_UNTIL, taken
        t_next = sv[T_BASE] + (sv[N_BASE] + 1.0) * dt
        if next_event_t <= t + EPS_T or t_next >= bus_at - EPS_T:
            return STOP_BUS, taken
        if not _blocks_left(sv, ticks, t_next, gyro_rows, odom_rows, esc_rows, wind_rows, wv,
                            idx):
            return STOP_NOISE, taken
        if sv[ENERGY] >= sv[CAPACITY]:
            limit_command(vp, zero, running, cmd_lim)       # the battery is empty
        else:
            limit_command(vp, cmd_held, running, cmd_lim)
        energy = step(vp, s, dt, cmd_lim, wind_w, eff, sv[STOP_SPEED], s_new, sf, work)
        if (s_new[2] <= sv[GROUND] and s_new[5] < 0.0) or \
                not math.isfinite(s_new[2] + s_new[10] + s_new[11] + s_new[12]):
            return STOP_BUS, taken                          # contact or divergence: the bus
        s[:] = s_new
        sim_cmd[:] = cmd_lim
        sv[ENERGY] += energy
        sv[POWER] = energy / dt
        sv[N_BASE] += 1.0
        sv[T] = sv[T_BASE] + sv[N_BASE] * dt
        sv[STEPS] += 1.0
        taken += 1
        if sv[WIND_VARIES] != 0.0:
            if turbulent(wv):
                wind_at(wv, turb, sv[T], dt, wind_rows[idx[WIND_ROW]], wind_w)
                idx[WIND_ROW] += 1
            else:
                wind_at(wv, turb, sv[T], dt, zero, wind_w)
        stop = 0
        silent = False
        sampled = False
        new_odom = _sample_sensors(vp, sv, s, wind_w, eff, gyro_bias, accel_bias, ticks,
                                   gyro_rows, accel_rows, odom_rows, esc_rows, idx, zero, imu,
                                   odom, esc, sf_imu, work, odom_ring, odom_ring_idx,
                                   measured)
        if esc[0] == sv[T]:
            measure_speeds(motor, esc[0], esc[1:5])     # the controller's ESC telemetry
        pend = 0
        if dv[DV_ON] != 0.0:
            t = sv[T]
            if imu[0] == t:
                if _would_wait(dv, t):
                    pend |= PEND_IMU
                else:
                    code = imu_step(dvp, fw, iw, queue, t, imu[1:4], imu[4:7])
                    if code:
                        pend |= PEND_IMU_CODE
                        dv[DV_IMU_CODE] = code
                    else:
                        _beat(dv, det_st)
            if esc[0] == t:
                if pend or _would_wait(dv, t) or not _det_telemetry(dvp, dv, det_st, det_ms,
                                                                    queue, esc, counts):
                    pend |= PEND_ESC
                else:
                    _beat(dv, det_st)
        if new_odom:
            spun = odom[0] >= spv[SPV_SPIN_AFTER] - EPS_T and abs(odom[13]) >= spv[SPV_SPIN_RATE]
            wake = odom[0] >= spv[SPV_WAKE] - EPS_T or spun     # the source must see it
            if odom[0] >= spv[SPV_NEXT] - EPS_T:
                if odom[0] < spv[SPV_STEADY_UNTIL] - EPS_T:
                    silent = True               # the same setpoint, stamped after the law
                elif spv[SPV_PATH] != 0.0 and not wake and (logv[LOG_HERE] != 0.0 or
                                                            odom[0] < logv[LOG_NEXT] - EPS_T):
                    sampled = True              # the path's next setpoint, after the law
                else:
                    stop |= STOP_SETPOINT
            if wake:
                stop |= STOP_SETPOINT
            if spv[SPV_TRACK_Z] != 0.0:
                spv[SPV_Z_MIN] = min(spv[SPV_Z_MIN], odom[3])
            if not _control(vp, cv, odom, cmd_held, fc_command, n_cfg, n_state, n_diag,
                            f_cfg, f_table, f_state, f_diag, motor, control_work):
                return stop | STOP_COMMAND, taken
            if dv[DV_ON] != 0.0 and cv[CMD_T] == odom[0]:        # a command published
                if pend or not _det_command(dvp, dv, det_st, det_ms, queue, det_w0, odom[0],
                                            cmd_held):
                    pend |= PEND_CMD
        if pend:
            dv[DV_PENDING] = pend
            stop |= STOP_DETECTOR
        t = sv[T]
        cos_tilt = score_truth(metrics, t, s)
        if t >= logv[LOG_NEXT] - EPS_T:
            if logv[LOG_HERE] != 0.0:
                n = int(logv[LOG_COUNT])
                log_tilts[n] = truth_row(t, s, cv[SP_T], cv[SP_POS:SP_POS + 3],
                                         cv[SP_VEL:SP_VEL + 3], cos_tilt, log_rows[n],
                                         log_sps[n])
                logv[LOG_COUNT] = n + 1
                logv[LOG_NEXT] = t + logv[LOG_PERIOD]
                if n + 1 == log_rows.shape[0]:
                    stop |= STOP_LOG_FULL
            else:
                stop |= STOP_LOG
        if silent or sampled:
            if sampled:
                sample_path(path_points, path_times, path_speeds, spv[SPV_PATH_T0], odom[0],
                            cv[SP_POS:SP_POS + 3], cv[SP_VEL:SP_VEL + 3])
                spv[SPV_PATH_ERR] = max(spv[SPV_PATH_ERR],
                                        distance(odom[1:4], cv[SP_POS:SP_POS + 3]))
            spv[SPV_NEXT] = odom[0] + spv[SPV_PERIOD]
            spv[SPV_TICKS] += 1.0
            cv[SP_T] = odom[0]
        if stop:
            return stop, taken
    return STOP_UNTIL, taken
