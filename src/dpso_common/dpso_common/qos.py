"""QoS of the swarm-wide topics, shared by publishers and subscribers (mismatched reliability
silently means no communication)."""
from rclpy.qos import (QoSDurabilityPolicy, QoSProfile, QoSReliabilityPolicy,
                       qos_profile_services_default)

# Particle bests: reliable, and kept for late joiners (a restarted robot, a robot that started
# late) so they hear the others' last bests at once.
SWARM = QoSProfile(depth=10, reliability=QoSReliabilityPolicy.RELIABLE,
                   durability=QoSDurabilityPolicy.TRANSIENT_LOCAL)
# Evaluation records: reliable and kept (a robot's first evaluations can end before the
# monitor has discovered it, at high real-time factors).
EVALUATIONS = QoSProfile(depth=200, reliability=QoSReliabilityPolicy.RELIABLE,
                         durability=QoSDurabilityPolicy.TRANSIENT_LOCAL)
STATUS = QoSProfile(depth=10, reliability=QoSReliabilityPolicy.RELIABLE)

# Subscriptions keep deeper queues than the publishers: a receiver that is busy for a moment
# (a checkpoint, a slow core) must not lose messages it would have to count or reject.
SWARM_SUB = QoSProfile(depth=200, reliability=QoSReliabilityPolicy.RELIABLE,
                       durability=QoSDurabilityPolicy.TRANSIENT_LOCAL)
EVALUATIONS_SUB = QoSProfile(depth=1000, reliability=QoSReliabilityPolicy.RELIABLE,
                             durability=QoSDurabilityPolicy.TRANSIENT_LOCAL)
STATUS_SUB = QoSProfile(depth=100, reliability=QoSReliabilityPolicy.RELIABLE)
SENSOR_SUB = QoSProfile(depth=20, reliability=QoSReliabilityPolicy.BEST_EFFORT,
                        durability=QoSDurabilityPolicy.VOLATILE)
# The arena's obstacles in force (arena_sim publishes, scripts/run --continuous listens): the
# last layout, kept for late joiners.
OBSTACLES = QoSProfile(depth=1, reliability=QoSReliabilityPolicy.RELIABLE,
                       durability=QoSDurabilityPolicy.TRANSIENT_LOCAL)
# /clock where only the newest matters (the monitor's sim time): best effort, the last one
CLOCK_SUB = QoSProfile(depth=1, reliability=QoSReliabilityPolicy.BEST_EFFORT,
                       durability=QoSDurabilityPolicy.VOLATILE)


def services(robots):
    """A service's queues (the simulator's services and the robots' clients) for a team of
    `robots`: a request and a repeat from every robot. All robots ask to be moved at the same
    step (their shuffles begin together), and rmw_fastrtps sends every response to every
    client, which keeps the ones for it. With rclpy's default of 10, 30 robots lost requests
    at the server and responses at the clients, and waited for the lockstep's reminders (0.5 s
    each): about 1 s at every evaluation's end."""
    return QoSProfile(depth=max(qos_profile_services_default.depth, 2 * int(robots)),
                      reliability=qos_profile_services_default.reliability,
                      durability=qos_profile_services_default.durability)
