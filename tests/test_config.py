"""One typed configuration (dpso_common.config): scripts/run's flags and YAML keys, the nodes'
parameters, the launch arguments and the engine's RunConfig come from the same Params, and bad
values are refused at every edge with one clear line (exit code 2), never a traceback."""
import dataclasses
import gzip
import json
import os
import subprocess
import sys
import time

import pytest

from arena_sim.spec import SPEC as SIM
from dpso_common.config import ConfigError, Param
from dpso_experiments import run
from dpso_experiments.spec import LAUNCH, LAUNCH_DEFAULTS, NOT_LAUNCHED, RECORDER, SPEC as RUN
from dpso_robot.spec import SPEC as ROBOT
from relpos_emulator.spec import SPEC as RELPOS

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
NODES = {'robot': ROBOT, 'arena_sim': SIM, 'relpos_emulator': RELPOS, 'recorder': RECORDER}
# scripts/run's own defaults for three node parameters (spec.py says why); the launch file has
# them too, but for its own (spec.LAUNCH_DEFAULTS)
RUN_DEFAULTS = {'iterations': 10, 'clock_every': 16, 'step_timeout': 10.0}


def _cli_error(capsys, argv):
    with pytest.raises(SystemExit) as e:
        run.parse_args(argv)
    err = capsys.readouterr().err
    assert e.value.code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith('scripts/run: error: '), err
    return lines[0]


@pytest.mark.parametrize('argv, says', [
    (['--robots', '0'], '--robots: 0 is out of range 1 .. 100'),
    (['--robots', '-3'], '--robots: -3 is out of range'),
    (['--radius', '-1', '--neighborhood', 'model_b'], '--radius: -1.0 is out of range'),
    (['--robots', '3'], 'particles (10) must be a multiple of robots (3)'),
    (['--robots', '5', '--neighborhood', 'model_a'], 'particles (10) must equal robots (5)'),
    (['--eval-seconds', 'fast'], '--eval-seconds: expected a number'),
    (['--eval-seconds', 'inf'], '--eval-seconds: must be finite'),
    (['--particles', '2.5'], '--particles: expected an integer'),
    (['--neighborhood', 'gbest'], "--neighborhood: 'gbest' is not one of 'lbest', 'model_a'"),
    (['--shuffle-seconds', '0'], '--shuffle-seconds: 0.0 is out of range'),
    (['--no-such-flag'], 'unrecognized arguments: --no-such-flag'),
    (['--prefix', "ip netns exec 'h_{name}"], 'No closing quotation'),
    (['--prefix', 'ip netns exec h_{robot}'], 'the only field is {name}'),
])
def test_a_bad_flag_is_one_line_and_exit_2(capsys, argv, says):
    assert says in _cli_error(capsys, argv)


def test_scripts_run_entry_point_gives_no_traceback():
    """The real command line: --robots 0 was a ZeroDivisionError traceback."""
    p = subprocess.run([sys.executable, '-m', 'dpso_experiments.run', '--robots', '0'],
                       capture_output=True, text=True, timeout=60)
    assert p.returncode == 2
    assert p.stderr.strip().splitlines() == [
        'scripts/run: error: --robots: 0 is out of range 1 .. 100']


def test_yaml_values_are_coerced_to_their_types(tmp_path):
    """A YAML integer for a float key is that float (it reached the robots as an integer
    parameter, which rclpy refused: every robot died); the flags win over the file."""
    from dpso_experiments.swarm_run import ros_args
    cfg = tmp_path / 'c.yaml'
    cfg.write_text('eval_seconds: 4\nradius: 1\nrobots: 5\nparticles: 10\nocclusion: true\n')
    o = run.options(['--config', str(cfg), '--robots', '2'])
    assert o['eval_seconds'] == 4.0 and type(o['eval_seconds']) is float
    assert type(o['radius']) is float and o['occlusion'] is True
    assert o['robots'] == 2 and o['particles'] == 10
    assert 'eval_seconds:=4.0' in ros_args({'eval_seconds': o['eval_seconds']})


