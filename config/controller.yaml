# Flight controller (quad_emergency.core.control), SI units. Loaded by
# quad_emergency.core.control.load_controller_config; docs/control.md explains every choice.
rate_hz: 500.0                     # Hz, inner-loop rate of both laws (>= 500)
rotor_speed_gain: 0.3              # -, weight of the ESC telemetry fused at each law call (the
                                   # newest sample one period old; 0: the motor model alone)
gyro_range: 34.90658503988659     # rad/s, where the vehicle's gyro clips (+-2000 deg/s); beyond
                                   # it the yaw rate comes from the model (0: trust the gyro)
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
  preset: lag_aware                # LQR weights in use (a key of presets) while spinning up
  hover_preset: robust_hold        # LQR weights at the hold (|r| >= hover_blend_end |r_bar|),
                                   # blended geometrically from |r| = fade_end (docs/control.md)
  hover_blend_end: 0.9             # -, fraction of |r_bar|
  rho: 0.0                         # -, eq. (add_constraints): opposite rotor off in the trim
  damping: 0.65                    # -, xi of eq. (acc_des) (paper sec. V)
  natural_frequency: 0.8           # rad/s, omega_n of eq. (acc_des) (paper sec. V)
  vertical_damping: 0.0            # -, xi of eq. (acc_des) on z (0: damping, the paper's)
  vertical_natural_frequency: 0.0  # rad/s, omega_n on z (0: natural_frequency, the paper's);
                                   # 2 rad/s halves the robustness table's losses but lands
                                   # fewer campaign missions (docs/control.md "Robustness")
  max_horizontal_acceleration: 3.0 # m/s^2, |a_xy,des| once spun up
  max_correction_speed: 2.5        # m/s, the way back to a setpoint far away is flown at most
                                   # this fast (0: eq. (acc_des) unlimited); the path's own
                                   # velocity feed-forward is not limited
  spin_up_horizontal_acceleration: 0.0  # m/s^2, |a_xy,des| while |r| < fade_start (coast)
  max_vertical_acceleration: 4.0   # m/s^2
  altitude_integral_gain: 0.2      # 1/s^3, integral of the altitude error (0: paper's PD)
  altitude_integral_limit: 1.0     # m/s^2, the most it adds to eq. (acc_des)
  position_integral_gain: 0.0      # 1/s^3, the same on x and y (off: nothing needs it yet)
  position_integral_limit: 1.0     # m/s^2
  integral_band: 1.0               # m, an integral runs only while |error| on its axis <= this
  odometry_latency: 0.0            # s, the odometry's age the law predicts over (set it to the
                                   # estimator's latency; 0: use the sample as it is)
  max_tilt: 0.6                    # rad, thrust is not raised for tilts beyond this
  second_input: true               # opposite rotor as a positive-only input during spin-up
  second_input_weight: 1.0         # 1/N^2, R of u2 while |r| <= fade_start
  split_on_realised_thrust: true   # the pair's sum answers the opposite rotor's thrust as its
                                   # motor realised it (ESC-fused estimate), not its command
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
    robust_hold:                   # at the hold: the best worst-case decay over the band
      q: [0.1, 0.01, 20000.0, 20000.0] # (inertia +-10 %, thrust +-5 %, lag 10-40 ms, delay 0-8
      r: [1.0, 1.0]                #  ms; docs/control.md "Robustness")
      thrust_lag: true
      q_lag: [0.0, 0.0]
      design_lag: 0.03             # s, T_m of the design model: slower than the file's 20 ms
