# Paper Fig. 5: position step d0 = (0, 0, 10) -> d_des = (-5, 2, 16) m with rotor 4 failed
# from the start; the vehicle starts in the relaxed hover of the trim (yaw rate, rotor speeds,
# spin axis vertical), as the paper starts "close to its equilibrium".
description: paper Fig. 5 step with rotor 4 failed
duration: 20.0                     # s
start: [0.0, 0.0, 10.0]            # m
initial_trim: relaxed_hover        # solve_relaxed_hover(rotor 4, rho = 0)
goal: [-5.0, 2.0, 16.0]            # m
goal_time: 0.0                     # s
failed_rotor: 4
failure_time: 0.0                  # s, failed from the start
detection: oracle
detection_delay: 0.0               # s, the controller knows from the start
noise: false
