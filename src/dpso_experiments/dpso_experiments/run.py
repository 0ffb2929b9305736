"""scripts/run: a distributed learning run, one OS process per robot, plus the simulator and the
relative-positioning emulator; then (unless --skip-final) the paper's end protocol.

Writes to --out: summary.json, evaluations.csv, history.csv, learning_curve.png, diversity.png,
trajectories.png, arena.gif, logs/<process>.log, state/ (each robot's checkpoints and evaluation
log); with --record, bag/ (the run's topics).
Exit codes: 0 done, 2 bad arguments, 3 a child process failed, 4 timed out, 130 interrupted.
"""
import argparse
import os
import random
import sys
import time

import yaml

from dpso_common.config import ConfigError

from .run_nodes import DDS_PROFILES, run_dds_profile, run_participants, set_aside_earlier_run
from .spec import SPEC, check

class _Parser(argparse.ArgumentParser):
    def error(self, message):               # one line, exit code 2 (not argparse's usage)
        raise ConfigError(message)


def _parser():
    ap = _Parser(prog='scripts/run', description=__doc__,
                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--config', help='YAML file with any of the keys below (a flag is its key '
                    'with dashes; flags win)')
    for p in SPEC:
        if p.type is bool:
            ap.add_argument(p.flag, action=argparse.BooleanOptionalAction, default=None,
                            help=p.describe())
        else:
            metavar = '{' + ','.join(p.choices) + '}' if p.choices else p.name.upper()
            ap.add_argument(p.flag, metavar=metavar, help=p.describe())
    return ap


def _load_yaml(path):
    try:
        with open(path) as f:
            loaded = yaml.safe_load(f)
    except OSError as e:
        raise ConfigError(f'--config {path}: {e.strerror}') from None
    except yaml.YAMLError as e:
        raise ConfigError(f'--config {path}: not YAML: ' + ' '.join(str(e).split())) from None
    return SPEC.coerce({} if loaded is None else loaded, source=path)


def options(argv=None):
    """The run's options (a dict, every key of SPEC): defaults, then --config's keys, then the
    flags, each checked against its Param; ConfigError (one line) when one does not fit."""
    a = vars(_parser().parse_args(argv))
    opts = SPEC.defaults()
    path = a.pop('config')
    if path:
        opts.update(_load_yaml(path))
    for p in SPEC:
        given = a[p.name]
        if given is None:
            continue
        try:
            opts[p.name] = given if p.type is bool else p.parse(given)
        except ConfigError as e:
            raise ConfigError(f'{p.flag}{str(e)[len(p.name):]}') from None
    check(opts)
    return opts


def parse_args(argv=None):
    """options() as a Namespace; a bad option: its one-line message on stderr, exit code 2."""
    try:
        return argparse.Namespace(**options(argv))
    except ConfigError as e:
        print(f'scripts/run: error: {e}', file=sys.stderr)
        sys.exit(2)


def ros_env(opts):
    """The children's environment: this one, with a random ROS_DOMAIN_ID, localhost discovery
    and the Fast DDS profile for its discovery range (run_nodes.run_dds_profile, written to
    OUT with localhost discovery), each unless set already."""
    env = dict(os.environ)
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    env.setdefault('ROS_DOMAIN_ID', str(random.SystemRandom().randint(1, 100)))
    if DDS_PROFILES not in env:
        env[DDS_PROFILES] = run_dds_profile(env['ROS_AUTOMATIC_DISCOVERY_RANGE'],
                                            env['ROS_DOMAIN_ID'],
                                            run_participants(vars(opts)), opts.out)
    env['PYTHONUNBUFFERED'] = '1'
    return env


INVOKED = 'DPSO_RUN_INVOKED'     # scripts/run sets it: the epoch time [s] it was invoked at


def invoked_at():
    """time.monotonic() at which the run was asked for: scripts/run's invocation (INVOKED,
    when it is this run's: under a minute old), else this process's start. Start-up
    (summary.json startup_seconds) and wall times count from there."""
    now, mono = time.time(), time.monotonic()
    try:
        age = now - float(os.environ.pop(INVOKED))
        if 0.0 <= age < 60.0:
            return mono - age
    except (KeyError, ValueError):
        pass
    try:
        with open('/proc/self/stat') as f:
            ticks = int(f.read().rsplit(')', 1)[1].split()[19])     # field 22: starttime
        age = time.clock_gettime(time.CLOCK_BOOTTIME) - ticks / os.sysconf('SC_CLK_TCK')
        return mono - max(age, 0.0)
    except (OSError, ValueError, IndexError, AttributeError):
        return mono


def start_fork_server(opts, env):
    """The nodes' fork server (forkserver.py; --fork-server, not with --prefix), or None."""
    if not opts.fork_server or opts.prefix:
        return None
    from .forkserver import ForkServer
    from .processes import NODES, executable
    logs = os.path.join(opts.out, 'logs')
    os.makedirs(logs, exist_ok=True)
    try:
        return ForkServer(env, [executable(p, e) for p, e in NODES],
                          os.path.join(logs, 'forkserver.log'))
    except OSError as e:                 # no subreaper (not Linux): fresh interpreters
        print(f'fork server not started ({e}): every node starts a fresh interpreter',
              file=sys.stderr)
        return None


def main(argv=None):
    wall0 = invoked_at()
    opts = parse_args(argv)
    from .shm import clean_stale_fastdds_shm
    clean_stale_fastdds_shm()         # left by processes killed in earlier runs
    try:
        moved = set_aside_earlier_run(opts.out)
    except OSError as e:
        print(f'scripts/run: error: {opts.out} holds an earlier run that cannot be moved aside '
              f'({e}): choose another --out', file=sys.stderr)
        sys.exit(2)
    env = ros_env(opts)               # its Fast DDS profile goes to OUT, once it is free
    os.environ.update({k: env[k] for k in ('ROS_AUTOMATIC_DISCOVERY_RANGE', 'ROS_DOMAIN_ID',
                                           DDS_PROFILES)})
    if moved:
        print(f'{opts.out} held an earlier run: moved to {moved}', flush=True)
    forks = start_fork_server(opts, env)      # it imports while this process does
    from .swarm_run import SwarmRun   # imports rclpy: after the environment is set
    run = SwarmRun(opts, env, wall0, forks)
    code = run.execute()
    sys.exit(code)


if __name__ == '__main__':
    main()
