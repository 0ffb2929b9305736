"""A scripts/run --prefix that makes one child's first restart deaf to the simulator:
`python deaf_restart.py STATE_DIR VICTIM NAME CMD...` counts NAME's starts in STATE_DIR and, on
VICTIM's second one, remaps what it reads of the simulator (a robot's IR readings, the
emulator's true poses) to a topic nobody publishes; then it execs CMD (with its own pid, as a
prefix must)."""
import os
import sys

DEAF = {'relpos_emulator': '/arena_sim/true_poses:=/true_poses_nobody_publishes'}


def main():
    state_dir, victim, name, cmd = sys.argv[1], sys.argv[2], sys.argv[3], sys.argv[4:]
    path = os.path.join(state_dir, f'starts_{name}')
    try:
        with open(path) as f:
            starts = int(f.read() or 0)
    except FileNotFoundError:
        starts = 0
    starts += 1
    with open(path, 'w') as f:
        f.write(str(starts))
    if name == victim and starts == 2:
        cmd = cmd + ['-r', DEAF.get(name, 'ir_proximity:=ir_proximity_nobody_publishes')]
    os.execv(cmd[0], cmd)


if __name__ == '__main__':
    main()
