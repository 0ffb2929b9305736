"""A robot's random reposition (shuffle 'reposition') is never skipped: it answers the step that
starts the shuffle only once the simulator has taken its request, also when the simulator's
service was not there yet when the shuffle began. (It used to be skipped then, silently: with
30 robot processes starting on two cores, some robots had not discovered the service by their
first shuffle, and the run differed from the engine's for its seed while its lockstep counted
as held.)"""
import json
import sys

STEPS = 16          # the first evaluation ends, and its shuffle starts, at step 10


def test_the_step_that_starts_a_shuffle_waits_for_the_late_service(tmp_path, processes):
    out = tmp_path / 'sim.json'
    sim = processes.start_helper('late_service.py', STEPS, out,
                                 log_path=str(tmp_path / 'sim.log'))
    processes.start(
        [sys.executable, '-m', 'dpso_robot.robot_node', '--ros-args', '-r', '__ns:=/robot_0',
         '-p', 'robot_id:=0', '-p', 'robots:=1', '-p', 'particles:=1', '-p', 'iterations:=1',
         '-p', 'eval_seconds:=0.64', '-p', 'shuffle_seconds:=0.32', '-p', 'shuffle:=reposition'],
        log_path=str(tmp_path / 'robot.log'))
    assert sim.wait(timeout=120) == 0, (tmp_path / 'sim.log').read_text()
    r = json.loads(out.read_text())
    log = (tmp_path / 'robot.log').read_text()
    assert len(r['latency']) == STEPS and None not in r['latency'], (r, log)
    # the shuffle's first step waited for the service, which was then asked before that step
    # was answered, once (the repeats of its reading meanwhile were not answered either)
    assert r['service_at'] == 10, (r, log)
    assert r['requests'] == [dict(step=10, robot_id=0, answered=False)], (r, log)
    assert r['latency'][10] > 1.5
    assert 'randomize_pose is not available (yet)' in log


def test_the_simulator_serves_every_robots_request_of_one_step(ros_env, monkeypatch):
    """All 30 robots ask to be moved at the same step (their shuffles begin together), while the
    simulator is busy and the robots too: every robot gets its answer. The queues used to be
    rclpy's default of 10: at the simulator the other 20 requests were dropped unseen, and at
    each robot (rmw_fastrtps sends every response to every client) its own response could be
    overwritten by the others'; those robots were served only at the lockstep's reminders 0.5
    and 1 s later (a 30-robot run lost about a second at each evaluation's end)."""
    import time

    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from arena_sim.sim_node import ArenaSim
    from dpso_common import qos
    from dpso_interfaces.srv import RandomizePose
    for k in ('ROS_DOMAIN_ID', 'ROS_AUTOMATIC_DISCOVERY_RANGE'):
        monkeypatch.setenv(k, ros_env[k])
    n = 30
    rclpy.init(args=['--ros-args', '-p', f'robots:={n}'])
    try:
        sim = ArenaSim()
        robots = rclpy.create_node('robots')
        clients = [robots.create_client(RandomizePose, '/arena_sim/randomize_pose',
                                        qos_profile=qos.services(n)) for _ in range(n)]
        deadline = time.monotonic() + 20
        while not all(c.service_is_ready() for c in clients) and time.monotonic() < deadline:
            time.sleep(0.05)
        futures = [c.call_async(RandomizePose.Request(robot_id=i))
                   for i, c in enumerate(clients)]
        time.sleep(0.5)        # every request reaches the simulator; nobody spins yet
        ex = SingleThreadedExecutor()
        ex.add_node(sim)
        ex.add_node(robots)
        deadline = time.monotonic() + 5
        while not all(f.done() for f in futures) and time.monotonic() < deadline:
            ex.spin_once(timeout_sec=0.05)
        served = [i for i, f in enumerate(futures) if f.done() and f.result().success]
        assert served == list(range(n))
        assert sim.pending_teleports == set(range(n))
        ex.shutdown()
        robots.destroy_node()
        sim.close()
        sim.destroy_node()
    finally:
        rclpy.try_shutdown()
