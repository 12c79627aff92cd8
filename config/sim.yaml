# Simulator (quad_emergency.core.sim, docs/simulator.md). SI units. Every key is optional here
# (a missing key keeps the SimConfig default); an unknown key or a bad value is an error.
dt: 0.001                          # s, fixed RK4 step (1 kHz)
imu_rate: 1000.0                   # Hz, IMU samples (gyro + accelerometer)
odometry_rate: 1000.0              # Hz, odometry samples (state estimate = truth + noise)
esc_rate: 1000.0                   # Hz, ESC telemetry (measured rotor speeds)
noise: true                        # false: perfect sensors (no white noise, no biases)
gyro_noise: 0.11                   # rad/s, std per sample (conventions.md: ~0.11 at 1 kHz)
gyro_bias: [0.01, -0.01, 0.005]    # rad/s, constant, body FLU
accel_noise: 0.5                   # m/s^2, std per sample (vibration-dominated)
accel_bias: [0.1, -0.1, 0.05]      # m/s^2, constant, body FLU
position_noise: 0.01               # m, odometry std per axis and sample
velocity_noise: 0.02               # m/s, odometry std per axis and sample
attitude_noise: 0.005              # rad, odometry: small body rotation, std per axis
rate_noise: 0.02                   # rad/s, odometry body rates (a filtered gyro)
esc_noise: 2.0                     # rad/s, measured rotor speed std per sample
gyro_range: 34.90658503988659     # rad/s, +-2000 deg/s per axis: the gyro and the odometry's
                                   # rates clip here (0: an ideal gyro that never saturates)
odometry_latency: 0.0              # s, measurement -> delivery of an odometry sample (stamped
                                   # with its measurement time; the compiled loop needs 0)
wind: [0.0, 0.0, 0.0]              # m/s, constant wind, world ENU
turbulence_std: [0.0, 0.0, 0.0]    # m/s, stationary std of the Gauss-Markov gusts per axis
turbulence_time_constant: [2.0, 2.0, 1.0]  # s, first-order filter time constant per axis
gust_amplitude: [0.0, 0.0, 0.0]    # m/s, peak of a discrete 1-cosine gust, world ENU
gust_start: 0.0                    # s
gust_duration: 2.0                 # s
failure_decay: lag                 # lag: a failed rotor spins down with the motor lag; instant
motor_stop_speed: 5.0              # rad/s, a motor commanded to 0 stops (ESC cut-off) below this
ground_height: 0.0                 # m, world z of the ground plane
battery_energy: 20000.0            # J, energy in the battery at the start (about 5.6 Wh)
battery_voltage: 11.1              # V, terminal voltage (3S LiPo), converts J to Ah
rotor_thrust_scale: [1.0, 1.0, 1.0, 1.0]  # -, thrust and moment factor of each rotor (spread)
seed: 0                            # seed of every random stream (noise, turbulence)
