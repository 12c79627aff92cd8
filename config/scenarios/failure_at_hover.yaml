# Ordinary 4-rotor hover at (0, 0, 50) m; rotor 4 stops at t = 2 s (spinning down with the
# motor lag) and the oracle tells the controller 20 ms later. Goal (issue 3): altitude loss
# <= 0.5 m, peak tilt of n <= 30 deg, then position held within 1 m.
description: rotor 4 fails at t = 2 s in hover at (0, 0, 50)
duration: 20.0                     # s
start: [0.0, 0.0, 50.0]            # m
initial_trim: hover
failed_rotor: 4
failure_time: 2.0                  # s
failure_decay: lag
detection: oracle
detection_delay: 0.02              # s
noise: false
