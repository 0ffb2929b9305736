"""Parameter descriptors for declare_parameter: a description and, optionally, the range a
value must lie in (ROS rejects a value outside it). Node glue, shared by every node."""
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor


def float_descriptor(text, lo=None, hi=None, step=0.0):
    d = ParameterDescriptor(description=text)
    if lo is not None:
        d.floating_point_range = [FloatingPointRange(from_value=float(lo), to_value=float(hi),
                                                     step=float(step))]
    return d


def int_descriptor(text, lo=None, hi=None):
    d = ParameterDescriptor(description=text)
    if lo is not None:
        d.integer_range = [IntegerRange(from_value=int(lo), to_value=int(hi), step=1)]
    return d
