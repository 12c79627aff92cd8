"""Small real components run as ROS 2 nodes by the node tests."""
