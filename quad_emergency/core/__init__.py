"""ROS-free algorithms: vehicle model, trim, control, simulation, detection, maps, planning.

Nothing in this package imports rclpy. Units are SI; the world frame is ENU (z up), the body
frame FLU; quaternions are stored scalar-first (w, x, y, z).
"""
