"""scripts/run's configuration: its flags and YAML keys, composed of the nodes' own Params
(dpso_robot.spec, arena_sim.spec, relpos_emulator.spec) and the orchestrator's. One name per
concept: a flag is its key with dashes (--final-select-repeats <-> final_select_repeats), and a
node parameter of the same concept has the same name. check() holds the cross-key rules."""
from arena_sim import spec as sim
from dpso_common.config import OCCLUSION, ROBOTS, SEED, ConfigError, Param, Spec
from dpso_robot import spec as robot
from relpos_emulator import spec as relpos

from .processes import prefix_argv

SYNC_SPREAD = Param('sync_spread', float, 0.0, 'robots start within this many s of each other '
                    "(seeds.start_offsets; the engine's real-robot stand-in: 2)", 's',
                    lo=0.0, hi=3600.0)

TEST_SHUFFLE = Param('test_shuffle', str, '', "the engine's final tests' shuffle ('' = "
                     "shuffle's)", choices=('',) + robot.SHUFFLE.choices)

SPEC = Spec(
    ROBOTS.but(help='team size (the paper: 1, 2, 5 or 10)'),
    robot.PARTICLES,
    # scripts/run's own choice: a run that finishes here in minutes; the robot node, the
    # launch file and the engine keep the paper's 50
    robot.ITERATIONS.but(default=10),
    robot.EVAL_SECONDS, robot.SHUFFLE_SECONDS, robot.NEIGHBORHOOD, robot.RADIUS, robot.SHUFFLE,
    SEED,
    Param('out', str, 'results/run', 'output directory'),
    Param('skip_final', bool, False, 'skip the end protocol (selection, final_test_repeats '
          'runs alone, as many with the team)'),
    robot.FINAL_SELECT_REPEATS, robot.FINAL_TEST_REPEATS.but(help='end protocol: runs alone '
                                                              'and with the team'),
    OCCLUSION, relpos.RELPOS_MAX_RANGE, relpos.RELPOS_RANGE_NOISE,
    sim.IR_MODEL, sim.BUMPER_RADIUS, SYNC_SPREAD, sim.MODE, sim.REALTIME_FACTOR,
    sim.STEP_TIMEOUT,
    Param('on_child_exit', str, 'stop', 'a child process that dies: stop the run (exit code '
          '3), or restart it (a robot resumes from its checkpoint; arena_sim and '
          'relpos_emulator start again; counted in summary.json "restarts")',
          choices=('stop', 'restart')),
    Param('timeout', float, 3600.0, 'the whole run (exit code 4 past it)', 's',
          lo=1.0, hi=10**7),
    Param('stagger', float, 0.0, 'robot r starts learning r x stagger s later (0 = together)',
          's', lo=0.0, hi=3600.0),
    # the orchestrator needs no /clock every step: every 16 steps costs the lockstep less
    sim.CLOCK_EVERY.but(default=16),
    Param('record', bool, False, "record the run's topics to OUT/bag (MCAP, rosbag2 layout)"),
    Param('prefix', str, '', "command put before every child's (shell words; {name} = the "
          "child's name: arena_sim, relpos_emulator, robot_<i>, recorder), e.g. 'ip netns "
          "exec host_{name}'; it must exec the command"),
)


def check(o):
    """scripts/run's cross-key rules (ConfigError)."""
    robot.check_team(o['robots'], o['particles'], o['neighborhood'])
    try:
        prefix_argv(o['prefix'], 'robot_0')
    except ValueError as e:
        raise ConfigError(str(e)) from None


BAG = Param('bag', str, '', 'record: the bag directory ("" = rosbag2_<date>-<time>)')

# swarm.launch.py's arguments: the same Params (names, defaults, descriptions) and three of
# its own
LAUNCH = Spec(
    ROBOTS, robot.PARTICLES, robot.ITERATIONS, robot.EVAL_SECONDS, robot.NEIGHBORHOOD,
    robot.RADIUS, robot.SHUFFLE, SEED, robot.FINAL_SELECT_REPEATS, robot.SPEC['state_dir'],
    OCCLUSION,
    Param('sim', bool, True, 'start arena_sim and relpos_emulator (false: real robots, their '
          'drivers started apart)'),
    robot.SPEC['key_dir'], robot.SPEC['run_nonce'], SPEC['record'], BAG,
)

# the bag recorder's parameters (recorder.py)
RECORDER = Spec(
    ROBOTS, BAG,
    Param('compression', str, 'zstd', 'MCAP chunk compression ("" = none)',
          choices=('zstd', 'lz4', '')),
    Param('tap_dir', str, '', "directory of the simulator's tap files (dpso_common.tap), merged "
          'into the bag at the end; "" = record every topic by subscribing'),
)


def launch_text(value):
    """A value as a launch argument's text (what Param.parse reads back)."""
    return ('true' if value else 'false') if isinstance(value, bool) else str(value)
