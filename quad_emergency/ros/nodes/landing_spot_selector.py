"""``landing_spot_selector``: plan requests, trim and battery in; the landing spot out.

Builds the map's clearance and GVD once at start-up (published latched on /emergency/gvd and
/map/obstacles); each request is answered off the executor (a slow input).
"""

from ...core.components import LandingSpotComponent
from ...core.landing import LandingSiteMap, landing_config_from_mapping
from ...core.topics import SELECTOR
from ..node import run_component_node
from ..params import declare_from_yaml
from . import config_path, map_from_params


def make(node):
    """Build the selector component from the node's parameters (config/landing.yaml)."""
    _, obstacle_map = map_from_params(node)
    config = landing_config_from_mapping(declare_from_yaml(node, config_path('landing.yaml')),
                                         where=f'{node.get_name()} parameters')
    return LandingSpotComponent(LandingSiteMap.from_map(obstacle_map, config.resolution),
                                config)


def main(args=None):
    """Run the landing_spot_selector node."""
    run_component_node(make, SELECTOR, args)


if __name__ == '__main__':
    main()
