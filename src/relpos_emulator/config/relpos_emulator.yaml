# Parameters of the relative-positioning emulator node (ROS 2 params file); every one, its range
# and description: relpos_emulator/spec.py (the defaults below are its defaults).
relpos_emulator:
  ros__parameters:
    robots: 10              # publishes robot_0/relative_positions .. robot_9/relative_positions
    seed: 0                 # generator of the measurement noise
    relpos_max_range: 5.0   # detection limit [m] (covers the 3 m arena's 4.24 m diagonal)
    relpos_range_noise: 0.0 # std dev of the range error, fraction of the range (0: the
                            # simulated conditions' exact ranges; the real board: 0.1)
    relpos_bearing_noise_deg: 0.0  # std dev of the bearing error [deg] (the real board: 3)
    occlusion: false        # third robots block the line of sight (off: the simulated
                            # conditions; on: the real board, infrared)
    relpos_rate: 15.0       # measurement rounds per second of SIM time (paper: ~15 Hz)
    body_radius: 0.06       # robot body radius used for occlusion [m]
