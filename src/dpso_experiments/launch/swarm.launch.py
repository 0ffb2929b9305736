"""The distributed learning system on a real ROS 2 Jazzy install:
    ros2 launch dpso_experiments swarm.launch.py robots:=10 neighborhood:=model_b radius:=1.2
Starts arena_sim, relpos_emulator and one dpso_robot process per robot (namespace robot_<i>).
For real Khepera III robots, start only the robot nodes (sim:=false) beside the drivers.
Signed swarm messages: key_dir:=DIR names the keys made by `ros2 run dpso_robot keygen --robots
N --out DIR --nonce` (on a real robot: a directory holding only that robot's key and the
keyring); run_nonce:=HEX overrides the keyring's nonce (docs/SECURITY.md). Without key_dir the
robots sign nothing and accept no particle best.
record:=true records the run's topics to an MCAP bag (bag:=DIR; default rosbag2_<date>-<time>);
with the simulator, lockstep then starts once the recorder has matched every stream.
Every argument, its default, range and description: dpso_experiments.spec.LAUNCH (the
parameters' own Params), shown by `ros2 launch dpso_experiments swarm.launch.py --show-args`."""
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from arena_sim.spec import SPEC as SIM
from dpso_experiments.spec import LAUNCH, launch_text
from dpso_robot.spec import SPEC as ROBOT
from relpos_emulator.spec import SPEC as RELPOS

ARGS = {p.name: launch_text(p.default) for p in LAUNCH}


def _values(context):
    """Every argument parsed and checked against its Param (a ConfigError names the bad one)."""
    return {k: LAUNCH[k].parse(LaunchConfiguration(k).perform(context)) for k in ARGS}


def _robots(context):
    c = _values(context)
    nodes = []
    for r in range(c['robots']):
        nodes.append(Node(
            package='dpso_robot', executable='robot', namespace=f'robot_{r}', output='screen',
            parameters=[dict({k: v for k, v in c.items() if k in ROBOT}, robot_id=r,
                             use_sim_time=c['sim'])]))
    if c['record']:   # started before the robots: it hears their first words
        nodes.insert(0, Node(package='dpso_experiments', executable='recorder', output='screen',
                             parameters=[{'robots': c['robots'], 'bag': c['bag']}]))
    return nodes


def _drivers(context):
    c = _values(context)
    if not c['sim']:
        return []
    return [
        Node(package='arena_sim', executable='arena_sim', output='screen',
             parameters=[dict({k: v for k, v in c.items() if k in SIM},
                              wait_for_recorder=c['record'])]),
        Node(package='relpos_emulator', executable='relpos_emulator', output='screen',
             parameters=[dict({k: v for k, v in c.items() if k in RELPOS}, use_sim_time=True)]),
    ]


def generate_launch_description():
    return LaunchDescription(
        [DeclareLaunchArgument(p.name, default_value=ARGS[p.name], description=p.describe())
         for p in LAUNCH] + [OpaqueFunction(function=_drivers), OpaqueFunction(function=_robots)])
