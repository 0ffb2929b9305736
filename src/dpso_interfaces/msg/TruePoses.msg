# Ground-truth poses of all robots, published by the simulator. For the relative-positioning
# emulator and monitoring only: a robot node never reads this.
#
# header.stamp: simulation time of the poses.
# header.frame_id: the arena frame ("arena"), origin at a corner, x and y along the walls.
std_msgs/Header header

float32 arena_size         # side of the square arena [m]
float32 body_radius        # robot body radius [m]
# Parallel arrays, one entry per robot.
uint16[] ids               # [index, 0-based]
float64[] x                # [m]
float64[] y                # [m]
float64[] theta            # heading, CCW from the arena's x axis [rad, (-pi, pi]]
bool[] active              # false while a robot is removed from the arena
