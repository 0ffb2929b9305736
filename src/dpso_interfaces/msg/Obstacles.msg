# The arena's obstacles (circular posts) in force, published by the simulator when they change
# (latched: transient local, the last one) and once at start-up (none).
#
# header.stamp: simulation time of the step after whose readings the posts were placed; the
#   next step's readings are the first to see them.
# header.frame_id: the arena frame ("arena"), origin at a corner, x and y along the walls.
std_msgs/Header header

# Parallel arrays, one entry per post.
float64[] x                # centre [m]
float64[] y                # centre [m]
float64[] radius           # [m]
uint16[] displaced         # robots moved out of the new posts when they were placed [index, 0-based]
