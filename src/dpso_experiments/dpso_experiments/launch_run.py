"""swarm.launch.py's logic: a distributed run under `ros2 launch`, with the nodes and
parameters scripts/run starts (run_nodes.py) and the same OUT (results.py).

Each phase (learning, then the end protocol's test alone and test with the team) starts its
nodes and a results node (results_node.py); when the results node exits 0 its phase is done:
the phase's nodes are stopped and, once all have exited, the next phase starts (its weights:
the final selection in OUT/state/results.json); after the last phase the launch shuts down.
Node parameters: the installed config/<node>.yaml of each package first, the launch
arguments over them. on_child_exit:=restart respawns a node that dies (a robot resumes from its
checkpoint in OUT/state; a simulator's new clock is the results node's new time base, from
OUT/state/restarts.json; counted in summary.json "restarts"), and kills a respawned robot,
simulator or emulator that has not rejoined within rejoin_timeout so that it is respawned again
(rejoin.py; what the results node has heard: OUT/state/heard.json); stop ends the run.
Imports launch and launch_ros: only where they are installed (a ROS 2 Jazzy install)."""
import json
import os
import shlex
import shutil
import signal
import time

from ament_index_python.packages import PackageNotFoundError, get_package_share_directory
from launch import LaunchDescription
from launch.actions import (DeclareLaunchArgument, EmitEvent, LogInfo, OpaqueFunction,
                            RegisterEventHandler, SetEnvironmentVariable, TimerAction)
from launch.event_handlers import OnProcessExit, OnProcessStart
from launch.events import Shutdown, matches_action
from launch.events.process import ShutdownProcess, SignalProcess
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from arena_sim import spec as sim_spec
from dpso_common.config import ConfigError
from dpso_robot.signing import provision_run

from . import run_nodes
from .processes import prefix_argv
from .rejoin import RejoinWatch, robot_of
from .results import RunResults
from .shm import PortReservation, clean_stale_fastdds_shm
from .spec import LAUNCH, check, launch_text

RESPAWN_DELAY = 1.0     # [s] of wall time before a dead node is started again
RECORDER_STOP = 60.0    # [s] the recorder gets to drain its queues and close the bag
RESULTS_STOP = 60.0     # [s] the results node gets for its last writes (pictures)
REJOIN_CHECK = 1.0      # [s] of wall time between looks at who has rejoined
PARAMS_FILES = {'arena_sim': 'arena_sim', 'relpos_emulator': 'relpos_emulator',
                'dpso_robot': 'dpso_robot'}     # package -> its config/<node>.yaml


def arguments():
    """Every launch argument, its default and description from spec.LAUNCH."""
    return [DeclareLaunchArgument(p.name, default_value=launch_text(p.default),
                                  description=p.describe()) for p in LAUNCH]


def values(context):
    """Every argument parsed and checked against its Param and the cross-key rules (a
    ConfigError names the bad one)."""
    o = {p.name: p.parse(LaunchConfiguration(p.name).perform(context)) for p in LAUNCH}
    check(o)
    return o


def params_file(package):
    """The installed config/<node>.yaml of a package ([] where it has none)."""
    try:
        path = os.path.join(get_package_share_directory(package), 'config',
                            PARAMS_FILES[package] + '.yaml')
    except PackageNotFoundError:
        return []
    return [path] if os.path.isfile(path) else []


