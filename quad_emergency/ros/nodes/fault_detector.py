"""``fault_detector``: IMU, ESC telemetry and rotor commands in, the latched fault status out."""

from ...core.components import DetectorComponent
from ...core.detection import RotorFailureDetector, detection_config_from_mapping
from ...core.topics import DETECTOR
from ..node import run_component_node
from ..params import declare_from_yaml
from . import config_path, vehicle_from_params


def make(node):
    """Build the detector component from the node's parameters (config/detection.yaml)."""
    vehicle = vehicle_from_params(node)
    config = detection_config_from_mapping(declare_from_yaml(node, config_path('detection.yaml')),
                                           where=f'{node.get_name()} parameters')
    return DetectorComponent(RotorFailureDetector(vehicle, config))


def main(args=None):
    """Run the fault_detector node."""
    run_component_node(make, DETECTOR, args)


if __name__ == '__main__':
    main()
