# Parameters of every robot node (ROS 2 params file; /**/ matches each robot_<i> namespace);
# pass with --ros-args --params-file. The launch file loads it first and sets the run's own
# (team, PSO, seed, task, ...) over it. Every parameter, its range and description:
# dpso_robot/spec.py (the defaults below are its defaults).
/**/dpso_robot:
  ros__parameters:
    control_dt: 0.064       # expected interval of the IR readings [s] (paper: 64 ms)
    max_speed: 0.25         # wheel speed cap [m/s] (Khepera III)
    axle_length: 0.09       # wheel separation [m] (Khepera III)
    status_every: 16        # publish learning_status every N readings
    relpos_rate: 15.0       # relative-positioning rounds per s of sim time [Hz]
