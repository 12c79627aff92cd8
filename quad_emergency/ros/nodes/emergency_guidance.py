"""``emergency_guidance``: the phase machine; odometry, fault and answers in, setpoints out.

``hold_position`` [m; world ENU] is where to hover before a failure (empty: where the first
odometry says the vehicle is).
"""

from ...core.landing import landing_config_from_mapping
from ...core.mission import GuidanceComponent, mission_config_from_mapping
from ...core.topics import GUIDANCE
from ..node import run_component_node
from ..params import ParameterError, declare_checked, declare_from_yaml
from . import config_path, map_from_params


def make(node):
    """Build the guidance component (config/mission.yaml, config/landing.yaml as landing.*)."""
    _, obstacle_map = map_from_params(node)
    where = f'{node.get_name()} parameters'
    cfg = mission_config_from_mapping(declare_from_yaml(node, config_path('mission.yaml')),
                                      where=where)
    landing = landing_config_from_mapping(
        declare_from_yaml(node, config_path('landing.yaml'), prefix='landing'),
        where=f'{where}: landing')
    hold = declare_checked(node, 'hold_position', [0.0, 0.0, 0.0], unit='m',
                           description='hover position before a failure, world ENU; '
                                       '[0, 0, 0]: where the first odometry is')
    if len(hold) != 3:
        raise ParameterError(f"parameter 'hold_position': expected 3 numbers [m], got {hold!r}")
    return GuidanceComponent(None if not any(hold) else hold, obstacle_map, cfg, landing)


def main(args=None):
    """Run the emergency_guidance node."""
    run_component_node(make, GUIDANCE, args)


if __name__ == '__main__':
    main()
