"""arena_sim's /arena_sim/set_obstacles over real DDS: the posts land after the step the
request names (/arena_sim/obstacles says when) and the robot's IR sensors see them from the
next step on, a post placed on a robot moves the robot out, and a bad request changes
nothing."""
import math

import numpy as np

from dpso_common.khepera import BODY_RADIUS, DS_HEADINGS_DEG
from test_sim_node import DT_NS, Agent, log, ns, start_sim

HEAD = np.deg2rad(DS_HEADINGS_DEG)


class IrAgent(Agent):
    """The echo agent, also keeping every reading of robot 0 by stamp."""

    def __init__(self, *a, **kw):
        super().__init__(*a, **kw)
        from dpso_interfaces.msg import IrProximity, Obstacles
        from dpso_interfaces.srv import SetObstacles
        from rclpy.qos import (QoSDurabilityPolicy, QoSProfile, QoSReliabilityPolicy,
                               qos_profile_sensor_data)
        self.readings, self.landed = {}, []
        self.node.create_subscription(Obstacles, '/arena_sim/obstacles', self.landed.append,
                                      QoSProfile(depth=10,
                                                 reliability=QoSReliabilityPolicy.RELIABLE,
                                                 durability=QoSDurabilityPolicy.TRANSIENT_LOCAL))
        self.node.create_subscription(IrProximity, 'robot_0/ir_proximity', lambda m: self.readings.
                                      __setitem__(ns(m.header.stamp), np.array(m.proximity)),
                                      qos_profile_sensor_data)
        self.obstacles = self.node.create_client(SetObstacles, '/arena_sim/set_obstacles')
        self.SetObstacles = SetObstacles

    def post(self, x, y, r, after_ns=0):
        req = self.SetObstacles.Request(x=list(x), y=list(y), radius=list(r))
        req.stamp.sec, req.stamp.nanosec = divmod(after_ns, 1_000_000_000)
        return req

    def landing(self, count):
        """The count-th message of /arena_sim/obstacles (0: the start-up one, no post)."""
        self.wait(lambda: len(self.landed) > count, 10, f'obstacles message {count}')
        return self.landed[count]

    def reading_after(self, stamp_ns, timeout=10.0):
        self.wait(lambda: any(k >= stamp_ns for k in list(self.readings)), timeout,
                  'a reading after the change')
        return self.readings[min(k for k in list(self.readings) if k >= stamp_ns)]


def test_set_obstacles_changes_what_the_robot_senses(processes, tmp_path, ros_env, monkeypatch):
    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    sim = start_sim(processes, tmp_path, robots=1, seed=3, step_timeout=2.0)
    a = IrAgent(1, int(ros_env['ROS_DOMAIN_ID']), linear=0.0)     # the robot stands still
    try:
        a.wait(lambda: len(a.poses) > 5 and a.poses[-1][1] > 0, 20, 'lockstep to run')
        _, _, x, y, th, _ = a.poses[-1]
        x, y, th = float(x[0]), float(y[0]), float(th[0])
        r, d = 0.1, 0.03                  # a post 3 cm in front of the sensor that has room
        for k in (3, 4, 2, 5, 1, 6, 0, 7, 8):
            cx = x + (BODY_RADIUS + d + r) * math.cos(th + HEAD[k])
            cy = y + (BODY_RADIUS + d + r) * math.sin(th + HEAD[k])
            if 0.3 < cx < 2.7 and 0.3 < cy < 2.7:
                break
        assert len(a.landing(0).x) == 0                     # the empty arena at start-up
        after = a.poses[-1][1] + 20 * DT_NS                 # a step still to come
        res = a.call(a.obstacles, a.post([cx], [cy], [r], after))
        assert res.success, res.message
        m = a.landing(1)
        assert ns(m.header.stamp) >= after and list(m.displaced) == []
        assert (list(m.x), list(m.y), list(m.radius)) == ([cx], [cy], [r])
        before = a.reading_after(ns(m.header.stamp))[k]     # the readings of the landing step
        got = a.reading_after(ns(m.header.stamp) + DT_NS)[k]
        assert before < 0.06 and abs(got - (1 - d / 0.1)) <= 0.05 * d / 0.1 + 1e-4, (before, got)

        # bad requests: refused with a reason, the post stays
        for req, why in ((a.post([1.0, 2.0], [1.0], [0.1]), 'one entry per post'),
                         (a.post([1.0], [1.0], [-0.1]), 'radius'),
                         (a.post([0.05], [1.0], [0.1]), 'inside'),
                         (a.post([math.inf], [1.0], [0.1]), 'finite')):
            res = a.call(a.obstacles, req)
            assert not res.success and why in res.message, res.message
        t = a.clock[-1][1]
        assert a.reading_after(t + 2 * DT_NS)[k] > 0.6 and len(a.landed) == 2

        # a post placed on the robot (at once: a stamp in the past) moves it out
        res = a.call(a.obstacles, a.post([x], [y], [0.2]))
        assert res.success, res.message
        m = a.landing(2)
        assert list(m.displaced) == [0]
        p = a.pose_at(ns(m.header.stamp) + DT_NS)
        assert math.hypot(p[2][0] - x, p[3][0] - y) >= 0.2 + 0.06

        # an empty request clears the arena: the sensor sees nothing of it again
        res = a.call(a.obstacles, a.post([], [], []))
        assert res.success and len(a.landing(3).x) == 0
        assert sim.poll() is None, log(tmp_path)
    finally:
        a.close()
