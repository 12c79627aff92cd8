"""Flight control: nominal cascade, fault-tolerant reduced-attitude LQR, and the supervisor.

ROS-free (numpy, scipy, python-control; the laws themselves are numba kernels in core.kernels).
See docs/control.md for the design and its numbers.
"""

from .allocation import MotorEstimate, speeds_for_thrusts, wrench_matrix
from .config import (ControllerConfig, ControllerConfigError, FaultTolerantConfig,
                     LAG_AWARE_PRESET, LqrPreset, NominalConfig, PAPER_PRESET,
                     controller_config_from_mapping, load_controller_config)
from .fault_tolerant import FaultTolerantController, GainSchedule, fade_weight
from .linearize import (ControlDesignError, FailureRoles, QuasiTrim, ReducedAttitudeModel,
                        failure_roles, linearize, quasi_trim, relaxed_hover_trim,
                        split_thrust)
from .lqr import LqrDesign, closed_loop_poles, design, riccati_residual, sampled_poles
from .nominal import NominalController
from .supervisor import FAULT_TOLERANT, NOMINAL, FlightController

__all__ = [
    'ControlDesignError', 'ControllerConfig', 'ControllerConfigError', 'FAULT_TOLERANT',
    'FailureRoles', 'FaultTolerantConfig', 'FaultTolerantController', 'FlightController',
    'GainSchedule', 'LAG_AWARE_PRESET', 'LqrDesign', 'LqrPreset', 'MotorEstimate', 'NOMINAL',
    'NominalConfig', 'NominalController', 'PAPER_PRESET', 'QuasiTrim', 'ReducedAttitudeModel',
    'closed_loop_poles', 'controller_config_from_mapping', 'design', 'fade_weight',
    'failure_roles', 'linearize', 'load_controller_config', 'quasi_trim', 'relaxed_hover_trim',
    'riccati_residual', 'sampled_poles', 'speeds_for_thrusts', 'split_thrust',
    'wrench_matrix',
]
