"""scripts/run's configuration: its flags and YAML keys, composed of the nodes' own Params
(dpso_robot.spec, arena_sim.spec, relpos_emulator.spec) and the orchestrator's. One name per
concept: a flag is its key with dashes (--final-select-repeats <-> final_select_repeats), and a
node parameter of the same concept has the same name. check() holds the cross-key rules."""
from arena_sim import obstacles as obst
from arena_sim import spec as sim
from dpso_common.config import OCCLUSION, ROBOTS, SEED, ConfigError, Param, Spec
from dpso_robot import spec as robot
from relpos_emulator import spec as relpos

from . import continuous
from .processes import prefix_argv

SYNC_SPREAD = Param('sync_spread', float, 0.0, 'robots start within this many s of each other '
                    "(seeds.start_offsets; the engine's real-robot stand-in: 2)", 's',
                    lo=0.0, hi=3600.0)

TEST_SHUFFLE = Param('test_shuffle', str, '', "the engine's final tests' shuffle ('' = "
                     "shuffle's)", choices=('',) + robot.SHUFFLE.choices)

# never-ending learning in a changing arena (continuous.py): scripts/run's and the engine's
CONTINUOUS = Param('continuous', bool, False, 'never-ending learning (Sec. 7): no end protocol; '
                   'obstacles appear at obstacles_at and move at obstacles_move_at')
OBSTACLES_AT = Param('obstacles_at', int, 40, 'continuous: the iteration whose evaluations '
                     'first see the obstacles', lo=1, hi=100000)
OBSTACLES_MOVE_AT = Param('obstacles_move_at', int, 70, 'continuous: the iteration whose '
                          'evaluations first see the obstacles moved', lo=1, hi=100000)
OBSTACLES = Param('obstacles', int, 6, 'continuous: circular posts that appear (random '
                  'places, seeds.obstacle_rng)', lo=1, hi=obst.MAX_OBSTACLES)
OBSTACLE_RADIUS = Param('obstacle_radius', float, 0.1, 'continuous: radius of each post', 'm',
                        lo=obst.MIN_RADIUS, hi=0.5)
FIXED_THROUGH = Param('fixed_through', int, 0, "the engine's comparison: after the end "
                      'protocol the selected controller runs fixed on the team through the '
                      'arena changes for this many iteration-equivalents (0 = not)',
                      lo=0, hi=100000)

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
    # scripts/run's own choice: a late robot (a loaded machine) is waited for, not driven as
    # stopped, which would make the run another than its seed's; a dead child is the
    # supervisor's (on_child_exit) and a restarted robot is sent its reading again
    sim.STEP_TIMEOUT.but(default=10.0),
    # realtime mode: a robot whose commands stopped is driven as stopped after the node's 1 s
    sim.CMD_TIMEOUT,
    Param('on_child_exit', str, 'stop', 'a child process that dies: stop the run (summary.json '
          '"status": "child failed: ..."; scripts/run exits with code 3), or restart it (a '
          'robot resumes from its checkpoint; arena_sim and relpos_emulator start again; '
          'counted in summary.json "restarts")', choices=('stop', 'restart')),
    Param('rejoin_timeout', float, 30.0, 'on_child_exit restart: a restarted robot that sends '
          'no learning status within this many wall s (a simulator: no robot does, within '
          'this and its startup_timeout; an emulator: it reports no new round, counted once '
          'nobody else is owed a rejoin) has not rejoined the run and is started again, at '
          'most 3 times (summary.json "rejoin_retries"); 0 = not watched', 's',
          lo=0.0, hi=3600.0),
    Param('timeout', float, 3600.0, 'the whole run (scripts/run: exit code 4 past it)', 's',
          lo=1.0, hi=10**7),
    Param('stagger', float, 0.0, 'robot r starts learning r x stagger s later (0 = together)',
          's', lo=0.0, hi=3600.0),
    # the orchestrator needs no /clock every step: every 16 steps costs the lockstep less
    sim.CLOCK_EVERY.but(default=16),
    Param('record', bool, False, "record the run's topics to OUT/bag (MCAP, rosbag2 layout)"),
    CONTINUOUS, OBSTACLES_AT, OBSTACLES_MOVE_AT, OBSTACLES, OBSTACLE_RADIUS,
    Param('prefix', str, '', "command put before every child's (shell words; {name} = the "
          "child's name: arena_sim, relpos_emulator, robot_<i>, recorder), e.g. 'ip netns "
          "exec host_{name}'; it must exec the command"),
    Param('pin_robots', bool, True, 'robot r runs on CPU r mod N of the N CPUs the run may '
          'use: its threads (the middleware\'s and the executor\'s) share one core, so a '
          'lockstep step\'s wake-ups stay on it; false: the OS places them'),
    Param('fork_server', bool, True, 'fork the nodes from one process that imported their code '
          'once (each still a process of its own; start-up about 2 s shorter); off, or with a '
          'prefix: each node a fresh interpreter'),
)


def check(o):
    """scripts/run's cross-key rules (ConfigError)."""
    robot.check_team(o['robots'], o['particles'], o['neighborhood'])
    if o.get('continuous'):
        continuous.check(o, o['iterations'])
    try:
        prefix_argv(o['prefix'], 'robot_0')
    except ValueError as e:
        raise ConfigError(str(e)) from None


BAG = Param('bag', str, '', 'record: the bag directory ("" = rosbag2_<date>-<time>)')

# swarm.launch.py's arguments: scripts/run's keys (the same Params) with the launch path's own
# defaults (the paper's 50 iterations; a dead node respawns) and four of its own
LAUNCH_DEFAULTS = {'iterations': robot.ITERATIONS.default, 'on_child_exit': 'restart'}
# never-ending learning needs scripts/run, which calls the simulator's set_obstacles service;
# launch starts its processes itself
NOT_LAUNCHED = {p.name for p in (CONTINUOUS, OBSTACLES_AT, OBSTACLES_MOVE_AT, OBSTACLES,
                                 OBSTACLE_RADIUS)} | {'fork_server'}
LAUNCH = Spec(
    *(p.but(default=LAUNCH_DEFAULTS[p.name]) if p.name in LAUNCH_DEFAULTS else p for p in SPEC
      if p.name not in NOT_LAUNCHED),
    Param('sim', bool, True, 'start arena_sim and relpos_emulator (false: real robots, their '
          'drivers started apart)'),
    robot.SPEC['key_dir'].but(help='directory with robot_<id>.key and keyring.json (docs/'
                              'SECURITY.md); "" = a new key pair per robot and a nonce in '
                              'OUT/keys, as scripts/run'),
    robot.SPEC['run_nonce'], BAG.but(help='record: the bag directory ("" = OUT/bag, as '
                                          'scripts/run)'),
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

# the launch path's results node (results_node.py): the run's options come from OUT
RESULTS = Spec(
    SPEC['out'],
    Param('phase', str, 'learn', "the phase it watches: 'learn', then the end protocol's "
          "'alone' and 'team'", choices=('learn', 'alone', 'team')),
)