@pytest.mark.parametrize('text, says', [
    ('eval_seconds: fast\n', 'eval_seconds: expected a number'),
    ('robots: 4.5\n', 'robots: expected an integer'),
    ('robots: true\n', 'robots: expected an integer'),
    ('occlusion: 1\n', 'occlusion: expected true or false'),
    ('neighbourhood: model_b\n', 'unknown key(s) neighbourhood'),
    ('- robots\n', 'expected a mapping'),
    ('robots: [1\n', 'not YAML'),
    ('robots: 10\nparticles: 15\n', 'particles (15) must be a multiple of robots (10)'),
])
def test_a_bad_yaml_file_is_one_line_and_exit_2(capsys, tmp_path, text, says):
    cfg = tmp_path / 'c.yaml'
    cfg.write_text(text)
    assert says in _cli_error(capsys, ['--config', str(cfg)])


def test_a_missing_yaml_file_is_one_line(capsys, tmp_path):
    assert 'No such file' in _cli_error(capsys, ['--config', str(tmp_path / 'none.yaml')])


def test_the_prefix_puts_each_childs_name_before_its_command():
    from dpso_experiments.processes import prefix_argv
    assert prefix_argv("ip netns exec 'h {name}'", 'robot_3') == ['ip', 'netns', 'exec',
                                                                  'h robot_3']
    assert prefix_argv('', 'arena_sim') == []


def test_every_spec_key_is_a_flag_and_a_yaml_key():
    flags = {a.dest: a.option_strings for a in run._parser()._actions}
    for p in RUN:
        assert p.flag in flags[p.name]
        assert p.flag == '--' + p.name.replace('_', '-')
    assert run.options([]) == RUN.defaults()      # the defaults pass their own checks


def _same_concept(a: Param, b: Param):
    assert (a.type, a.unit, a.lo, a.hi, a.choices) == (b.type, b.unit, b.lo, b.hi, b.choices), \
        (a, b)


def test_one_name_one_concept_one_default_across_the_specs():
    """Walk every spec: a name shared by scripts/run, a node and the launch file is one
    concept (the same type, unit, range, choices) with one default (but scripts/run's three
    documented ones); the names that once differed are gone."""
    specs = {'scripts/run': RUN, 'launch': LAUNCH, **NODES}
    by_name = {}
    for where, spec in specs.items():
        for p in spec:
            by_name.setdefault(p.name, []).append((where, p))
    shared = {n: ps for n, ps in by_name.items() if len(ps) > 1}
    own = {'scripts/run': RUN_DEFAULTS, 'launch': dict(RUN_DEFAULTS, **LAUNCH_DEFAULTS)}
    for name, ps in shared.items():
        ref = ps[0][1]
        for where, p in ps:
            _same_concept(ref, p)
        defaults = {p.default for where, p in ps if name not in own.get(where, {})}
        assert len(defaults) <= 1, (name, defaults)
    for where, spec in (('scripts/run', RUN), ('launch', LAUNCH)):
        for name, default in own[where].items():
            assert spec[name].default == default, (where, name)
    # every run key, in order, but never-ending learning's (it needs scripts/run)
    run_keys = [n for n in RUN.names() if n not in NOT_LAUNCHED]
    assert LAUNCH.names()[:len(run_keys)] == run_keys and 'continuous' in NOT_LAUNCHED
    for old in ('swarm_size', 'final_repeats', 'test_repeats', 'max_range', 'range_noise',
                'bearing_noise_deg', 'rate', 'neighbourhood'):
        assert old not in by_name, old
    # every run key that is a node parameter too is in that node's spec by the same name
    assert {'robots', 'particles', 'eval_seconds', 'neighborhood', 'final_select_repeats',
            'final_test_repeats'} <= set(RUN.names()) & set(ROBOT.names())
    assert {'occlusion', 'relpos_max_range', 'relpos_range_noise'} <= set(RELPOS.names())
    assert {'ir_model', 'bumper_radius', 'mode', 'step_timeout', 'cmd_timeout'} <= set(SIM.names())
    # every launch argument but its own is a node parameter or a run key
    assert set(LAUNCH.names()) - {'sim', 'bag'} <= set(ROBOT.names()) | set(RUN.names())


def test_the_engine_config_is_the_spec():
    """RunConfig's fields carry the spec's names and defaults and are checked by it."""
    from dpso_experiments.engine import RunConfig, _P
    for f in dataclasses.fields(RunConfig):
        if f.name in _P:
            p = _P[f.name]
            assert p.name == f.name or f.name == 'final_team_robots'
            assert f.default == p.default, f.name
    assert RunConfig(eval_seconds=4).eval_seconds == 4.0
    with pytest.raises(ConfigError, match='radius'):
        RunConfig(radius=-1.0)
    with pytest.raises(ConfigError, match='must equal robots'):
        RunConfig(robots=5, neighborhood='model_b')


