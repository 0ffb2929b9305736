# One robot's relative-positioning measurements of the other robots, as the on-board
# relative positioning board's driver reports them (~15 Hz; Pugh & Martinoli, Sec. 6.1).
# A robot that is occluded or out of range is simply absent.
#
# header.stamp: time at which the measurements were taken.
# header.frame_id: the observer's body frame (e.g. "robot_3/base_link"), REP-103:
#                  x forward, y left, bearings counter-clockwise from x.
std_msgs/Header header

uint16 robot_id            # the observer [index, 0-based]
float32 range_max          # largest range the board reports [m]

# Parallel arrays, one entry per detected robot.
uint16[] ids               # detected robot [index, 0-based]
float32[] ranges           # distance centre to centre [m]
float32[] bearings         # direction of the detected robot in the observer's frame [rad, (-pi, pi]]