class LaunchRun:
    def __init__(self, o):
        self.out = os.path.abspath(o['out'])
        given = o['key_dir'] and os.path.abspath(o['key_dir'])
        if given and (given + os.sep).startswith(self.out + os.sep) and \
                run_nodes.holds_run(self.out):
            raise ConfigError(f'key_dir {given} lies in out {self.out}, whose earlier run a new '
                              'run moves aside: keep the keys outside out')
        self.earlier = run_nodes.set_aside_earlier_run(self.out)    # its new path, or None
        os.makedirs(run_nodes.state_dir(self.out), exist_ok=True)
        keys = o['key_dir']
        if not keys:        # signed swarm messages: a key pair per robot and a nonce, new
            keys = run_nodes.key_dir(self.out)
            provision_run(keys, o['robots'])
        self.o = dict(o, out=self.out, key_dir=keys)
        with open(run_nodes.options_path(self.out), 'w') as f:
            json.dump(self.o, f, indent=1)
        RunResults(self.out, self.o).save()    # nothing found yet; the run's start time
        self.spec_of = {}        # node action -> (child name, package, executable, ...)
        self.phase_nodes = []    # the node actions of the phase running now
        self.running = set()     # node actions whose process runs now
        self.stopping = set()    # node actions stopped at the end of their phase
        self.restarts = {}
        self.next_phase = None   # (phase, nodes left to exit) while a phase is ending
        self.ending = False      # the phase running now is being stopped
        self.rejoin = RejoinWatch(o['rejoin_timeout'],
                                  sim_grace=sim_spec.SPEC['startup_timeout'].default)
        self.ports = PortReservation(os.environ.get('ROS_DOMAIN_ID') or 0)   # on respawns

    # --- nodes ---------------------------------------------------------------------------
    def _node(self, spec, respawned=False):
        """A node action from (child name, package, executable, parameters, extra), with the
        handlers that follow its process (a respawned one owes a rejoin once it runs)."""
        name, package, executable, params, kw = spec
        words = prefix_argv(self.o['prefix'], name) if self.o.get('prefix') else []
        r = robot_of(name)
        cpus = run_nodes.robot_cpus(self.o, r) if r is not None else None
        if cpus and shutil.which('taskset'):      # pin_robots: as scripts/run places them
            words = ['taskset', '-c', ','.join(map(str, cpus))] + words
        if words:                     # launch_ros runs it as shell words before the command
            kw = dict(kw, prefix=' '.join(shlex.quote(w) for w in words))
        node = Node(package=package, executable=executable, output='screen',
                    parameters=params_file(package) + [params], **kw)
        self.spec_of[node] = spec
        self.phase_nodes.append(node)
        def started(event, context):
            self.running.add(event.action)
            if respawned:
                self.rejoin.restarted(name, time.monotonic())
        return [RegisterEventHandler(OnProcessStart(target_action=node, on_start=started)),
                RegisterEventHandler(OnProcessExit(target_action=node,
                                                   on_exit=self._child_exited)),
                node]

    def phase(self, phase, weights=None):
        """The actions that start `phase`: its nodes, its results node and their handlers."""
        o, out = self.o, self.out
        specs = []
        if o['sim']:
            specs.append(('arena_sim', 'arena_sim', 'arena_sim',
                          run_nodes.sim_params(o, out, phase), {}))
            if phase == 'learn' and run_nodes.needs_relpos(o):
                specs.append(('relpos_emulator', 'relpos_emulator', 'relpos_emulator',
                              run_nodes.relpos_params(o, out), {}))
        for r in range(run_nodes.phase_robots(o, phase)):
            params = run_nodes.robot_params(o, out, r, phase, o['key_dir'], weights)
            params['use_sim_time'] = o['sim']
            specs.append((f'robot_{r}', 'dpso_robot', 'robot', params,
                          dict(namespace=f'robot_{r}')))
        actions = []
        if phase == 'learn' and o['record']:      # started first: it hears the first words
            actions += self._recorder()
        self.phase_nodes, self.ending = [], False
        for spec in specs:
            actions += self._node(spec)
        results = Node(package='dpso_experiments', executable='results', output='screen',
                       parameters=[{'out': out, 'phase': phase}],
                       sigterm_timeout=str(RESULTS_STOP))
        actions.append(RegisterEventHandler(OnProcessExit(
            target_action=results, on_exit=lambda e, c, p=phase: self._phase_done(e, c, p))))
        return actions + [results]

    def _recorder(self):
        params = run_nodes.recorder_params(self.o, self.out)
        params['bag'] = os.path.abspath(self.o['bag']) if self.o['bag'] else params['bag']
        shutil.rmtree(params['bag'], ignore_errors=True)  # a previous run's are replaced
        shutil.rmtree(params['tap_dir'], ignore_errors=True)
        rec = Node(package='dpso_experiments', executable='recorder', output='screen',
                   parameters=[params], sigterm_timeout=str(RECORDER_STOP))

        def merged(event, context):
            if os.path.exists(os.path.join(params['bag'], 'metadata.yaml')):
                shutil.rmtree(params['tap_dir'], ignore_errors=True)   # merged into the bag
        return [rec, RegisterEventHandler(OnProcessExit(target_action=rec, on_exit=merged))]

    # --- events ----------------------------------------------------------------------------
    def _child_exited(self, event, context):
        """A node's process ended: at its phase's end (the next phase starts once the last
        has gone), asked to (exit code 0: Ctrl-C, SIGTERM), or it died: respawned (restart)
        or the run stops (stop)."""
        node = event.action
        self.running.discard(node)
        if node in self.stopping:
            if self.next_phase is not None:
                phase, left = self.next_phase
                left.discard(node)
                if not left:
                    self.next_phase = None
                    return [OpaqueFunction(function=lambda c: self._start(phase))]
            return None
        if context.is_shutdown or event.returncode == 0:
            return None
        spec, rc = self.spec_of[node], event.returncode
        name = spec[0]
        if self.o['on_child_exit'] == 'restart':
            self.restarts[name] = self.restarts.get(name, 0) + 1
            with open(run_nodes.restarts_path(self.out), 'w') as f:
                json.dump(self.restarts, f)
            what = 'from its checkpoint' if name.startswith('robot_') else \
                'with the same parameters'
            self.phase_nodes.remove(node)
            self.ports.hold_free()      # the dead node's ports: the new one takes others
            return [LogInfo(msg=f'{name} exited with code {rc}: respawning it {what}'),
                    TimerAction(period=RESPAWN_DELAY, actions=[OpaqueFunction(
                        function=lambda c: self._respawn(c, spec))])]
        why = f'{name} exited with code {rc}'
        with open(run_nodes.failure_path(self.out), 'w') as f:
            f.write(why + '\n')
        return [LogInfo(msg=f'{why}: stopping the run (on_child_exit:=stop)'), _failed(why)]

    def _respawn(self, context, spec):
        if context.is_shutdown or self.ending:   # its phase has ended meanwhile
            return None
        return self._node(spec, respawned=True)

    def watch_rejoins(self, context=None):
        """Every REJOIN_CHECK s: a respawned robot, simulator or emulator overdue (rejoin.py)
        is killed, and so respawned again; past its retries the run stops."""
        if context is not None and context.is_shutdown:
            return None
        actions = []
        heard = run_nodes.load_state_file(run_nodes.heard_path(self.out), {})
        now = time.monotonic()
        for name in self.rejoin.overdue(now, heard):
            waited = now - self.rejoin.pending.pop(name)
            node = next((n for n in self.phase_nodes if self.spec_of[n][0] == name and
                         n in self.running), None)
            if node is None:
                continue
            if not self.rejoin.retry(name):
                why = (f'{name} was respawned and has not rejoined the run, '
                       f'{self.rejoin.max_retries} times again either')
                with open(run_nodes.failure_path(self.out), 'w') as f:
                    f.write(why + '\n')
                return [LogInfo(msg=why), _failed(why)]
            with open(run_nodes.rejoin_retries_path(self.out), 'w') as f:
                json.dump(self.rejoin.retries, f)
            actions += [LogInfo(msg=f'{name} has not rejoined the run {waited:.0f} s after its '
                                    f'respawn (rejoin_timeout {self.rejoin.timeout:g} s): '
                                    'killing it, to be respawned again'),
                        EmitEvent(event=SignalProcess(signal_number=signal.SIGKILL,
                                                      process_matcher=matches_action(node)))]
        if self.rejoin.timeout <= 0:
            return actions
        return actions + [TimerAction(period=REJOIN_CHECK, actions=[
            OpaqueFunction(function=self.watch_rejoins)])]

    def _phase_done(self, event, context, phase):
        if context.is_shutdown:
            return None
        order = list(run_nodes.PHASES)
        last = 'learn' if run_nodes.final_select(self.o) == 0 else order[-1]
        done = phase in RunResults(self.out, self.o).done_phases()
        if event.returncode != 0 or not (done or phase == last):
            why = (f'the results node of {phase} exited with code {event.returncode}'
                   if event.returncode else f'{phase} ended before it was done')
            return [_failed(why)]
        if phase == last:
            return [LogInfo(msg=f'run completed; results in {self.out}'),
                    EmitEvent(event=Shutdown(reason='run completed'))]
        nodes = list(self.phase_nodes)
        self.stopping.update(nodes)
        self.ending = True
        self.rejoin.clear()
        left = {n for n in nodes if n in self.running}
        nxt = order[order.index(phase) + 1]
        stops = [EmitEvent(event=ShutdownProcess(process_matcher=matches_action(n)))
                 for n in nodes]
        if not left:
            return stops + [OpaqueFunction(function=lambda c: self._start(nxt))]
        self.next_phase = (nxt, left)
        if self.o['record']:       # the phase's last messages reach the recorder first
            return [TimerAction(period=0.5, actions=stops)]
        return stops

    def _start(self, phase):
        results = RunResults(self.out, self.o)
        results.load()
        _, _, weights = results.selection()
        return [LogInfo(msg=f'end protocol: {phase} test')] + self.phase(phase, weights)


