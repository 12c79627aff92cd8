# Test component of test_ros_node.py (test/ros_fixtures/doubler.py). SI units.
gain: 2.0                # -, factor from a rotor command to the published rotor speeds
plan_time: 0.3           # s, work time of one (slow) plan request
tick_period: 0.05        # s, period of the heartbeat on /emergency/state
