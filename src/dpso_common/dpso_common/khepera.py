"""The Khepera III robot (paper Sec. 3.1; K-Team's specification): the one place for its
dimensions and limits. SI units."""
MAX_WHEEL_SPEED = 0.25   # [m/s] wheel speed cap (paper: 25 cm/s)
AXLE_LENGTH = 0.09       # [m] wheel separation (Khepera III: 88 to 92 mm)
WHEEL_RADIUS = 0.021     # [m] (encoders report rad/s through it)
BODY_RADIUS = 0.06       # [m] 12 cm body; the IR sensors sit on this circle
MASS = 0.69              # [kg]
CONTROL_DT = 0.064       # [s] control step (paper: 64 ms)
# IR sensors ds0..ds8: headings [deg] in the robot frame (CCW positive, 0 = forward)
DS_HEADINGS_DEG = (129.2, 76.8, 42.9, 13.3, -13.3, -42.9, -76.8, -129.2, 180.0)
NUM_SENSORS = len(DS_HEADINGS_DEG)
