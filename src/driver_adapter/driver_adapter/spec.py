"""The driver adapter's parameters (dpso_common.config). Read-only: the node reads them once, at
start-up. check() holds the rules between them."""
from dpso_common import khepera
from dpso_common.config import CMD_TIMEOUT, CONTROL_DT, REJECTIONS_FILE, ConfigError, Param, Spec

from .convert import WHEEL_JOINTS

DEFAULT_IR_TOPICS = tuple(f'driver/ds{i}' for i in range(khepera.NUM_SENSORS))

SPEC = Spec(
    Param('ir_topics', list, DEFAULT_IR_TOPICS, "the driver's sensor_msgs/Range topics, one per "
          "IR sensor, in ds0..ds8 order (relative names resolve in this node's namespace)",
          item=str),
    Param('cmd_vel_topic', str, 'driver/cmd_vel', 'where the driver reads geometry_msgs/Twist'),
    Param('joint_states_topic', str, 'driver/joint_states',
          'where the driver publishes sensor_msgs/JointState'),
    Param('left_wheel_joint', str, WHEEL_JOINTS[0],
          "the left wheel's joint name in the driver's JointState"),
    Param('right_wheel_joint', str, WHEEL_JOINTS[1],
          "the right wheel's joint name in the driver's JointState"),
    CMD_TIMEOUT.but(help='no cmd_vel for this long: a zero Twist (motors stop), repeated as '
                    'long'),
    Param('step_timeout', float, 0.05, 'a step waits this long for its missing sensors before '
          'it goes out', 's', lo=0.001, hi=10.0),
    Param('stamp_tolerance', float, 0.0, 'readings whose stamps differ by at most this much '
          'belong to one step', 's', lo=0.0, hi=1.0),
    Param('max_hold', int, 2, 'steps in a row a missing sensor may take its last reading; past '
          'that the step is dropped (0 = drop every incomplete step)', lo=0, hi=1000),
    CONTROL_DT.but(help="the driver's IR period (a stamp 4 periods back is a new time base)"),
    Param('frame_id', str, '', 'IrProximity frame ("" = <namespace>/base_link)'),
    REJECTIONS_FILE,
)


def check(p):
    """The rules between the adapter's parameters (ConfigError)."""
    topics = p['ir_topics']
    if len(topics) != khepera.NUM_SENSORS or len(set(topics)) != len(topics):
        raise ConfigError(f'ir_topics must name {khepera.NUM_SENSORS} different topics '
                          f'(ds0..ds8), got {topics}')
    if p['stamp_tolerance'] >= p['control_dt'] / 2:
        raise ConfigError(f"stamp_tolerance ({p['stamp_tolerance']:g} s) must be under half "
                          f"of control_dt ({p['control_dt']:g} s), or two steps would merge")
