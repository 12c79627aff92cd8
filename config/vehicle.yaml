# The seed paper's example quadcopter (Mueller & D'Andrea, ICRA 2014 airframe). SI units.
# Body frame FLU; "+" configuration: rotor i at azimuth (i-1)*90 deg, i.e. R1 front (+x),
# R2 left (+y), R3 back (-x), R4 right (-y). See docs/model.md for every sign.
mass: 0.5                          # kg
gravity: 9.81                      # m/s^2, magnitude; world ENU gravity is (0, 0, -g)
arm_length: 0.17                   # m, centre of mass to rotor hub (l)
inertia: [3.2e-3, 3.2e-3, 5.5e-3]  # kg m^2, body principal moments Ixx, Iyy, Izz (FLU)
rotor_inertia_zz: 1.5e-5           # kg m^2, rotor + propeller about its spin axis (disc: xx = yy = zz/2)
yaw_drag: 2.75e-3                  # N m s, beta: tau_d,z = -beta r (paper sec. III-A)
reaction_torque_coefficient: 1.69e-2   # m, k_tau: reaction moment = k_tau * thrust
blade_chord: 0.03                  # m, c (two-blade propellers)
lift_coefficient: 1.022            # C_L
blade_radius: 0.08                 # m, R_b
air_density: 1.225                 # kg/m^3, rho_a
rotor_spin: [-1, 1, -1, 1]         # sign of each rotor's speed about body z (R1, R3 negative)
rotor_tilt: [0.4, -0.4, 0.4, -0.4] # rad, alpha_i about each motor's radial (x) axis
max_rotor_speed: 800.0             # rad/s, |omega| limit of every motor
motor_time_constant: 0.02          # s, first-order motor lag
max_rotor_acceleration: 40000.0    # rad/s^2, motor slew-rate limit
translational_drag: [0.1, 0.1, 0.1]      # N s/m, K_D (body axes): f_d = -K_D v_air
rotational_drag: [0.0, 0.0, 2.75e-3]     # N m s, K_d (body axes); K_d,z is beta (yaw_drag)
center_of_mass: [0.0, 0.0, 0.0]    # m, body FLU, from the hub centre (where the arms meet); z = 0
sensor_position: [0.0, 0.0, 0.0]   # m, body FLU, IMU and odometry reference point, from the hub centre