def test_archived_campaign_runs_still_match_their_conditions():
    """The committed campaign (docs/report) was run with the engine's old key names
    (swarm_size, neighbourhood): its runs still count as done, so it resumes, not restarts."""
    from dpso_experiments import campaign
    report = os.path.join(ROOT, 'docs', 'report')
    opts = json.load(open(os.path.join(report, 'manifest.json')))['options']
    for cond in ('sim_team5_lbest', 'sim_model_b_r1.2', 'real_model_a'):
        with gzip.open(os.path.join(report, 'archive', f'{cond}.jsonl.gz'), 'rt') as f:
            stored = json.loads(f.readline())
        assert 'swarm_size' in stored['config']
        cfg = campaign.run_config(cond, stored['config']['seed'], opts)
        assert campaign._same(stored, cfg)
        assert not campaign._same(stored, dataclasses.replace(cfg, radius=cfg.radius + 1))


def test_each_mode_has_its_own_timeout():
    """A lockstep run waits 10 s for a late robot (step_timeout); in real time nobody is waited
    for and a robot whose commands stopped is driven as stopped after 1 s (cmd_timeout, the
    driver adapter's concept): one key no longer means both."""
    from dpso_experiments import run_nodes
    from driver_adapter.spec import SPEC as ADAPTER
    for argv, step, cmd in (([], 10.0, 1.0), (['--mode', 'realtime'], 10.0, 1.0),
                            (['--mode', 'realtime', '--cmd-timeout', '0.3'], 10.0, 0.3)):
        p = run_nodes.sim_params(run.options(argv), '/tmp/out', 'learn')
        assert (p['step_timeout'], p['cmd_timeout']) == (step, cmd), argv
    assert ADAPTER['cmd_timeout'].unit == SIM['cmd_timeout'].unit == 's'


def test_robots_are_spread_over_the_cpus_the_run_may_use():
    """pin_robots (default on): robot r on CPU r mod N of the N the run may use, every CPU
    taking its share; --no-pin-robots leaves them to the OS."""
    from dpso_experiments import run_nodes
    on, off = run.options([]), run.options(['--no-pin-robots'])
    assert [run_nodes.robot_cpus(on, r, {0, 1}) for r in range(5)] == [[0], [1], [0], [1], [0]]
    assert [run_nodes.robot_cpus(on, r, {7, 3, 5}) for r in range(4)] == [[3], [5], [7], [3]]
    assert run_nodes.robot_cpus(on, 9)[0] in os.sched_getaffinity(0)
    assert run_nodes.robot_cpus(off, 0, {0, 1}) is None


def test_lockstep_robots_wait_and_report_as_a_fast_run_needs():
    """In lockstep a robot holds a segment end for what it needs (lockstep_wait) and sends
    its periodic status every 256 readings (the monitor verifies each one); in real time it
    waits for nothing and keeps the node's status period, about once a wall second."""
    from dpso_experiments import run_nodes
    for mode, wait, every in (('lockstep', run_nodes.LOCKSTEP_WAIT, 256),
                              ('realtime', 0.0, ROBOT['status_every'].default)):
        p = run_nodes.robot_params(run.options(['--mode', mode]), '/tmp/out', 0, 'learn',
                                   '/tmp/keys')
        assert (p['lockstep_wait'], p.get('status_every', ROBOT['status_every'].default)) == \
            (wait, every), mode
    assert ROBOT['status_every'].default == 16


def test_every_parameter_a_run_passes_is_declared_by_its_node():
    """A name a node does not declare is dropped by rclpy without a word: every parameter that
    scripts/run and the launch file (both through run_nodes.py) give arena_sim,
    relpos_emulator, a robot (learning and testing) and the recorder is one."""
    from dpso_experiments import run_nodes
    o = run.options(['--stagger', '1.0', '--record', '--neighborhood', 'model_b',
                     '--continuous', '--iterations', '100'])
    started = [('relpos_emulator', run_nodes.relpos_params(o, '/tmp/out')),
               ('recorder', run_nodes.recorder_params(o, '/tmp/out'))]
    for phase in run_nodes.PHASES:
        started += [('arena_sim', run_nodes.sim_params(o, '/tmp/out', phase)),
                    ('robot', run_nodes.robot_params(o, '/tmp/out', 0, phase, '/tmp/keys',
                                                     [0.0] * 24))]
    for name, params in started:
        unknown = set(params) - {'use_sim_time'} - set(NODES[name].names())
        assert not unknown, (name, unknown)
        NODES[name].coerce({k: v for k, v in params.items() if k != 'use_sim_time'})


