"""``trim_controller``: odometry, setpoint and fault in; rotor commands and the trim out.

Builds the gain schedules of ``precompute_failures`` at start-up (config/controller.yaml), so a
declaration only switches laws.
"""

from ...core.components import ControllerComponent
from ...core.control import FlightController
from ...core.control.config import controller_config_from_mapping
from ...core.topics import CONTROLLER
from ..node import run_component_node
from ..params import declare_from_yaml
from . import config_path, vehicle_from_params


def make(node):
    """Build the controller component from the node's parameters (config/controller.yaml)."""
    vehicle = vehicle_from_params(node)
    config = controller_config_from_mapping(
        declare_from_yaml(node, config_path('controller.yaml')),
        where=f'{node.get_name()} parameters')
    return ControllerComponent(FlightController(vehicle, config), vehicle)


def main(args=None):
    """Run the trim_controller node."""
    run_component_node(make, CONTROLLER, args)


if __name__ == '__main__':
    main()
