"""Node parameters from a Spec (config.py): every node declares its parameters with declare(),
which gives each a descriptor (type, description with unit, range, choices, read_only) and
checks every value given at start-up against the spec. A value that does not fit ends the node
with one fatal log line and exit code 2; rclpy refuses a later `ros2 param set` of a read-only
parameter. An integer given for a float parameter (`-p eval_seconds:=4`, a YAML `4`) is taken
as that float: rclpy itself refuses it as the wrong type (a statically typed parameter), so
declare() checks and converts each override (rclpy's Node._parameter_overrides: the -p and
params-file values) before declaring it; without that table (another rclpy) rclpy's own type
error is the fatal line. Node glue, shared by every node."""
from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                ParameterType)
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.parameter import Parameter

from .config import ConfigError

ROS_TYPE = {int: ParameterType.PARAMETER_INTEGER, float: ParameterType.PARAMETER_DOUBLE,
            bool: ParameterType.PARAMETER_BOOL, str: ParameterType.PARAMETER_STRING,
            list: ParameterType.PARAMETER_DOUBLE_ARRAY}
RANGE_ENDS = 1e300                 # a float range bounded on one side only: the other end


def descriptor(param):
    ros_type = (ParameterType.PARAMETER_STRING_ARRAY if param.type is list and param.item is str
                else ROS_TYPE[param.type])
    d = ParameterDescriptor(name=param.name, type=ros_type,
                            description=param.describe(), read_only=param.read_only)
    if param.choices:
        d.additional_constraints = param.limits()
    elif param.lo is not None or param.hi is not None:
        if param.type is int:
            lo = int(param.lo) if param.lo is not None else -2**63
            hi = int(param.hi) if param.hi is not None else 2**63 - 1
            d.integer_range = [IntegerRange(from_value=lo, to_value=hi, step=1)]
        elif param.type is float:
            lo = float(param.lo) if param.lo is not None else -RANGE_ENDS
            hi = float(param.hi) if param.hi is not None else RANGE_ENDS
            d.floating_point_range = [FloatingPointRange(from_value=lo, to_value=hi, step=0.0)]
    return d


def _fatal(node, text):
    node.get_logger().fatal(f'bad parameter: {text}')
    raise SystemExit(2)


def declare(node, spec):
    """Declare every parameter of spec on node; {name: value} of the values in force, each of
    its declared type. A value out of its range or of the wrong type: fatal, exit code 2."""
    overrides = getattr(node, '_parameter_overrides', None)  # rclpy: the -p and YAML values
    values = {}
    for p in spec:
        given = overrides.get(p.name) if overrides is not None else None
        if given is not None:          # ours first: one clear message, and int -> float
            try:
                overrides[p.name] = Parameter(p.name, value=p.coerce(given.value))
            except ConfigError as e:
                _fatal(node, str(e))
        default = list(p.default) if p.type is list else p.default
        try:
            value = node.declare_parameter(p.name, default, descriptor(p)).value
        except (InvalidParameterTypeException, InvalidParameterValueException) as e:
            _fatal(node, f'{p.name}: {e}')
        try:
            values[p.name] = p.coerce(value)
        except ConfigError as e:
            _fatal(node, str(e))
    return values
