# One finished evaluation, published by the robot that ran it (for logging and monitoring).
#
# header.stamp: time at which the evaluation ended.
std_msgs/Header header

uint16 robot_id            # [index, 0-based]
uint16 particle_id         # [index]; 65535 when a fixed controller was evaluated
uint32 iteration           # PSO iteration [count]
uint8 KIND_NEW = 0         # a particle's new position
uint8 KIND_BEST = 1        # re-evaluation of its personal best
uint8 KIND_FIXED = 2       # a fixed controller (final protocol's tests)
uint8 KIND_SELECT = 3      # a candidate of the final selection (its personal best)
uint8 kind
float64 performance        # [dimensionless, 0..1]
float64 duration           # evaluated time [s]
uint32 steps               # control steps scored [count]
float64[24] weights        # the 24 ANN weights evaluated [dimensionless]

# Signature (docs/SECURITY.md): Ed25519 by the sender's key over the run nonce, the sender,
# the sequence and every field above but header.frame_id (dpso_robot/signing.py).
uint64 sequence            # sender's counter for this message type, strictly increasing [count]
uint8[64] signature        # Ed25519 signature; all zero = unsigned [bytes]
