"""What each process of a distributed run is started with: its node parameters in each phase,
from the run's options (spec.SPEC's keys) and its output directory. scripts/run (swarm_run.py)
and the launch file (launch_run.py) both start their nodes with these, so the two paths run the
same nodes with the same parameters. Pure Python: no ROS, no launch.

OUT's layout: state/ (checkpoints, evaluation logs, rejection counts), state/taps/ (the
simulator's record of its streams, --record), poses/<phase>.f64 (ground truth), keys/ (the
run's signing keys), logs/ (scripts/run: one log per process), bag/ (--record),
fastdds_localhost.xml (the processes' Fast DDS profile with localhost discovery)."""
import json
import os

from arena_sim import kernels
from dpso_common import cpus, seeds
from dpso_common.khepera import CONTROL_DT
from dpso_robot import spec as robot_spec

from .protocol import evaluation_plan

DDS_PROFILES = 'FASTRTPS_DEFAULT_PROFILES_FILE'    # Fast DDS reads its defaults from it


def dds_profiles(discovery_range=None):
    """This package's Fast DDS profile for a run's processes, which get it unless a profile is
    set: config/fastdds.xml (more discovery announcements at start-up), or with
    ROS_AUTOMATIC_DISCOVERY_RANGE `discovery_range` LOCALHOST config/fastdds_localhost.xml (and
    every 0.5 s after, so that a node joining later is heard at once)."""
    from ament_index_python.packages import get_package_share_directory
    name = 'fastdds_localhost.xml' if discovery_range == 'LOCALHOST' else 'fastdds.xml'
    return os.path.join(get_package_share_directory('dpso_experiments'), 'config', name)


RMW_PEER_IDS = 32       # participant ids rmw_fastrtps's localhost discovery tries (0 .. 31)
DOMAIN_PEER_IDS = 120   # participant ids a domain has ports for (2 each from offset 10, of 250)
SPARE_PEER_IDS = 24     # beyond a run's own: restarted nodes (shm.py holds a killed one's
                        # ports, so they take new ids), a ros2 daemon, ros2 tools


def robot_cpus(o, r, allowed=None):
    """The CPUs robot r runs on ([one id], dpso_common.cpus.robot_cpu: r mod N of `allowed`,
    default this process's affinity), or None where pin_robots is off."""
    return [cpus.robot_cpu(r, allowed)] if o.get('pin_robots') else None


def run_participants(o):
    """DDS participants a run's own processes have at once, at most: the robots, the
    simulator, the emulator, the monitor and the recorder."""
    return o['robots'] + 4


def discovery_port(domain_id, participant_id):
    """A participant's discovery (metatraffic unicast) port: RTPS 9.6.1.1's
    7400 + 250 domain + 10 + 2 participant."""
    from .shm import domain_ports
    return domain_ports(domain_id).start + 10 + 2 * int(participant_id)


def run_dds_profile(discovery_range, domain_id, participants, out):
    """The Fast DDS profile of a run's processes: dds_profiles(discovery_range); with
    LOCALHOST, a copy of it written to OUT that also names the discovery ports of participant
    ids 32 .. participants + SPARE_PEER_IDS - 1 (at most 119). rmw_fastrtps's localhost
    discovery sends only to ids 0 .. 31, so two participants past them never discover each
    other (40 processes: each of the 8 past id 31 saw the first 32 and none of the other 7)."""
    template = dds_profiles(discovery_range)
    last = min(DOMAIN_PEER_IDS, participants + SPARE_PEER_IDS)
    if discovery_range != 'LOCALHOST' or last <= RMW_PEER_IDS:
        return template
    with open(template) as f:
        text = f.read()
    peers = ''.join(f'\n            <locator><udpv4><address>127.0.0.1</address>'
                    f'<port>{discovery_port(domain_id, i)}</port></udpv4></locator>'
                    for i in range(RMW_PEER_IDS, last))
    note = f'participant ids {RMW_PEER_IDS} .. {last - 1} of domain {int(domain_id)}: run_nodes.py'
    text = text.replace('<builtin>', f'<builtin>\n          <!-- {note} -->\n          '
                        f'<initialPeersList>{peers}\n          </initialPeersList>', 1)
    os.makedirs(out, exist_ok=True)
    path = os.path.join(out, 'fastdds_localhost.xml')
    with open(path + '.tmp', 'w') as f:
        f.write(text)
    os.replace(path + '.tmp', path)
    return path


