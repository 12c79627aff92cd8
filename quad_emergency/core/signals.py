"""Samples exchanged between the simulator, detector, controller and (later) ROS topics.

Each dataclass carries exactly what one ROS message will carry, in core units and frames; the
nodes convert at the boundary (e.g. ROS orders quaternions x, y, z, w and gives Odometry twist
in the child (body) frame).

=====================  =============================================
ImuSample              sensor_msgs/Imu
OdometrySample         nav_msgs/Odometry
RotorSpeeds            std_msgs/Float64MultiArray (commands; ESC telemetry)
FaultStatus            diagnostic_msgs/DiagnosticArray (+ a latched flag)
=====================  =============================================
"""

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ImuSample:
    """One IMU reading at time ``t`` [s].

    gyro_b : angular velocity (p, q, r) [rad/s; body FLU]
    accel_b : specific force (acceleration minus gravity) [m/s^2; body FLU]; reads
        (0, 0, +g) at rest
    """

    t: float
    gyro_b: np.ndarray
    accel_b: np.ndarray


@dataclass(frozen=True)
class OdometrySample:
    """State estimate at time ``t`` [s] (from the simulator or the autopilot).

    pos_w [m; world ENU], vel_w [m/s; world ENU], quat_wxyz (body FLU -> world ENU),
    omega_b [rad/s; body FLU]
    """

    t: float
    pos_w: np.ndarray
    vel_w: np.ndarray
    quat_wxyz: np.ndarray
    omega_b: np.ndarray


@dataclass(frozen=True)
class RotorSpeeds:
    """Signed rotor speeds [rad/s] relative to the body, rotors 1..4, at time ``t`` [s]."""

    t: float
    speeds: np.ndarray


@dataclass(frozen=True)
class FaultStatus:
    """Detector output at time ``t`` [s].

    failed_rotors : tuple of 1-based rotor numbers, empty for "no fault"
    confidence : in [0, 1]
    detected_at : time of the (latched) decision [s], or None
    """

    t: float
    failed_rotors: tuple
    confidence: float
    detected_at: float = None

    @property
    def fault(self):
        """Return True once a failure has been declared."""
        return bool(self.failed_rotors)
