"""The relative-positioning emulator's parameters (dpso_common.config). The defaults are the
simulated conditions' (exact ranges, no occlusion), as scripts/run and the engine use them; the
real board's figures (10 % range noise, 3 deg bearing noise, occlusion) are given explicitly.
Read-only: the node reads them once, at start-up."""
from dpso_common.config import (OCCLUSION, REJECTIONS_FILE, RELPOS_RATE, ROBOTS, SEED, Param,
                                Spec)
from dpso_common.khepera import BODY_RADIUS

RELPOS_MAX_RANGE = Param('relpos_max_range', float, 5.0, 'detection limit of the board (5 m '
                         "covers the 3 m arena's 4.24 m diagonal)", 'm', lo=0.0, hi=1000.0)
RELPOS_RANGE_NOISE = Param('relpos_range_noise', float, 0.0, 'std dev of the range error as '
                           "a fraction of the range (0: exact ranges; the real board: 0.1)",
                           lo=0.0, hi=10.0)
RELPOS_BEARING_NOISE_DEG = Param('relpos_bearing_noise_deg', float, 0.0, 'std dev of the '
                                 'bearing error (the real board: 3)', 'deg', lo=0.0, hi=180.0)

SPEC = Spec(
    ROBOTS,
    SEED.but(help='seed of the measurement noise generator'),
    RELPOS_MAX_RANGE, RELPOS_RANGE_NOISE, RELPOS_BEARING_NOISE_DEG, OCCLUSION, RELPOS_RATE,
    Param('body_radius', float, BODY_RADIUS, 'body radius used for occlusion', 'm',
          lo=0.0, hi=10.0),
    REJECTIONS_FILE.but(help='JSON file of rejected true_poses counts per reason ("" = none)'),
)