PHASES = ('learn', 'alone', 'team')     # learning, then the end protocol's two tests
STAGGER_BASE = 5.0   # [s] of sim time before the first staggered robot starts
# lockstep: a robot's periodic learning status every 256 readings (16 s of sim time), not the
# node's 16 (events still send one at once): each is signed by its robot and verified by the
# monitor, about 0.5 ms of CPU a robot, and all robots send theirs at the same step (a 10-robot
# learning run went from 23.1 to 28.1 x with 256 instead of 64, six ABBA pairs)
LOCKSTEP_STATUS_EVERY = 256
LOCKSTEP_WAIT = 5.0  # [wall s] a robot holds a reading for relative positions / bests
                     # (less than the default step_timeout: the robot gives up first)


def state_dir(out):
    return os.path.join(out, 'state')


RUN_MARKS = ('summary.json', 'state', 'pids.json', 'keys')   # what makes a directory a run's


def holds_run(out):
    return any(os.path.lexists(os.path.join(out, m)) for m in RUN_MARKS)


def set_aside_earlier_run(out):
    """Every run starts in an OUT of its own: where `out` holds an earlier run (one of
    RUN_MARKS), that run is renamed, whole, to the first free `out`.1, `out`.2, ...: its robot
    checkpoints would otherwise resume the new run's robots, and nothing of it is lost. Returns
    the earlier run's new path, or None (no OUT yet, or one that holds no run: written into as
    it is). OSError where the rename fails."""
    out = os.path.abspath(out)
    if not holds_run(out):
        return None
    n = 1
    while os.path.lexists(f'{out}.{n}'):
        n += 1
    os.rename(out, f'{out}.{n}')
    return f'{out}.{n}'


def tap_dir(out):
    return os.path.join(state_dir(out), 'taps')


def key_dir(out):
    return os.path.join(out, 'keys')


def pose_path(out, phase):
    """The pose file the simulator of `phase` writes (pose_log.PoseLog reads it)."""
    return os.path.join(out, 'poses', f'{phase}.f64')


def phase_robots(o, phase):
    """Robots in a phase: the team while learning and in the team test, one alone."""
    return 1 if phase == 'alone' else o['robots']


def learn_evaluations(o):
    """Evaluations of the robot that makes the most while learning (the final selection
    included: protocol.evaluation_plan)."""
    return max(evaluation_plan(o['robots'], o['particles'], o['iterations'], final_select(o)))


def phase_steps(o, phase):
    """Control steps a phase simulates (learning: learn_evaluations; a test: its repeats),
    each evaluation with its shuffle."""
    evaluations = learn_evaluations(o) if phase == 'learn' else o['final_test_repeats']
    return evaluations * (o['eval_seconds'] + o['shuffle_seconds']) / CONTROL_DT


def skip_end(o):
    """No end protocol: --skip-final, or never-ending learning (--continuous)."""
    return bool(o['skip_final'] or o.get('continuous'))


def final_select(o):
    """final_select_repeats in force (0: no end protocol)."""
    return 0 if skip_end(o) else o['final_select_repeats']


def arena_plan(o):
    """--continuous: {iteration: posts (k, 3) x, y, radius [m]} (continuous.schedule); else {}."""
    if not o.get('continuous'):
        return {}
    from . import continuous
    return continuous.schedule(o['seed'], o['obstacles_at'], o['obstacles_move_at'],
                               o['obstacles'], o['obstacle_radius'], o['bumper_radius'])


def start_offsets(o, robots):
    """Each robot's start_time [s] (None: the node's default, at once): staggered or loosely
    synchronised starts."""
    if o['stagger']:   # loosely synchronised robots: robot r starts r x stagger s later
        return [STAGGER_BASE + r * float(o['stagger']) for r in range(robots)]
    if o['sync_spread']:     # the engine's rule: U[0, spread) s each (seeds.start_offsets)
        return seeds.start_offsets(o['seed'], robots, o['sync_spread'])
    return None


