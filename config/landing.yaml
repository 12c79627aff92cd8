# Landing-spot search (quad_emergency.core.landing, docs/landing.md). SI units.
# Cost of a GVD cell, eq. (path_cost): J = a / r + b d (r clearance, d 3-D distance).
a: 50000.0               # m, clearance weight (paper sec. V)
b: 1.0                   # -, distance weight (paper sec. V)
resolution: 1.0          # m, ground grid spacing (paper: 1 m)
min_clearance: 0.0       # m, smallest admissible clearance r (0: no limit)
# Energy horizon: fly level at cruise_speed, then descend at descent_speed, both at the
# relaxed-hover power of the trim; flight time = (1 - energy_reserve) E / power, E the energy
# left in the battery (/quad/battery; the simulator starts with battery_energy of sim.yaml).
energy_reserve: 0.2      # -, fraction of the battery's energy kept in reserve
cruise_speed: 5.0        # m/s
descent_speed: 3.0       # m/s
