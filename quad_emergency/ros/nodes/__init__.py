"""The node executables: one module per node, each a thin ``main`` over a core component.

=======================  ==============================================  ====================
executable               component (core)                                parameters from
=======================  ==============================================  ====================
simulator                components.SimulatorComponent (own loop)        config/sim.yaml
fault_detector           components.DetectorComponent                    config/detection.yaml
trim_controller          components.ControllerComponent                  config/controller.yaml
landing_spot_selector    components.LandingSpotComponent                 config/landing.yaml
rrt_planner              components.PlannerComponent                     config/mission.yaml
emergency_guidance       mission.GuidanceComponent                       config/mission.yaml,
                                                                         config/landing.yaml
=======================  ==============================================  ====================

Every node also takes ``vehicle_file`` or ``map_file`` (empty: the shipped file) and the
frame ids ``map_frame`` / ``base_frame``; docs/ros.md lists every parameter.
"""

import signal
import sys

# Ctrl-C (or the launcher's SIGINT) while a node is still importing numpy/scipy ends it quietly
# with the shell's 130 instead of a KeyboardInterrupt traceback; rclpy.init installs its own
# handler for the node's life.
signal.signal(signal.SIGINT, lambda *_: sys.exit(130))

from ...core.vehicle import _find_data_file  # noqa: E402 - after the handler
from ..params import declare_checked  # noqa: E402


def config_path(name):
    """Return the shipped config/<name> (source tree or share/quad_emergency/)."""
    return _find_data_file('config', name)


def vehicle_from_params(node):
    """Declare ``vehicle_file`` and return the loaded, validated Vehicle."""
    from ...core.vehicle import load_vehicle
    path = declare_checked(node, 'vehicle_file', '', description='vehicle file (empty: the '
                           'shipped config/vehicle.yaml)')
    return load_vehicle(path or None)


def map_from_params(node):
    """Declare ``map_file`` and return (path, the loaded ObstacleMap)."""
    from ...core.maps import load_map
    path = declare_checked(node, 'map_file', '', description='obstacle map (empty: the '
                           'shipped maps/paper_city.yaml)')
    path = path or _find_data_file('maps', 'paper_city.yaml')
    return path, load_map(path)
