"""The robot node's parameters (dpso_common.config): one Param per concept, the names that
scripts/run's flags and the launch file's arguments use too. Read-only: the node reads them
once, at start-up. check() holds the rules between them (the team's, Sec. 4.1)."""
from dpso_common import khepera
from dpso_common.config import (CONTROL_DT, FINAL_TEST, MAX_SPEED, RELPOS_RATE, ROBOTS, SEED,
                                ConfigError, Param, Spec)

from .agent import SHUFFLES
from .controller import NUM_WEIGHTS as N_WEIGHTS
from .learner import NEIGHBORHOODS

PARTICLES = Param('particles', int, 10, 'PSO particles in the swarm (Table 1)', lo=1, hi=1000)
ITERATIONS = Param('iterations', int, 50, 'PSO iterations after the initial evaluation '
                   '(the paper: 50)', lo=0, hi=100000)
EVAL_SECONDS = Param('eval_seconds', float, 30.0, 'length of one evaluation', 's',
                     lo=khepera.CONTROL_DT, hi=86400.0)
SHUFFLE_SECONDS = Param('shuffle_seconds', float, 3.0, 'shuffle between evaluations', 's',
                        lo=khepera.CONTROL_DT, hi=3600.0)
SHUFFLE = Param('shuffle', str, 'reposition', "shuffle: 'random_walk' (real robots), "
                "'reposition' (simulator) or 'none' (stand still for the window)",
                choices=SHUFFLES)
NEIGHBORHOOD = Param('neighborhood', str, 'lbest', 'PSO neighbourhood model (Sec. 4.1)',
                     choices=NEIGHBORHOODS)
RADIUS = Param('radius', float, 1.2, 'Model B communication radius', 'm', lo=0.0, hi=100.0)
FINAL_SELECT_REPEATS = Param('final_select_repeats', int, 5, 'final selection: evaluations '
                             'per candidate (0 = skip the end protocol)', lo=0, hi=10000)
FINAL_TEST_REPEATS = Param('final_test_repeats', int, 40, 'final tests: evaluations of the '
                           "selected controller (the robot's 'test' task)", lo=1, hi=100000)

SPEC = Spec(
    Param('robot_id', int, 0, 'this robot (0-based index, < robots)', lo=0, hi=ROBOTS.hi - 1),
    ROBOTS, PARTICLES, ITERATIONS, EVAL_SECONDS, SHUFFLE_SECONDS, SHUFFLE, NEIGHBORHOOD, RADIUS,
    FINAL_SELECT_REPEATS, SEED, FINAL_TEST,
    CONTROL_DT.but(help='expected interval of the IR readings'),
    MAX_SPEED,
    Param('axle_length', float, khepera.AXLE_LENGTH, 'wheel separation', 'm', lo=0.01, hi=1.0),
    Param('state_dir', str, '', 'directory for checkpoints and the evaluation log ("" = none)'),
    Param('task', str, 'learn', "'learn' (PSO) or 'test' (evaluate test_weights "
          'final_test_repeats times)', choices=('learn', 'test')),
    Param('test_weights', list, (0.0,) * N_WEIGHTS, f"the {N_WEIGHTS} weights evaluated by the "
          "'test' task"),
    FINAL_TEST_REPEATS,
    Param('status_every', int, 16, 'publish learning_status every N readings', lo=1, hi=10**6),
    Param('start_time', float, 0.0, 'time of the readings at which learning starts; earlier '
          'readings are answered with a stop', 's', lo=0.0, hi=1e9),
    Param('lockstep_wait', float, 0.0, 'wall time a reading that ends a segment may wait for '
          'the relative positions and particle bests it needs (lockstep simulation: the '
          'headless engine\'s numbers); 0 = never wait', 's', lo=0.0, hi=3600.0),
    RELPOS_RATE,
    # timing that survives a network (docs/DRIVER.md, "Timing over a network")
    Param('max_reading_gap', float, 1.0, 'longest gap in the IR readings that is bridged: '
          'the evaluation goes on, the missing readings count as elapsed, unscored; a longer '
          'gap restarts the evaluation (0 = never bridge)', 's', lo=0.0, hi=60.0),
    Param('future_tolerance', float, 5.0, "how far ahead of this node's clock the stamp of "
          'an IR reading or a relative-positions measurement may be; further ahead it is '
          "rejected. With sim time, more than the simulator's /clock period", 's',
          lo=0.0, hi=1e6),
    Param('relpos_max_age', float, 5.0, 'relative positions older than this at the end of a '
          'segment are stale: the robots they saw are no neighbours (Models A and B); it '
          'detects a cut link or a dead board, not a slow one', 's',
          lo=khepera.CONTROL_DT, hi=3600.0),
    Param('realign_iterations', int, 1, 'realign with the swarm (skip to its exchange window) '
          'when two other robots (the other one, in a team of two) have broadcast bests this '
          'many iterations ahead of this robot (0 = never)', lo=0, hi=100000),
    Param('key_dir', str, '', "directory with robot_<id>.key (this robot's, mode 0600) and "
          'keyring.json; "" = sign nothing, accept no particle best'),
    Param('run_nonce', str, '', 'per-run nonce (hex) that every signature covers'),
)


def check_team(robots, particles, neighborhood):
    """The rules between the team's values (ConfigError): every robot manages as many
    particles (particles a multiple of robots); Models A and B need one particle per robot."""
    if particles % robots:
        raise ConfigError(f'particles ({particles}) must be a multiple of robots ({robots})')
    if neighborhood != 'lbest' and particles != robots:
        raise ConfigError(f'{neighborhood} needs one particle per robot: particles '
                          f'({particles}) must equal robots ({robots}) (the paper, Sec. 4.1)')


def check(values):
    """The robot node's cross-parameter rules (ConfigError)."""
    if values['robot_id'] >= values['robots']:
        raise ConfigError(f"robot_id ({values['robot_id']}) must be < robots "
                          f"({values['robots']})")
    if values['task'] == 'learn':
        check_team(values['robots'], values['particles'], values['neighborhood'])
    elif len(values['test_weights']) != N_WEIGHTS:
        raise ConfigError(f'test_weights: {N_WEIGHTS} values needed, got '
                          f"{len(values['test_weights'])}")
