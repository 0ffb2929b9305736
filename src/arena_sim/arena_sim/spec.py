"""The simulator node's parameters (dpso_common.config), the world's defaults from WorldConfig
(world.py, the physics' own). Read-only: the node reads them once, at start-up."""
from dpso_common.config import (CMD_TIMEOUT, CONTROL_DT, FINAL_TEST, REJECTIONS_FILE, ROBOTS,
                                SEED, Param, Spec)

from .sensors import IR_MODELS
from .world import WorldConfig

_W = WorldConfig()
IR_MODEL = Param('ir_model', str, _W.ir_model, "IR response: 'linear' (the paper's simulation) "
                 "or 'khepera3' (the calibrated Khepera III table, real-robot stand-in)",
                 choices=IR_MODELS)
BUMPER_RADIUS = Param('bumper_radius', float, _W.bumper_radius, 'contact radius of a robot '
                      '(0.065: a 5 mm foam bumper ring)', 'm', lo=_W.body_radius, hi=1.0)
MODE = Param('mode', str, 'lockstep', "'lockstep': step when every live robot answered "
             "(one seed gives one run); 'realtime': step on a wall timer",
             choices=('lockstep', 'realtime'))
REALTIME_FACTOR = Param('realtime_factor', float, 1.0, 'realtime mode: sim s per wall s',
                        lo=0.01, hi=1000.0)
STEP_TIMEOUT = Param('step_timeout', float, 1.0, 'lockstep mode: wall time a step waits for a '
                     'late robot before treating it as stopped', 's', lo=0.001, hi=3600.0)
# the node's default is the 1 s step_timeout had in realtime mode before it got its own key
CMD_TIMEOUT = CMD_TIMEOUT.but(default=1.0, help='realtime mode: a robot whose latest cmd_vel is '
                              'older than this (wall time) is driven as stopped')
CLOCK_EVERY = Param('clock_every', int, 1, 'publish /clock every N steps', lo=1, hi=100000)

SPEC = Spec(
    ROBOTS,
    Param('arena_size', float, _W.arena_size, 'side of the square arena', 'm', lo=0.5, hi=100.0),
    SEED.but(help='seed of the world generator: one seed gives one run'),
    FINAL_TEST,
    Param('slip_noise', float, _W.slip_noise, 'relative uniform wheel slip per step',
          lo=0.0, hi=1.0),
    Param('ir_noise', float, _W.ir_noise, 'IR noise amplitude at max range', lo=0.0, hi=1.0),
    CONTROL_DT,
    Param('substeps', int, _W.substeps, 'physics substeps per control step', lo=1, hi=1000),
    Param('compiled', bool, False, 'load the compiled kernels (numba, the same numbers; '
          'arena_sim.kernels) in the background once stepping has begun, and step with them '
          'from then on: about 0.14 ms less a step for 10 robots, for 0.5 to 0.75 s of CPU '
          '(scripts/run turns it on for a phase long enough to pay for it)'),
    IR_MODEL, BUMPER_RADIUS, MODE, REALTIME_FACTOR, STEP_TIMEOUT, CMD_TIMEOUT,
    Param('startup_timeout', float, 60.0, 'wall time to wait for all robots before starting '
          'anyway', 's', lo=0.0, hi=86400.0),
    CLOCK_EVERY,
    Param('poses_every', int, 1, 'publish true poses every N steps', lo=1, hi=100000),
    Param('max_steps', int, 0, 'stop after this many steps (0 = unlimited)', lo=0, hi=2**62),
    Param('log_every', int, 1000, 'debug log line (sim time, real-time factor) every N steps',
          lo=1, hi=10**9),
    Param('wait_for_recorder', bool, False, 'start stepping only once the bag '
          'recorder (dpso_experiments recorder) has matched every stream of the run'),
    Param('wait_for_relpos', bool, False, 'start stepping only once the relative-positioning '
          'emulator subscribes to the true poses (Models A and B: its rounds begin at step 0, '
          'as in the engine, and a robot waiting for a round is not left without one)'),
    Param('wait_for_obstacles', int, 0, 'start stepping only once this many '
          'set_obstacles requests were accepted (scripts/run --continuous: its changes)',
          lo=0, hi=1000),
    REJECTIONS_FILE.but(help='JSON file of rejected cmd_vel counts per reason ("" = none)'),
    Param('lockstep_file', str, '', "JSON file of the lockstep's breaks per reason: robots "
          'silenced after step_timeout, started without after startup_timeout ("" = none)'),
    Param('tap', str, '', 'file recording what this node publishes and receives, as CDR '
          '(dpso_common.tap; scripts/run --record merges it into the bag; "" = none)'),
    Param('pose_log', str, '', 'file of every step\'s true poses (arena_sim.pose_file; '
          '"" = none)'),
)
