# What one robot's learner is doing, for monitoring (`ros2 topic echo /robot_3/learning_status`).
#
# header.stamp: time at which the status was published.
std_msgs/Header header

uint16 robot_id            # [index, 0-based]
uint32 iteration           # current PSO iteration [count; 0 = initial evaluation]
uint32 iterations_total    # iterations planned after the initial one [count]

uint8 PHASE_WAITING = 0    # waiting for sensor data (driver or simulator silent)
uint8 PHASE_EVALUATING = 1 # running a candidate controller and scoring it
uint8 PHASE_SHUFFLING = 2  # 3 s shuffle between evaluations
uint8 PHASE_EXCHANGING = 3 # shuffle window at the end of an iteration: bests are exchanged
uint8 PHASE_SELECTING = 4  # final selection: candidates evaluated repeatedly
uint8 PHASE_TESTING = 5    # evaluating a fixed controller (final protocol)
uint8 PHASE_DONE = 6
uint8 phase

uint16 particle_id         # particle under evaluation [index]
uint8 KIND_NEW = 0         # the particle's new position
uint8 KIND_BEST = 1        # re-evaluation of its personal best
uint8 KIND_FIXED = 2       # a fixed controller (final protocol's tests)
uint8 KIND_SELECT = 3      # a candidate of the final selection (its personal best)
uint8 evaluation_kind
float32 elapsed            # time into the current phase [s]
float32 current_performance  # performance of the evaluation so far [dimensionless, 0..1]
float32 best_performance     # best averaged performance among the robot's particles [0..1]
uint32 best_evaluations      # evaluations in that average [count]
uint16[] neighbours          # particles in the neighbourhood used at the last move [index]
uint32 rejected_messages     # incoming messages rejected so far [count]

# Signature (docs/SECURITY.md): Ed25519 by the sender's key over the run nonce, the sender,
# the sequence and every field above but header.frame_id (dpso_robot/signing.py).
uint64 sequence            # sender's counter for this message type, strictly increasing [count]
uint8[64] signature        # Ed25519 signature; all zero = unsigned [bytes]
