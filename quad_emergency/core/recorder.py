"""Score a flight from its topics: the trajectory log and the summary of ``summary.json``.

:class:`FlightRecorder` is a listening component: it hears the simulator's noise-free state
(``/sim/truth``, and ``/sim/rotor_speeds`` published just before it), the setpoints, the
fault status, the battery and the touchdown, and keeps what the summary
(:data:`~quad_emergency.core.scenario.SUMMARY_FIELDS`) is computed from. The
in-process runner adds it to the bus; the ROS launcher feeds it from a probe node, so both
score a flight the same way. With truth on every simulator step (in process) the extrema are
exact; over DDS they are taken on the truth samples published (100 Hz by default).
"""

import math

import numpy as np

from .graph import Component
from .kernels import scoring as _score
from .topics import BATTERY, FAULT, SETPOINT, TOUCHDOWN, TRUTH, TRUTH_ROTORS

_EPS_T = 1e-9
_NONE = np.zeros(3)


class FlightRecorder(Component):
    """Record and score one flight (see the module docstring).

    Parameters
    ----------
    failure_rotors : tuple
        The rotors the scenario makes fail (empty for none).
    failure_time : float
        When the failure is scheduled [s] (it takes effect at the first step at or after it).
    n_bar_b : array (3,)
        Spin axis the tilt is measured about after the failure [body FLU] (the relaxed hover's
        n_bar; body z without a failure).
    log_rate : float
        [Hz] rows of the trajectory log (``TRAJECTORY_COLUMNS`` of the scenario module).
    obstacle_map : ObstacleMap, optional
        Logged positions inside an obstacle end the flight as a collision.
    """

    name = 'recorder'
    inputs = (TRUTH, TRUTH_ROTORS, SETPOINT, FAULT, TOUCHDOWN, BATTERY)
    outputs = ()

    def __init__(self, failure_rotors, failure_time, n_bar_b, log_rate, obstacle_map=None):
        self.failure_rotors = tuple(failure_rotors)
        self.failure_time = float(failure_time)
        self.n_bar = tuple(float(c) for c in n_bar_b)
        self.log_period = 1.0 / float(log_rate)
        self.map = obstacle_map
        self.rows, self.setpoints, self.tilts = [], [], []
        self._next_log = -math.inf
        self._last = None                 # (row, setpoint, tilt) of the newest truth sample
        self.metrics = np.full(_score.SIZE, np.nan)   # layout in kernels.scoring
        self.metrics[_score.MAX_LOSS] = 0.0
        self.metrics[_score.COS_TILT_MIN] = 1.0
        self.metrics[_score.FAILURE_TIME] = self.failure_time
        self.metrics[_score.HAS_FAILURE] = 1.0 if self.failure_rotors else 0.0
        self.metrics[_score.N_BAR:_score.N_BAR + 3] = self.n_bar
        self.setpoint = None
        self.speeds = (0.0, 0.0, 0.0, 0.0)
        self.declared_at = None
        self.declared = ()
        self.battery = None
        self.first_battery = None
        self.touchdown = None
        self.collision = None

    def _metric(self, key):
        value = float(self.metrics[key])
        return None if math.isnan(value) else value

    @property
    def t_first(self):
        """Return the time of the first truth sample [s] (None before it)."""
        return self._metric(_score.T_FIRST)

    @property
    def t_inj(self):
        """Return the first truth time at or after the scheduled failure [s] (or None)."""
        return self._metric(_score.T_INJ)

    @property
    def z_inj(self):
        """Return the altitude at :attr:`t_inj` [m] (or None)."""
        return self._metric(_score.Z_INJ)

    @property
    def max_loss(self):
        """Return the largest altitude loss below :attr:`z_inj` so far [m]."""
        return float(self.metrics[_score.MAX_LOSS])

    @property
    def cos_tilt_min(self):
        """Return the smallest cosine of the n_bar tilt since the failure (or the start)."""
        return float(self.metrics[_score.COS_TILT_MIN])

    @property
    def done(self):
        """Return True once the flight has ended (touchdown or collision)."""
        return self.touchdown is not None or self.collision is not None

    @property
    def energy_used(self):
        """Return the battery energy used since the first battery sample [J]."""
        if self.battery is None:
            return 0.0
        return self.first_battery.capacity - self.battery.energy

    def handle(self, topic_name, sample, t):
        """Keep what the summary needs; log truth rows at the log rate."""
        if topic_name == TRUTH:
            self._truth(sample)
        elif topic_name == SETPOINT:
            self.setpoint = sample
        elif topic_name == TRUTH_ROTORS:
            self.speeds = tuple(float(w) for w in sample.speeds)
        elif topic_name == BATTERY:
            self.first_battery = self.first_battery or sample
            self.battery = sample
        elif topic_name == TOUCHDOWN:
            self.touchdown = sample
        elif sample.fault and self.declared_at is None:
            at = sample.detected_at if sample.detected_at is not None else sample.t
            self.declared_at, self.declared = at, tuple(sample.failed_rotors)
        return []

    def _truth(self, s):
        t = float(s.t)
        state = np.concatenate([s.pos_w, s.vel_w, s.quat_wxyz, s.omega_b, self.speeds])
        cos_tilt = _score.score_truth(self.metrics, t, state)
        sp = self.setpoint
        row, sp_row = np.empty(_score.ROW_SIZE), np.empty(3)
        if sp is None:
            tilt = _score.truth_row(t, state, math.nan, _NONE, _NONE, cos_tilt, row, sp_row)
        else:
            tilt = _score.truth_row(t, state, float(sp.t), np.asarray(sp.pos_w, dtype=float),
                                    np.asarray(sp.vel_w, dtype=float), cos_tilt, row, sp_row)
        self._last = (row.tolist(), sp_row.tolist(), tilt)
        if t >= self._next_log - _EPS_T:
            self._next_log = t + self.log_period
            self._log()
            self.check_collision(row[1:4])

    def check_collision(self, pos_w):
        """End the flight as a collision if ``pos_w`` [m; world ENU] is inside an obstacle."""
        if self.map is not None:
            hit = self.map.obstacle_at(pos_w)
            if hit is not None:
                self.collision = hit.name

    def extend_log(self, rows, setpoints, tilts):
        """Append rows logged by the compiled loop (arrays of (n, 18), (n, 3), (n,)).

        The rows are kept as views of one copy of each block (``np.array(self.rows)`` stacks
        them with the rows logged here).
        """
        self.rows.extend(rows.copy())
        self.setpoints.extend(setpoints.copy())
        self.tilts.extend(tilts.copy())

    def _log(self):
        row, sp, tilt = self._last
        self.rows.append(row)
        self.setpoints.append(sp)
        self.tilts.append(tilt)

    def finish(self):
        """Log the last state if it is not logged yet (call once at the end of the flight)."""
        if self._last is not None and (not self.rows or self.rows[-1][0] != self._last[0][0]):
            self._log()

    @property
    def peak_tilt(self):
        """Return the largest tilt of n_bar from world z since the failure (or start) [deg]."""
        return math.degrees(math.acos(max(-1.0, min(1.0, self.cos_tilt_min))))

    def context(self, wall):
        """Return the context dict of :func:`~quad_emergency.core.scenario.build_summary`."""
        return dict(wall=wall, t_inj=self.t_inj, max_loss=self.max_loss,
                    peak_tilt=self.peak_tilt, collision=self.collision,
                    energy=self.energy_used)
