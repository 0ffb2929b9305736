"""scripts/run --continuous: the orchestrator's side of the changing arena (ROS glue).

It asks the simulator (/arena_sim/set_obstacles) for every change of the plan, each to land
after the step continuous.landing_steps names (the engine's step: in lockstep the run is the
engine's), and hears on /arena_sim/obstacles (latched) when each did.

A restarted simulator starts again at sim time 0 with no post and waits for as many requests
as the plan has changes. It gets all of them again once it is up (its empty arena on
/arena_sim/obstacles says so): those landed before at once, in order, so the last one stands;
those to come as much later as planned from where the simulator before stopped. A request
that gets no answer within RESEND_S (sent to the dead simulator, whose service can look alive
until discovery drops it) is sent again."""
import time

import numpy as np
from tqdm import tqdm

from dpso_common import qos
from dpso_common.khepera import CONTROL_DT
from dpso_interfaces.msg import Obstacles
from dpso_interfaces.srv import SetObstacles

from . import continuous, run_nodes

RESEND_S = 3.0          # [s] wall time to wait for an answer before asking again


class RefusedChange(RuntimeError):
    """The simulator refused a change of the plan."""


class ArenaChangeRequests:

    def __init__(self, node, opts, plan, changes):
        """node: the orchestrator's rclpy node; opts: the run's options (dict); plan:
        {iteration: posts (M, 3)}; changes: the list the landed changes are appended to."""
        self.o, self.plan, self.changes = opts, plan, changes
        self.client = node.create_client(SetObstacles, '/arena_sim/set_obstacles')
        node.create_subscription(Obstacles, '/arena_sim/obstacles', self.on_obstacles,
                                 qos.OBSTACLES)
        self.calls = {}             # iteration -> (future, wall time sent)
        self.sim_up = True          # the first simulator: its service is enough
        self.offset = 0.0           # [s] sim time of the run at the current simulator's start

    def simulator_restarted(self, last_stamp):
        """The simulator died and starts again; last_stamp [s]: the last sim time heard from
        it (in its own time base)."""
        self.calls, self.sim_up = {}, False
        self.offset += last_stamp

    def tick(self):
        """Send what is due; raise RefusedChange when the simulator refused a change."""
        now = time.monotonic()
        for j, (fut, sent) in list(self.calls.items()):
            if fut.done() and not fut.result().success:
                raise RefusedChange(f'arena_sim refused the obstacles of iteration {j}: '
                                    f'{fut.result().message}')
            if not fut.done() and now - sent > RESEND_S:
                self.client.remove_pending_request(fut)
                self.calls[j] = (self._send(j), now)
        if self.calls or not self.sim_up or not self.client.service_is_ready():
            return
        self.calls = {j: (self._send(j), now) for j in sorted(self.plan)}

    def _send(self, j):
        o, layout = self.o, self.plan[j]
        from .engine import DT_NS, start_readings       # (pymunk: only when asked)
        starts = start_readings(run_nodes.start_offsets(o, o['robots']) or [0.0] * o['robots'])
        steps = continuous.landing_steps(self.plan, o['particles'] // o['robots'],
                                         o['eval_seconds'], o['shuffle_seconds'], CONTROL_DT,
                                         starts)
        req = SetObstacles.Request(x=[float(v) for v in layout[:, 0]],
                                   y=[float(v) for v in layout[:, 1]],
                                   radius=[float(v) for v in layout[:, 2]])
        at = max(steps[j] * DT_NS - round(self.offset * 1e9), 0)
        req.stamp.sec, req.stamp.nanosec = divmod(at, 1_000_000_000)
        return self.client.call_async(req)

    def on_obstacles(self, m):
        """A change landed, or a (re)started simulator's empty arena."""
        layout = np.column_stack([np.array(m.x), np.array(m.y), np.array(m.radius)])
        if not len(layout):
            self.sim_up = True
            return
        j = next((j for j, lay in self.plan.items() if lay.shape == layout.shape and
                  np.array_equal(lay, layout)), None)
        if j is None or any(c['iteration'] == j for c in self.changes):
            return                      # not of the plan, or landed again after a restart
        t = m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 + self.offset
        self.changes.append(continuous.change_row(j, t, layout, m.displaced))
        what = 'appeared' if j == min(self.plan) else 'moved'
        tqdm.write(f'iteration {j}: obstacles {what} (sim time {t:.3f} s)')
