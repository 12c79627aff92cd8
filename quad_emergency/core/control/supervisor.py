"""Flight-control supervisor: nominal law until a failure is declared, then the FT law.

Runs the inner loop at ``config.rate_hz`` (>= 500 Hz): called faster, it returns the last
command until the next sample is due (the caller holds it, as a motor driver would). State is
explicit (no globals); time is an argument.
"""

import numpy as np

from .allocation import MotorEstimate
from .config import ControllerConfig, controller_config_from_mapping, load_controller_config
from .fault_tolerant import FaultTolerantController, GainSchedule
from .linearize import ControlDesignError
from .nominal import NominalController

NOMINAL = 'nominal'
FAULT_TOLERANT = 'fault_tolerant'


class FlightController:
    """Select and run the nominal or the fault-tolerant controller.

    Parameters
    ----------
    vehicle : Vehicle
    config : ControllerConfig, mapping or path, optional
        Default: the shipped ``config/controller.yaml``.
    schedules : dict, optional
        Prebuilt :class:`GainSchedule` objects keyed by the tuple of failed rotors (for the
        same vehicle and fault-tolerant config); the rest of ``config.precompute_failures`` is
        built here, anything else at :meth:`declare_failure`.
    """

    def __init__(self, vehicle, config=None, schedules=None):
        if config is None:
            config = load_controller_config()
        elif isinstance(config, dict):
            config = controller_config_from_mapping(config)
        elif not isinstance(config, ControllerConfig):
            config = load_controller_config(config)
        self.vehicle = vehicle
        self.config = config
        self.period = 1.0 / config.rate_hz
        # telemetry one control period old: what a call fuses has surely arrived (kernels.motor)
        self.motor = MotorEstimate(vehicle, gain=config.rotor_speed_gain, min_age=self.period)
        self.nominal = NominalController(vehicle, config.nominal, motor=self.motor)
        self.schedules = dict(schedules or {})
        for k in config.precompute_failures:
            self.prepare((k,))
        self.fault_tolerant = None
        self.failed_rotors = ()
        self.failure_declared_at = None
        self.mode = NOMINAL
        self.t_last = None
        self.command = np.zeros(4)

    def prepare(self, failed_rotors):
        """Build (once) the gain schedule for a failure; return it."""
        key = tuple(int(k) for k in failed_rotors)
        if key not in self.schedules:
            self.schedules[key] = GainSchedule(self.vehicle, key, self.config.fault_tolerant)
        return self.schedules[key]

    def set_rotor_speeds(self, t, rotor_speeds):
        """Reset the rotor-speed estimate (e.g. when a run starts in the air at a trim)."""
        self.motor.reset(t, rotor_speeds)
        self.command = np.array(rotor_speeds, dtype=float)

    def measure_rotor_speeds(self, sample):
        """Take ESC telemetry (a RotorSpeeds: stamp [s], signed speeds [rad/s]).

        It corrects the rotor-speed estimate of both laws at their next update
        (:meth:`MotorEstimate.measure`).
        """
        self.motor.measure(sample.t, sample.speeds)

    def declare_failure(self, failed_rotors, t):
        """Switch to the fault-tolerant law for ``failed_rotors`` (1-based) from time ``t`` [s].

        A repeated declaration of the same rotors is ignored.

        Raises
        ------
        ControlDesignError
            If no fault-tolerant design exists for these rotors (e.g. two adjacent ones).
        """
        key = tuple(int(k) for k in failed_rotors)
        if self.mode == FAULT_TOLERANT and key == self.failed_rotors:
            return
        schedule = self.prepare(key)
        self.motor.advance(t)
        for k in key:                               # a failed rotor makes nothing any more
            self.motor.speeds[k - 1] = 0.0
            self.motor.command[k - 1] = 0.0
            self.motor.distrust(k - 1)
        self.fault_tolerant = FaultTolerantController(
            self.vehicle, key, self.config.fault_tolerant, schedule=schedule, motor=self.motor,
            gyro_range=self.config.gyro_range)
        self.fault_tolerant.reset(t)
        if self.mode == NOMINAL:
            self.fault_tolerant.take_over_integrals(self.nominal.integral_acceleration)
        self.failed_rotors = key
        self.failure_declared_at = t
        self.mode = FAULT_TOLERANT
        self.t_last = None                          # compute at the next update

    def update(self, t, odom, setpoint_w, velocity_w=None):
        """Return the signed rotor-speed commands (4,) [rad/s] to hold from time ``t`` [s]."""
        if self.t_last is not None and t - self.t_last < self.period - 1e-6:
            return self.command
        self.t_last = t
        if self.mode == FAULT_TOLERANT:
            cmd = self.fault_tolerant.update(t, odom, setpoint_w, velocity_w)
        else:
            cmd = self.nominal.update(t, odom, setpoint_w, velocity_w)
        if not np.all(np.isfinite(cmd)):
            raise ControlDesignError(f'non-finite rotor command at t = {t}: {cmd.tolist()}')
        self.command = cmd
        return cmd

    @property
    def status(self):
        """Return the active law's diagnostics (dict) with ``mode`` added."""
        law = self.fault_tolerant if self.mode == FAULT_TOLERANT else self.nominal
        out = dict(law.status)
        out['mode'] = self.mode
        return out
