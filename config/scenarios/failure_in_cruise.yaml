# Cruise at 5 m/s along +x at 50 m; rotor 4 stops at t = 4 s. The setpoint moves with the
# cruise velocity (with velocity feed-forward) until the failure is declared, then stops there.
description: rotor 4 fails at t = 4 s in 5 m/s cruise
duration: 25.0                     # s
start: [0.0, 0.0, 50.0]            # m
start_velocity: [5.0, 0.0, 0.0]    # m/s
cruise_velocity: [5.0, 0.0, 0.0]   # m/s, setpoint velocity before the declaration
initial_trim: hover
failed_rotor: 4
failure_time: 4.0                  # s
failure_decay: lag
detection: oracle
detection_delay: 0.02              # s
noise: false
