"""quad_emergency: emergency landing of a quadcopter after a rotor failure.

``quad_emergency.core`` holds every algorithm and imports numpy/scipy/control/ompl only;
``quad_emergency.ros`` adapts it to ROS 2 (one node per component).
"""

__version__ = '0.1.0'
