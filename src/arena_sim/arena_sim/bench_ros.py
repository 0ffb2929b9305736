"""ROS 2 lockstep throughput benchmark: arena_sim with 10 robots, each answered by its own
echo-robot OS process (arena_sim.echo_robot), all on a private ROS_DOMAIN_ID with
ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, echo robot r on CPU r mod N as scripts/run places its
robots (--no-pin-robots: where the OS puts them).  Subscribes /clock for ``--seconds`` wall
seconds after the lockstep has started, kills every process it started (process groups) and
prints as its LAST line exactly ``ros_realtime_factor: <value> x`` (sim seconds per wall second).

    python -m arena_sim.bench_ros [--seconds 20] [--robots 10]
"""
from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import time

from dpso_common import cpus
from dpso_common.config import ROBOTS


def _child_env(domain):
    env = dict(os.environ)
    env['ROS_DOMAIN_ID'] = str(domain)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    env['PYTHONUNBUFFERED'] = '1'
    return env


def _stop(procs, grace=3.0):
    for p in procs:
        if p.poll() is None:
            try:
                os.killpg(p.pid, signal.SIGINT)
            except ProcessLookupError:
                pass
    deadline = time.monotonic() + grace
    for p in procs:
        try:
            p.wait(timeout=max(0.1, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            pass
    for p in procs:
        try:
            os.killpg(p.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        try:
            p.wait(timeout=2)
        except subprocess.TimeoutExpired:
            pass


def run(seconds=20.0, robots=ROBOTS.default, seed=0, startup_wait=60.0, domain=None, log_dir=None,
        pin_robots=True):
    if domain is None:
        domain = int(os.environ.get('DPSO_BENCH_DOMAIN_ID', 1 + (os.getpid() * 13 + 57) % 100))
    env = _child_env(domain)
    # The bench's own node joins the same private domain.
    os.environ['ROS_DOMAIN_ID'] = env['ROS_DOMAIN_ID']
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'

    import rclpy
    from rclpy.qos import QoSProfile, QoSReliabilityPolicy
    from rosgraph_msgs.msg import Clock

    procs = []

    def start(args, name, cpu=None):
        out = open(os.path.join(log_dir, name + '.log'), 'w') if log_dir else subprocess.DEVNULL
        procs.append(subprocess.Popen(args, env=env, stdout=out, stderr=subprocess.STDOUT,
                                      start_new_session=True))
        if cpu is not None:         # as scripts/run places its robots (dpso_common.cpus)
            cpus.pin(procs[-1].pid, [cpu])

    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    samples = []          # (wall, sim) of every /clock received
    try:
        node = rclpy.create_node('bench_ros', context=ctx)
        node.create_subscription(
            Clock, '/clock',
            lambda m: samples.append((time.monotonic(), m.clock.sec + 1e-9 * m.clock.nanosec)),
            QoSProfile(depth=10, reliability=QoSReliabilityPolicy.BEST_EFFORT))
        ex = make_executor_for(ctx)
        ex.add_node(node)
        start([sys.executable, '-m', 'arena_sim.sim_node', '--ros-args',
               '-p', f'robots:={robots}', '-p', f'seed:={seed}', '-p', 'mode:=lockstep',
               '-p', f'startup_timeout:={startup_wait}'], 'arena_sim')
        for i in range(robots):
            start([sys.executable, '-m', 'arena_sim.echo_robot', '--ros-args',
                   '-p', f'robot_id:={i}'], f'echo_robot_{i}',
                  cpus.robot_cpu(i) if pin_robots else None)

        def spin_for(dt, until=None):
            end = time.monotonic() + dt
            while time.monotonic() < end and (until is None or not until()):
                ex.spin_once(timeout_sec=0.1)   # blocks in the middleware; returns on work

        # Started = sim time past 0 (every robot answered step 0).
        spin_for(startup_wait + 30.0, until=lambda: samples and samples[-1][1] > 0.0)
        if not samples or samples[-1][1] <= 0.0:
            raise RuntimeError('lockstep never started (no /clock beyond 0)')
        spin_for(0.5)                               # skip start-up transients
        i0 = len(samples) - 1
        cpu0 = [cpu_seconds(p.pid) for p in procs]
        spin_for(seconds)
        cpu1 = [cpu_seconds(p.pid) for p in procs]
        w0, s0 = samples[i0]
        w1, s1 = samples[-1]
        steps = max(len(samples) - 1 - i0, 1)
        cpu = [(b - a) / steps for a, b in zip(cpu0, cpu1)]
        return {'sim_s': s1 - s0, 'wall_s': w1 - w0, 'steps': steps,
                'rtf': (s1 - s0) / max(w1 - w0, 1e-9), 'domain': domain, 'robots': robots,
                'sim_cpu_per_step': cpu[0], 'robot_cpu_per_step': sum(cpu[1:]) / robots}
    finally:
        _stop(procs)
        rclpy.try_shutdown(context=ctx)


def cpu_seconds(pid):
    """User + system CPU time of a process [s] (0 when it is gone)."""
    try:
        with open(f'/proc/{pid}/stat') as f:
            fields = f.read().rpartition(')')[2].split()
    except OSError:
        return 0.0
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def make_executor_for(ctx):
    try:
        from rclpy.experimental import EventsExecutor
        return EventsExecutor(context=ctx)
    except Exception:  # noqa: BLE001
        from rclpy.executors import SingleThreadedExecutor
        return SingleThreadedExecutor(context=ctx)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--seconds', type=float, default=20.0, help='wall s measured after startup')
    ap.add_argument('--robots', type=int, default=ROBOTS.default)
    ap.add_argument('--seed', type=int, default=0)
    ap.add_argument('--log-dir', default=None, help='write each child process log here')
    ap.add_argument('--pin-robots', action=argparse.BooleanOptionalAction, default=True,
                    help='echo robot r on CPU r mod N, as scripts/run places its robots')
    a = ap.parse_args(argv)
    r = run(a.seconds, a.robots, a.seed, log_dir=a.log_dir, pin_robots=a.pin_robots)
    print(f"robots: {r['robots']} (+{r['robots']} echo-robot processes), domain {r['domain']}")
    print(f"steps: {r['steps']}  sim_s: {r['sim_s']:.3f}  wall_s: {r['wall_s']:.3f}")
    print(f"steps_per_second: {r['steps'] / max(r['wall_s'], 1e-9):.1f}")
    print(f"cpu_per_step: simulator {1e3 * r['sim_cpu_per_step']:.2f} ms, "
          f"each robot {1e3 * r['robot_cpu_per_step']:.2f} ms "
          f"(load average {os.getloadavg()[0]:.1f})")
    print(f"ros_realtime_factor: {r['rtf']:.3f} x")


if __name__ == '__main__':
    main()
