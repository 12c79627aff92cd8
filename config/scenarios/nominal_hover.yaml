# Nominal 4-rotor hover at (0, 0, 10) m for 60 s with sensor noise (config/sim.yaml figures);
# issue 3 asks for the position to stay within 0.1 m.
description: nominal hover, 60 s, noisy sensors
duration: 60.0                     # s
start: [0.0, 0.0, 10.0]            # m
initial_trim: hover
noise: true
seed: 1
