# One finished evaluation, published by the robot that ran it (for logging and monitoring).
#
# header.stamp: time at which the evaluation ended.
std_msgs/Header header

uint16 robot_id            # [index, 0-based]
uint16 particle_id         # [index]; 65535 when a fixed controller was evaluated
uint32 iteration           # PSO iteration [count]
uint8 KIND_NEW = 0
uint8 KIND_BEST = 1
uint8 KIND_FIXED = 2
uint8 kind
float64 performance        # [dimensionless, 0..1]
float64 duration           # evaluated time [s]
uint32 steps               # control steps scored [count]
float64[] weights          # the 24 ANN weights evaluated [dimensionless]
