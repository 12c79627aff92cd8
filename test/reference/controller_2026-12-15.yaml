# The controller of the stored reference trajectories (2026-12-15): the shipped file of then, with
# the later additions off (open-loop rotor-speed estimate, a gyro trusted at any rate, no
# integrals). test/reference/trajectories.py flies it; do not change it.
rate_hz: 500.0                     # Hz, inner-loop rate of both laws (>= 500)
precompute_failures: [1, 2, 3, 4]  # failed rotors whose gain schedules are built at start-up

nominal:                           # intact vehicle: position PID -> attitude -> rates
  position_gain: [4.0, 4.0, 6.0]   # 1/s^2, per world axis (x, y, z)
  velocity_gain: [3.2, 3.2, 4.5]   # 1/s
  integral_gain: [1.0, 1.0, 2.0]   # 1/s^3
  integral_limit: 2.0              # m/s^2, acceleration the integrators may hold
  max_tilt: 0.6                    # rad, commanded thrust-axis tilt
  max_vertical_acceleration: 5.0   # m/s^2
  attitude_gain: [9.0, 9.0, 3.0]   # 1/s, roll, pitch, yaw (quaternion error)
  rate_gain: [28.0, 28.0, 10.0]    # 1/s, body p, q, r
  max_rate: [8.0, 8.0, 3.0]        # rad/s, commanded body rates
  min_thrust: 0.05                 # N per rotor

fault_tolerant:                    # after a failure: reduced-attitude LQR (paper sec. III-B)
  preset: lag_aware                # LQR weights in use (a key of presets)
  rho: 0.0                         # -, eq. (add_constraints): opposite rotor off in the trim
  damping: 0.65                    # -, xi of eq. (acc_des) (paper sec. V)
  natural_frequency: 0.8           # rad/s, omega_n of eq. (acc_des) (paper sec. V)
  max_horizontal_acceleration: 3.0 # m/s^2, |a_xy,des| once spun up
  spin_up_horizontal_acceleration: 0.0  # m/s^2, |a_xy,des| while |r| < fade_start (coast)
  max_vertical_acceleration: 4.0   # m/s^2
  altitude_integral_gain: 0.0      # 1/s^3, integral of the altitude error (0: paper's PD)
  vertical_damping: 0.0            # added 2026-12-22 (the law of then: the paper's xi, omega_n
  vertical_natural_frequency: 0.0  # on z too, and no limit on the way back)
  max_correction_speed: 0.0
  altitude_integral_limit: 1.0     # m/s^2
  max_tilt: 0.6                    # rad, thrust is not raised for tilts beyond this
  second_input: true               # opposite rotor as a positive-only input during spin-up
  second_input_weight: 1.0         # 1/N^2, R of u2 while |r| <= fade_start
  split_on_realised_thrust: false  # added 2026-12-22 (on by default since): the law of then
  fade_start: 20.0                 # rad/s, |r| where u2 begins to fade out
  fade_end: 50.0                   # rad/s, |r| where u2 is gone
  schedule_points: 56              # trims + LQR gains over r
  schedule_span: [-0.1, 1.2]       # -, r range of the schedule as fractions of r_bar
  min_thrust: 0.05                 # N per running rotor
  presets:
    paper:                         # paper sec. V: Q = diag(10, 1, 20, 20), R = diag(5, 1)
      q: [10.0, 1.0, 20.0, 20.0]   # p, q [s^2], n_x, n_y [-] (role frame: failed rotor on -y)
      r: [5.0, 1.0]                # u1, u2 [1/N^2]
      thrust_lag: false            # motors assumed instantaneous
    lag_aware:                     # the shipped design: thrust lag as states, stiff n weights
      q: [10.0, 1.0, 20000.0, 20000.0]  # stiff n weights (conventions.md: 1e4..5e4)
      r: [5.0, 1.0]
      thrust_lag: true             # realised u1, u2 (motor lag T_m) are design-model states
      q_lag: [0.0, 0.0]            # 1/N^2
rotor_speed_gain: 0.0
gyro_range: 0.0
