"""The launch file for real ROS 2 installs: valid Python everywhere; where the launch packages
exist (a real Jazzy install) it also builds its description with one node per robot."""
import importlib.util
import os
import py_compile

import pytest

LAUNCH = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))),
                      'src', 'dpso_experiments', 'launch', 'swarm.launch.py')


def test_launch_file_compiles():
    py_compile.compile(LAUNCH, doraise=True)


@pytest.mark.skipif(importlib.util.find_spec('launch_ros') is None,
                    reason='launch/launch_ros are not on PyPI; present on a real Jazzy install')
def test_launch_description_starts_sim_emulator_and_every_robot():
    from launch import LaunchContext
    spec = importlib.util.spec_from_file_location('swarm_launch', LAUNCH)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    ld = mod.generate_launch_description()
    ctx = LaunchContext()
    ctx.launch_configurations.update({k: v for k, v in mod.ARGS.items()})
    ctx.launch_configurations['robots'] = '4'
    robots = mod._robots(ctx)
    assert len(robots) == 4
    assert len(ld.entities) > 4
