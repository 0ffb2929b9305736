"""A standard driver (Range per IR sensor, Twist, JointState) to the robot node's topics."""
