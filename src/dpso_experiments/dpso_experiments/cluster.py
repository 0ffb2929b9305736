"""Campaign batches on an existing Dask distributed cluster (scripts/experiment --cluster).

The batches are campaign._task, as in the local process pool; the workers write the run files
themselves, so OUT must be on a filesystem every worker sees (the same machine or a shared
mount), and the workers must run this project's code (start them with scripts/dask-worker).
`distributed` is imported only here, so the default local path never needs it."""
import collections
import hashlib
import os
import signal
import uuid

CONNECT_SECONDS = 5.0       # the scheduler must answer within this
WORKER_WAIT_SECONDS = 20.0  # and have a worker within this
PACKAGES = ('dpso_experiments', 'dpso_robot', 'arena_sim', 'relpos_emulator', 'dpso_common')
LIBRARIES = ('numpy', 'scipy', 'pymunk')


class ClusterError(Exception):
    """The cluster cannot run this campaign: one line saying why."""


def code_fingerprint():
    """What makes a run's numbers: the sources of the project's packages and library versions."""
    import importlib
    h = hashlib.sha1()
    for name in PACKAGES:
        root = os.path.dirname(importlib.import_module(name).__file__)
        paths = sorted(os.path.relpath(os.path.join(d, f), root)
                       for d, _, files in os.walk(root) for f in files if f.endswith('.py'))
        for p in paths:
            h.update(f'{name}/{p}'.encode())
            with open(os.path.join(root, p), 'rb') as fh:
                h.update(fh.read())
    from importlib.metadata import version
    for name in LIBRARIES:
        h.update(f'{name}={version(name)}'.encode())
    return h.hexdigest()[:16]


def _probe(probe_path, token):
    """Run on every worker: its code fingerprint, and whether it sees and can write OUT."""
    try:
        with open(probe_path) as f:
            sees = f.read() == token
    except OSError:
        sees = False
    writable = os.access(os.path.dirname(probe_path), os.W_OK)
    return code_fingerprint(), sees, writable


def connect(address, out):
    """A distributed.Client on `address` whose workers run this code and see OUT; raises
    ClusterError otherwise."""
    try:
        from distributed import Client
        from distributed.comm import resolve_address
    except ImportError:
        raise ClusterError('--cluster needs the Python package distributed '
                           '(requirements-py.txt)') from None
    try:             # first, so that no half-made Client is left to hang at exit
        resolve_address(address)
    except Exception as e:
        raise ClusterError(f'bad Dask scheduler address {address} (expected like '
                           f'tcp://host:8786): {_line(e)}') from None
    try:
        client = Client(address, timeout=CONNECT_SECONDS, set_as_default=False)
    except Exception as e:          # refused, timed out, not a scheduler, ...
        raise ClusterError(f'cannot reach the Dask scheduler at {address}: {_line(e)}') from None
    try:
        _check_workers(client, address, os.path.abspath(out))
    except BaseException:
        client.close()
        raise
    return client


def _line(e):
    return (str(e).strip().splitlines() or [type(e).__name__])[0]


def _check_workers(client, address, out):
    hint = f'start workers with scripts/dask-worker {address}'
    try:
        client.wait_for_workers(1, timeout=WORKER_WAIT_SECONDS)
    except Exception:
        raise ClusterError(f'no worker joined the scheduler at {address} within '
                           f'{WORKER_WAIT_SECONDS:g} s: {hint}') from None
    token = uuid.uuid4().hex
    probe = os.path.join(out, f'.cluster-probe-{token}')
    with open(probe, 'w') as f:
        f.write(token)
    try:
        answers = client.run(_probe, probe, token, on_error='return')
    finally:
        os.unlink(probe)
    mine = code_fingerprint()
    names = {w: i.get('name', w) for w, i in client.scheduler_info()['workers'].items()}
    for address_, a in sorted(answers.items()):
        worker = names.get(address_, address_)
        if isinstance(a, BaseException):
            raise ClusterError(f'worker {worker} cannot run the project\'s code ({_line(a)}): '
                               f'{hint}')
        theirs, sees, writable = a
        if theirs != mine:
            raise ClusterError(f'worker {worker} runs other code than this checkout '
                               f'(fingerprint {theirs}, here {mine}): {hint} from this checkout')
        if not (sees and writable):
            raise ClusterError(f'worker {worker} cannot {"write" if sees else "see"} {out}: '
                               'OUT must be on a filesystem every worker sees')


def _on_worker(task):
    """campaign._task on a worker; also says which worker ran it."""
    from distributed import get_worker
    from . import campaign
    return campaign._task(task), get_worker().name


def _raise_interrupt(*_):
    raise KeyboardInterrupt


def run_tasks(client, tasks, finished):
    """Submit the campaign's batches in their order; finished(condition, seeds) as each ends;
    returns a line saying which workers ran how many runs.
    Ctrl-C / SIGTERM cancel what has not run (a batch already running on a worker completes and
    writes its files there) and re-raise KeyboardInterrupt."""
    from distributed import as_completed
    tag = uuid.uuid4().hex[:8]
    n = len(tasks)
    old = signal.signal(signal.SIGTERM, _raise_interrupt)
    futs = []
    try:
        for i, t in enumerate(tasks):
            c, seeds, opts, paths = t
            t = (c, seeds, opts, [os.path.abspath(p) for p in paths])   # workers' cwd differs
            futs.append(client.submit(_on_worker, t, priority=n - i, pure=False,
                                      key=f'dpso-{c}-{seeds[0]}-{seeds[-1]}-{tag}'))
        by_worker = collections.Counter()
        for f in as_completed(futs, loop=client.loop):
            (c, ss), worker = f.result()
            by_worker[str(worker)] += len(ss)
            finished(c, ss)
    except BaseException:         # Ctrl-C, SIGTERM or a failed batch: nothing more is run
        client.cancel(futs)
        raise
    finally:
        signal.signal(signal.SIGTERM, old)
    return (f'ran on {len(by_worker)} worker(s): '
            + ', '.join(f'{w}: {k} run(s)' for w, k in sorted(by_worker.items())))