# ----------------------------------------------------------------------- node parameters

def _node_exit(processes, module, *params):
    p = processes.start([sys.executable, '-m', module, '--ros-args',
                         *[x for kv in params for x in ('-p', kv)]],
                        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    out, _ = p.communicate(timeout=60)
    return p.returncode, out


@pytest.mark.parametrize('module, params, says', [
    ('dpso_robot.robot_node', ['status_every:=0'], 'status_every: 0 is out of range'),
    ('dpso_robot.robot_node', ['eval_seconds:=abc'], 'eval_seconds: expected a number'),
    ('dpso_robot.robot_node', ['robots:=3'], 'must be a multiple of robots (3)'),
    ('arena_sim.sim_node', ['robots:=0'], 'robots: 0 is out of range'),
    ('arena_sim.sim_node', ['mode:=fast'], "mode: 'fast' is not one of 'lockstep', 'realtime'"),
    ('relpos_emulator.relpos_node', ['relpos_rate:=0.0'], 'relpos_rate: 0.0 is out of range'),
    ('dpso_experiments.recorder', ['compression:=gzip'], "compression: 'gzip' is not one of"),
])
def test_a_bad_node_parameter_is_one_fatal_line_and_exit_2(processes, module, params, says):
    code, out = _node_exit(processes, module, *params)
    assert code == 2, out
    assert 'Traceback' not in out
    fatal = [line for line in out.splitlines() if '[FATAL]' in line]
    assert len(fatal) == 1 and says in fatal[0], out


def test_node_parameters_coerce_integers_and_refuse_live_changes(ros_env, monkeypatch):
    """-p eval_seconds:=4 (an integer) is the float 4.0, declared with its range; a set at
    run time, through the parameter service as `ros2 param set` does it, is refused."""
    for k in ('ROS_DOMAIN_ID', 'ROS_AUTOMATIC_DISCOVERY_RANGE'):
        monkeypatch.setenv(k, ros_env[k])
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter
    from rclpy.parameter_client import AsyncParameterClient
    from dpso_robot.robot_node import RobotNode
    rclpy.init(args=['--ros-args', '-p', 'eval_seconds:=4', '-p', 'robots:=2',
                     '-p', 'particles:=2'])
    node = probe = None
    try:
        node = RobotNode()
        assert node.get_parameter('eval_seconds').type_ == Parameter.Type.DOUBLE
        assert node.p['eval_seconds'] == 4.0 and node.cfg.eval_seconds == 4.0
        d = node.describe_parameter('status_every')
        assert d.read_only and d.integer_range[0].from_value == 1
        probe = rclpy.create_node('config_probe')
        ex = SingleThreadedExecutor()
        ex.add_node(node)
        ex.add_node(probe)
        client = AsyncParameterClient(probe, 'dpso_robot')
        deadline = time.monotonic() + 20
        while not client.services_are_ready() and time.monotonic() < deadline:
            ex.spin_once(timeout_sec=0.1)
        fut = client.set_parameters([Parameter('eval_seconds', value=8.0)])
        ex.spin_until_future_complete(fut, timeout_sec=20)
        result = fut.result().results[0]
        assert not result.successful and 'read-only' in result.reason
        assert node.get_parameter('eval_seconds').value == 4.0
    finally:
        for n in (probe, node):
            if n is not None:
                if n is node:
                    n.close()
                n.destroy_node()
        rclpy.try_shutdown()


@pytest.mark.parametrize('package, node, key', [('arena_sim', 'arena_sim', 'arena_sim'),
                                                ('relpos_emulator', 'relpos_emulator',
                                                 'relpos_emulator'),
                                                ('dpso_robot', 'robot', '/**/dpso_robot')])
def test_the_packaged_params_files_are_the_specs_defaults(package, node, key):
    """config/<node>.yaml: only declared names, each value of its type and the spec's own
    default (occlusion off, like everywhere else)."""
    import yaml
    name = 'dpso_robot' if node == 'robot' else node
    with open(os.path.join(ROOT, 'src', package, 'config', f'{name}.yaml')) as f:
        values = yaml.safe_load(f)[key]['ros__parameters']
    spec = NODES[node]
    assert spec.coerce(values, source=f'{node}.yaml') == {k: spec[k].default for k in values}