def sim_params(o, out, phase):
    """arena_sim's parameters in `phase`."""
    p = dict(robots=phase_robots(o, phase), seed=o['seed'], mode=o['mode'],
             realtime_factor=o['realtime_factor'], ir_model=o['ir_model'],
             bumper_radius=o['bumper_radius'], step_timeout=o['step_timeout'],
             cmd_timeout=o['cmd_timeout'],
             clock_every=o['clock_every'], wait_for_recorder=o['record'],
             wait_for_obstacles=len(arena_plan(o)) if phase == 'learn' else 0,
             wait_for_relpos=phase == 'learn' and needs_relpos(o),
             pose_log=pose_path(out, phase),
             tap=os.path.join(tap_dir(out), f'{phase}.tap') if o['record'] else '',
             rejections_file=os.path.join(state_dir(out), 'rejections_arena_sim.json'),
             lockstep_file=lockstep_path(out, 'arena_sim') if o['mode'] == 'lockstep' else '',
             compiled=kernels.worth(phase_steps(o, phase), phase_robots(o, phase)))
    if phase != 'learn':
        p['final_test'] = phase
    return p


def relpos_params(o, out):
    """relpos_emulator's parameters (learning only: the tests use no relative positions)."""
    return dict(robots=o['robots'], seed=o['seed'], occlusion=o['occlusion'],
                relpos_max_range=o['relpos_max_range'], use_sim_time=True,
                relpos_range_noise=o['relpos_range_noise'],
                relpos_bearing_noise_deg=3.0 if o['relpos_range_noise'] else 0.0,
                body_radius=o['bumper_radius'],
                rejections_file=os.path.join(state_dir(out), 'rejections_relpos_emulator.json'))


def needs_relpos(o):
    """lbest never uses relative positions: no emulator."""
    return o['neighborhood'] != 'lbest'


def watches_emulator(o):
    """Whether the monitor listens for a restarted emulator's rounds (rejoin.py)."""
    return (needs_relpos(o) and o.get('sim', True) and o['on_child_exit'] == 'restart'
            and o['rejoin_timeout'] > 0)


def robot_params(o, out, r, phase, keys, weights=None):
    """dpso_robot's parameters for robot r in `phase` (keys: the key directory; weights: the
    selected controller, for the tests)."""
    robots = phase_robots(o, phase)
    p = dict(robot_id=r, robots=robots, particles=o['particles'], iterations=o['iterations'],
             eval_seconds=o['eval_seconds'], shuffle_seconds=o['shuffle_seconds'],
             shuffle=o['shuffle'], neighborhood=o['neighborhood'], radius=o['radius'],
             seed=o['seed'], final_select_repeats=final_select(o), use_sim_time=True,
             key_dir=keys,
             # lockstep: wait for what a segment end needs (the engine's numbers)
             lockstep_wait=LOCKSTEP_WAIT if o['mode'] == 'lockstep' else 0.0,
             # sim time trails the readings by up to a /clock period
             future_tolerance=max(robot_spec.SPEC['future_tolerance'].default,
                                  2 * o['clock_every'] * CONTROL_DT))
    if o['mode'] == 'lockstep':
        p['status_every'] = LOCKSTEP_STATUS_EVERY
    offsets = start_offsets(o, robots)
    if offsets is not None:
        p['start_time'] = offsets[r]
    if phase == 'learn':
        p['state_dir'] = state_dir(out)
    else:
        p.update(task='test', test_weights=[float(x) for x in weights],
                 final_test_repeats=o['final_test_repeats'], final_test=phase)
    return p


def recorder_params(o, out):
    return dict(robots=o['robots'], bag=os.path.join(out, 'bag'), tap_dir=tap_dir(out))


def options_path(out):
    """The run's options as the launch file checked them (results_node.py reads them)."""
    return os.path.join(state_dir(out), 'run_options.json')


def lockstep_path(out, name):
    """The lockstep's breaks counted by arena_sim or robot_<r> (rejections.LockstepLog)."""
    return os.path.join(state_dir(out), f'lockstep_{name}.json')


def restarts_path(out):
    """{child name: times respawned}, kept by the launch file (summary.json "restarts")."""
    return os.path.join(state_dir(out), 'restarts.json')


def load_state_file(path, default):
    """A JSON file of OUT/state (the launch file's and the results node's), default where it
    is missing or half written."""
    try:
        with open(path) as f:
            return json.load(f)
    except (OSError, ValueError):
        return default


def rejoin_retries_path(out):
    """{child name: respawns for not rejoining}, kept by the launch file (rejoin.py)."""
    return os.path.join(state_dir(out), 'rejoin_retries.json')


def heard_path(out):
    """{child name: wall time (monotonic s) it was last heard working} (monitor.heard), the
    results node's, for the launch file's rejoin watch."""
    return os.path.join(state_dir(out), 'heard.json')


def failure_path(out):
    """Why the launch stopped the run (a child failed), for summary.json's status."""
    return os.path.join(state_dir(out), 'failure.txt')
