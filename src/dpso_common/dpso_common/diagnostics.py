"""Health of a node on /diagnostics (diagnostic_msgs/DiagnosticArray, about once a wall second,
whatever clock the node uses): its rejection counts per reason and failed file writes, for
`ros2 topic echo /diagnostics` or rqt_robot_monitor. Node glue, shared by every node."""
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.clock import Clock, ClockType

PERIOD = 1.0   # [s] of wall time between two publications


def level_of(rejected, write_errors):
    """ERROR when files could not be written (a full disk), WARN when input was rejected."""
    if write_errors:
        return DiagnosticStatus.ERROR, f'{write_errors} file writes failed'
    if rejected:
        return DiagnosticStatus.WARN, f'{sum(rejected.values())} messages rejected'
    return DiagnosticStatus.OK, 'ok'


def status(name, hardware_id, rejected, write_errors=0, extra=None):
    level, message = level_of(rejected, write_errors)
    values = [KeyValue(key='rejected_total', value=str(int(sum(rejected.values()))))]
    values += [KeyValue(key=f'rejected.{k}', value=str(int(v))) for k, v in sorted(rejected.items())]
    values.append(KeyValue(key='write_errors', value=str(int(write_errors))))
    values += [KeyValue(key=k, value=str(v)) for k, v in (extra or {}).items()]
    return DiagnosticStatus(level=level, name=name, message=message, hardware_id=hardware_id,
                            values=values)


def publish_periodically(node, make_statuses, period=PERIOD):
    """Publishes DiagnosticArray(status=make_statuses()) every `period` wall seconds."""
    pub = node.create_publisher(DiagnosticArray, '/diagnostics', 10)
    wall = Clock(clock_type=ClockType.STEADY_TIME)

    def tick():
        m = DiagnosticArray(status=make_statuses())
        m.header.stamp = node.get_clock().now().to_msg()
        pub.publish(m)
    return node.create_timer(period, tick, clock=wall)