def _begin(context):
    clean_stale_fastdds_shm()         # as scripts/run: left by processes killed before
    run = LaunchRun(values(context))
    moved = [LogInfo(msg=f'{run.out} held an earlier run: moved to {run.earlier}')]
    env = os.environ
    dds = [] if run_nodes.DDS_PROFILES in env else [    # as scripts/run
        SetEnvironmentVariable(run_nodes.DDS_PROFILES, run_nodes.run_dds_profile(
            env.get('ROS_AUTOMATIC_DISCOVERY_RANGE'), env.get('ROS_DOMAIN_ID') or 0,
            run_nodes.run_participants(run.o), run.out))]
    watch = run.watch_rejoins() if run.o['on_child_exit'] == 'restart' else []
    return (moved if run.earlier else []) + dds + run.phase('learn') + watch


def generate_launch_description():
    return LaunchDescription(arguments() + [OpaqueFunction(function=_begin)])


class RunFailed(RuntimeError):
    """The run could not finish (summary.json's status says why)."""


def _failed(why):
    """Stop the run so that `ros2 launch` exits with 1: launch logs an exception raised by an
    action as one error line ("Caught exception in launch ...: why"), shuts every node down as
    for a Shutdown event, and returns 1 (a Shutdown event alone gives 0)."""
    def fail(context):
        raise RunFailed(why)
    return OpaqueFunction(function=fail)
