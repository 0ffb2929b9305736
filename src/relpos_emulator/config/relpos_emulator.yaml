# Parameters of the relative-positioning emulator node (ROS 2 params file).
relpos_emulator:
  ros__parameters:
    robots: 10              # publishes robot_0/relative_positions .. robot_9/relative_positions
    seed: 0                 # generator of the measurement noise
    max_range: 5.0          # detection limit [m] (covers the 3 m arena's 4.24 m diagonal)
    range_noise: 0.10       # std dev of the range error, fraction of the range (paper: ~10 %)
    bearing_noise_deg: 3.0  # std dev of the bearing error [deg]
    occlusion: true         # third robots block the line of sight (infrared)
    rate: 15.0              # measurement rounds per second of SIM time (paper: ~15 Hz)
    body_radius: 0.06       # robot body radius used for occlusion [m]
