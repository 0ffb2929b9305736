"""The fork server (dpso_experiments.forkserver): a forked child is a process of its own, as a
fresh interpreter would be (its argv, exit code, log, session and process group from the moment
the run learns its pid, environment, the CPUs it was given, for every thread it starts), the run
reaps it, and what cannot be forked starts as before. The run's side runs in a subprocess: it makes that process a child subreaper, which the
test process must not become."""
import json
import os
import subprocess
import sys
import textwrap

KID = '''
import os, sys, time
def main():
    print('argv', sys.argv[1:], flush=True)
    print('to stderr', file=sys.stderr, flush=True)
    if sys.argv[1] == 'sleep':
        time.sleep(60)
    if sys.argv[1] == 'thread':                # a thread started once the node runs
        import threading
        threading.Thread(target=time.sleep, args=(60,), daemon=True).start()
        time.sleep(60)
    return int(sys.argv[1])
'''
SCRIPT = '#!{py}\nimport re\nimport sys\nfrom kid import main\nif __name__ == "__main__":\n' \
         '    sys.exit(main())\n'
DRIVER = '''
import json, os, signal, sys, time
from dpso_experiments.forkserver import ForkServer, Forked
from dpso_experiments.processes import ProcessGroup
exe, logs = sys.argv[1], sys.argv[2]
env = dict(os.environ, KID_MARK='forked')
forks = ForkServer(env, [exe], os.path.join(logs, 'forkserver.log'))
group = ProcessGroup(env, logs, forks=forks)
out = {}
c = group.start('seven', [exe, '7'])
out['forked'] = isinstance(c.proc, Forked)
out['own_group'] = os.getpgid(c.proc.pid) == c.proc.pid != os.getpgid(0)
out['seven'] = c.proc.wait(timeout=20)
n = group.start('at_once', [exe, 'sleep'])
group.kill('at_once')                      # at once: its group exists when spawn returns
out['killed_at_once'] = n.proc.wait(timeout=10)
s = group.start('sleeper', [exe, 'sleep'])
time.sleep(0.5)
out['environ'] = open(f'/proc/{s.proc.pid}/environ').read().split('\\0').count('KID_MARK=forked')
out['parent_is_run'] = int(open(f'/proc/{s.proc.pid}/stat').read().rsplit(')', 1)[1].split()[1]) == os.getpid()
cpu = sorted(os.sched_getaffinity(0))[-1]
def affinities(pid):                       # of each of its threads
    return sorted({tuple(sorted(os.sched_getaffinity(int(t)))) for t in os.listdir(f'/proc/{pid}/task')})
t = group.start('pinned', [exe, 'thread'], cpus=[cpu])
out['pinned_forked'] = isinstance(t.proc, Forked)
time.sleep(1.0)
out['pinned'] = affinities(t.proc.pid) == [(cpu,)] and len(os.listdir(f'/proc/{t.proc.pid}/task')) == 2
group.kill('pinned')
forks.close()                              # the server goes; its child stays the run's
out['alive_after_server'] = s.proc.poll() is None
group.kill('sleeper')
out['killed'] = s.proc.wait(timeout=10)
q = group.start('plain_pinned', ['/bin/sh', '-c', 'sleep 60'], cpus=[cpu])
out['plain_pinned'] = affinities(q.proc.pid) == [(cpu,)]
group.kill('plain_pinned')
p = group.start('plain', ['/bin/sh', '-c', 'exit 3'])   # no console script: Popen
out['plain_forked'] = isinstance(p.proc, Forked)
out['plain'] = p.proc.wait(timeout=10)
print(json.dumps(out))
'''


def test_a_forked_child_is_a_process_of_its_own(tmp_path, ros_env):
    (tmp_path / 'kid.py').write_text(KID)
    exe = tmp_path / 'kid'
    exe.write_text(SCRIPT.format(py=sys.executable))
    exe.chmod(0o755)
    logs = tmp_path / 'logs'
    logs.mkdir()
    env = dict(ros_env, PYTHONPATH=f'{tmp_path}:{ros_env.get("PYTHONPATH", "")}')
    p = subprocess.run([sys.executable, '-c', textwrap.dedent(DRIVER), str(exe), str(logs)],
                       env=env, capture_output=True, text=True, timeout=60)
    assert p.returncode == 0, p.stderr[-3000:]
    out = json.loads(p.stdout.splitlines()[-1])
    assert out == dict(forked=True, own_group=True, seven=7, environ=1, parent_is_run=True,
                       alive_after_server=True, killed=-9, killed_at_once=-9,
                       pinned=True, pinned_forked=True, plain_pinned=True, plain_forked=False, plain=3), out
    log = (logs / 'seven.log').read_text()
    assert "argv ['7']" in log and 'to stderr' in log       # its own stdout and stderr
    assert 'forkserver' not in log


WARM = '''
import sys, time
import rclpy
from dpso_interfaces.msg import IrProximity
from dpso_robot import robot_node                      # what the server imports for a robot
from dpso_experiments import forkserver
before = IrProximity.__class__._TYPE_SUPPORT is None
t = time.process_time()
ready = forkserver.warm()
print(before, ready, IrProximity.__class__._TYPE_SUPPORT is not None,
      'numpy.random' in sys.modules, rclpy.ok(), time.process_time() - t)
'''


def test_the_server_loads_the_nodes_type_support_before_it_forks(ros_env):
    """warm(): every message class the nodes import has its C type support loaded once, in the
    server (so no child loads it, nor the rosidl parser with it), and nothing of ROS runs there
    (no context: a DDS thread would not survive the fork)."""
    out = subprocess.run([sys.executable, '-c', WARM], env=ros_env, capture_output=True,
                         text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    before, ready, loaded, rng, ok, _cpu = out.stdout.split()
    assert before == 'True' and loaded == 'True'
    assert int(ready) >= 10          # IrProximity, TwistStamped, ParticleBest, ... and rclpy's
    assert rng == 'True' and ok == 'False'


def test_every_installed_module_loads_from_bytecode_written_at_build_time():
    """The workspace's modules have current bytecode (scripts/_env.sh byte-compiles install/
    after each build): with PYTHONDONTWRITEBYTECODE nothing else writes it, and the run and
    the fork server would compile some hundred modules again at every start (0.25 s of CPU
    that start-up waits for)."""
    import importlib.util
    import struct
    install = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))),
                           'install')
    sources = [os.path.join(d, f) for d, _, fs in os.walk(install) for f in fs
               if f.endswith('.py')]
    assert len(sources) > 50, install
    stale = []
    for src in sources:
        try:
            with open(importlib.util.cache_from_source(src), 'rb') as f:
                flags, mtime, size = struct.unpack('<4xIII', f.read(16))
        except OSError:
            stale.append(src)
            continue
        st = os.stat(src)
        if flags or (mtime, size) != (int(st.st_mtime) & 0xFFFFFFFF, st.st_size & 0xFFFFFFFF):
            stale.append(src)
    assert not stale, f'{len(stale)} of {len(sources)} without current bytecode: {stale[:3]}'
