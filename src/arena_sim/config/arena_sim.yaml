# Parameters of the arena simulator node (ROS 2 params file; pass with --ros-args --params-file);
# every one, its range and description: arena_sim/spec.py (the defaults below are its defaults).
arena_sim:
  ros__parameters:
    robots: 10              # namespaces robot_0 .. robot_9
    arena_size: 3.0         # side of the square arena [m] (paper: 3 m x 3 m)
    seed: 0                 # one seed gives one run (lockstep)
    slip_noise: 0.1         # relative uniform wheel slip per control step (paper: 10 %)
    ir_noise: 0.05          # uniform IR noise amplitude at max range (paper: +-0.05)
    control_dt: 0.064       # control step [s] (paper: 64 ms)
    substeps: 4             # physics substeps per control step
    compiled: false         # step with the compiled kernels (numba), loaded once stepping began
    ir_model: linear        # 'linear' (paper's simulation) | 'khepera3' (calibrated table)
    bumper_radius: 0.06     # contact radius [m] (0.065: a 5 mm foam bumper ring)
    mode: lockstep          # 'lockstep' (step when every live robot answered) | 'realtime'
    realtime_factor: 1.0    # realtime mode: sim s per wall s
    step_timeout: 1.0       # wall s a lockstep step waits for a silent robot
    cmd_timeout: 1.0        # realtime: wall s without cmd_vel before a robot is driven as stopped
    startup_timeout: 60.0   # wall s to wait for all robots before starting anyway
    clock_every: 1          # publish /clock every N steps
    poses_every: 1          # publish /arena_sim/true_poses every N steps
    max_steps: 0            # 0 = unlimited; stop after this many steps (tests, bench)
    log_every: 1000         # debug log line (sim time, real-time factor) every N steps
