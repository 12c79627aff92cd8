# Rotor-failure detector (quad_emergency.core.detection; docs/detection.md derives every
# threshold from these figures). SI units. Every key is optional (a missing key keeps the
# DetectionConfig default); an unknown key or a bad value is an error naming the key.

# Sensors (must describe the real IMU / ESCs; config/sim.yaml uses the same figures)
imu_rate: 1000.0                   # Hz, nominal IMU rate the test windows are built for
gyro_noise: 0.11                   # rad/s, white gyro noise, std per sample
accel_noise: 0.5                   # m/s^2, white accelerometer noise, std per sample
esc_noise: 2.0                     # rad/s, measured rotor speed noise, std per sample

# Error budget of one decision
false_alarm_rate: 1.0e-3           # 1/h, design false-alarm rate of the IMU-only test
isolation_error: 1.0e-6            # -, posterior probability left to a different rotor set
confirm_false_alarm: 1.0e-6        # -, per-sample false alarm of the IMU test once ESC flags
confirm_isolation_error: 1.0e-3    # -, as isolation_error, once ESC names the same rotor(s)
fit_probability: 1.0e-6            # -, chi^2 tail of the residual the signature leaves over
fit_allowance: 0.3                 # -, share of the statistic a real fault may leave over

# Windows (rounded to whole IMU samples)
reference_window: 0.064            # s, baseline (offset + trend) before the newest window
change_windows: [0.002, 0.003, 0.004, 0.006, 0.008, 0.011, 0.016, 0.022, 0.032]  # s
level_windows: [0.02, 0.04]        # s, absolute-residual test (catches a fault in a dropout)
warmup: 0.1                        # s, after the first command or a gap, before testing
max_gap: 2.5                       # IMU periods; a longer interval is a dropout (re-arm)

# Model error the residual may show without a fault (std, on top of the sensor noise)
angular_model_error: [2.0, 2.0, 4.0]       # rad/s^2, change of p, q, r acceleration
momentum_model_error: 0.03                 # rad/s, rate step (motor-speed error x J: ~12 rad/s)
linear_model_error: [0.2, 0.2, 0.2]        # m/s^2, change of the specific force x, y, z
level_angular_model_error: [5.0, 5.0, 8.0]  # rad/s^2, absolute angular residual
level_linear_model_error: [1.5, 1.5, 1.5]  # m/s^2, absolute specific-force residual (drag)

# Hypotheses
min_loss_fraction: 0.5             # -, estimated thrust fraction lost to accept "rotor lost"
max_loss_fraction: 2.0             # -, above this the residual is not a rotor loss
detect_pairs: true                 # also test two opposing rotors lost (1+3, 2+4)
pair_prior: 1.0e-3                 # -, odds of a pair against its single rotor (confidence)
decay_modes: [instant, lag]        # spin-down shapes tested (lag: motor time constant)

# ESC telemetry (a second channel; never declares alone)
esc_relative_tolerance: 0.1        # -, speed deficit accepted as model error (fraction)
esc_lag_uncertainty: 0.02          # s, how far the motor lag may be from the vehicle file's
                                   # (10-40 ms for 20): the check takes the slowest of the model
                                   # and the same commands through a faster and a slower motor
esc_delay_uncertainty: 0.005       # s, and a command may act (or the telemetry report) this
                                   # much late: the check also allows the last 5 ms' predictions
esc_samples: 2                     # consecutive deficient samples that flag a rotor
esc_timeout: 0.1                   # s, flag without IMU confirmation -> telemetry warning

# IMU health (FaultStatus.imu_fault; no rotor is declared from an untrusted stream)
stuck_samples: 4                   # samples; this many bit-identical gyro (or accel) vectors in a
                                   # row with advancing stamps = stuck (noise makes a repeat
                                   # ~impossible: docs/detection.md); 0 switches the check off
noise_evidence: 32                 # samples; changing in a row before the stuck check arms (a
                                   # noise-free simulated stream repeats at rest)
gyro_range: 139.6                  # rad/s, a gyro axis at or beyond this is implausible (8000 deg/s)
gyro_clip: 34.90658503988659       # rad/s, the gyro's full scale (2000 deg/s): a sample at 98 % of it
                                   # or beyond is clipped, skipped and not held against the IMU
                                   # (the relaxed hover spins at 95 rad/s); 0: never clips
specific_force_margin: 15.0        # m/s^2, |accel| beyond full thrust / mass + this (or a_z below
                                   # minus this) is no thrust the rotors can make
implausible_samples: 2             # samples in a row that are implausible -> 'implausible'

# Loss inside an IMU dropout: the absolute residual after the gap against the one before it
gap_angular_model_error: [3.0, 3.0, 5.0]   # rad/s^2, change of the angular level across a gap
gap_linear_model_error: [0.4, 0.4, 0.4]    # m/s^2, change of the specific-force level (drag)
gap_test_span: 0.25                # s, from the last sample before the gap to the newest compared

# Operating envelope (docs/detection.md): no declaration outside it
airspeed_limit: 30.0               # m/s, airspeed estimated from the lateral drag residual

# After the first decision (the monitor of a further loss; docs/detection.md): with ESC
# telemetry only a rotor the ESC flags may be declared; without it the IMU alone may, but only
# while the body-frame airspeed turns slowly (the unmodelled freestream terms of eqs. (prop_f),
# (prop_tau) turn with the spinning body, and the baseline cannot follow them)
monitor_turn_limit: 50.0           # m/s^2, de-rotated drag airspeed x |yaw rate| above which
                                   # the IMU-only monitor stays silent (0.53 m/s at 95 rad/s)
airspeed_filter_time: 0.25         # s, first-order filter of that de-rotated drag residual
