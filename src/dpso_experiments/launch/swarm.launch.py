"""A distributed learning run on a ROS 2 Jazzy install, the same as scripts/run's:
    ros2 launch dpso_experiments swarm.launch.py robots:=10 neighborhood:=model_b radius:=1.2
Starts arena_sim, relpos_emulator (Models A and B) and one dpso_robot process per robot
(namespace robot_<i>), and a results node that shows progress and writes OUT (out:=DIR,
default results/run): summary.json, evaluations.csv, the plots; then the end protocol's tests
alone and with the team; then every node stops and the launch ends. For real Khepera III
robots start only the robot nodes (sim:=false) beside the drivers. Every argument, its
default, range and description: `--show-args` (dpso_experiments.spec.LAUNCH). The logic is
dpso_experiments/launch_run.py."""
from dpso_experiments.launch_run import generate_launch_description  # noqa: F401
