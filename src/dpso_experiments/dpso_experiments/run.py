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

import yaml

from dpso_common.config import ConfigError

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


def ros_env():
    env = dict(os.environ)
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    env.setdefault('ROS_DOMAIN_ID', str(random.SystemRandom().randint(1, 100)))
    env['PYTHONUNBUFFERED'] = '1'
    return env


def main(argv=None):
    opts = parse_args(argv)
    env = ros_env()
    os.environ.update({k: env[k] for k in ('ROS_AUTOMATIC_DISCOVERY_RANGE', 'ROS_DOMAIN_ID')})
    from .shm import clean_stale_fastdds_shm
    clean_stale_fastdds_shm()         # left by processes killed in earlier runs
    from .swarm_run import SwarmRun   # imports rclpy: after the environment is set
    run = SwarmRun(opts, env)
    code = run.execute()
    sys.exit(code)


if __name__ == '__main__':
    main()
