"""Lockstep and joint_commands over DDS: a recording is a function of the parameters alone."""
import json
import math
import os
import subprocess
import sys

from conftest import case_params
from dogclutch_ros import interface as ifc, quality
from dogclutch_ros.bag_read import read_messages
from dogclutch_ros.core import Simulator
from dogclutch_ros.core.control import closed_loop, ForceLaw, plant_of, shift_config, ShiftLaw
from dogclutch_ros.interface import AXIAL, I_AXIAL, I_GEAR, I_SLEEVE
from dogclutch_ros.lockstep import Command, CommandError, joint_command
import pytest
import rosutil
from rosutil import Probe, spin_until

rosutil.isolate()
EXE = os.path.join(os.path.dirname(sys.executable), 'dogclutch')
DETERMINED = tuple('/' + t.name for t in ifc.STATE + ifc.CHANGES + (ifc.JOINT_COMMANDS,))


def streams(bag):
    """Every recorded message but /diagnostics (wall-clock figures), decoded, by topic."""
    out = {t: [] for t in DETERMINED}
    for topic, _, t_ns, m in read_messages(bag):
        topic = '/' + topic.rsplit('/', 1)[-1]          # the demo records in a namespace
        if topic in out:
            if hasattr(m, 'header'):
                m = (m.header.stamp.sec, m.header.stamp.nanosec, list(m.name),
                     list(m.position), list(m.velocity), list(m.effort))
            else:
                m = m.data
            out[topic].append((t_ns, m))
    return out


def demo_bag(out, params='config/default.yaml', mode='synchronized', timeout=170):
    """Run ``dogclutch demo --lockstep`` as fast as possible; return its bag directory."""
    r = subprocess.run([EXE, 'demo', '--params', params, '--mode', mode, '--lockstep',
                        '--real-time-factor', '0', '--out', str(out), '--timeout', '120'],
                       capture_output=True, text=True, timeout=timeout, cwd=rosutil.ROOT)
    assert r.returncode == 0, r.stdout + r.stderr
    return next(os.path.join(out, d) for d in os.listdir(out)
                if os.path.isdir(os.path.join(out, d)))


PHASE_KEYS = [f't_{ph}_s' for ph in quality.PHASES]


def replay_json(bag, params):
    """``dogclutch replay BAG --params PARAMS --json`` of an intact bag (None: no file)."""
    rep = subprocess.run([EXE, 'replay', bag, *(['--params', params] if params else []),
                          '--json'],
                         capture_output=True, text=True, cwd=rosutil.ROOT)
    assert rep.returncode == 0, rep.stderr
    return json.loads(rep.stdout)


def lockstep_demo(out):
    """Run the synchronized shift of config/default.yaml in lockstep: (streams, summary)."""
    bag = demo_bag(out)
    with open(os.path.join(bag, 'summary.json')) as f:
        return streams(bag), json.load(f)


def test_lockstep_recording_is_the_same_on_a_busy_machine(tmp_path):
    idle, idle_summary = lockstep_demo(tmp_path / 'idle')
    hogs = [subprocess.Popen(['sh', '-c', 'while :; do :; done']) for _ in range(2)]
    try:
        busy, busy_summary = lockstep_demo(tmp_path / 'busy')
    finally:
        for h in hogs:
            h.kill()
            h.wait()
    js = idle['/joint_states']
    assert [t for t, _ in js] == [k * 1_000_000 for k in range(len(js))]  # every tick, from 0
    assert len(idle['/joint_commands']) == len(js) - 1     # each state but the last answered
    for topic in DETERMINED:
        assert busy[topic] == idle[topic], topic
    assert busy_summary == idle_summary
    assert busy_summary['outcome'] == 'engaged' and busy_summary['face_impacts'] == 0
    # and it is the closed loop of the force law with the plant, without ROS
    p = case_params('default')
    plant = {'x0': p.x0, 'x_fed': p.x_fed, 'Phi_b': p.Phi_b, 'phi': p.phi, 'm': p.m}
    offline = closed_loop(Simulator(p), ForceLaw('synchronized', F=150.0, latency=0.0,
                                                 plant=plant), 2.0)
    live = busy_summary['transitions']
    assert [t['guard'] for t in live] == [t.guard for t in offline]
    assert [t['t'] for t in live] == pytest.approx([t.t for t in offline], abs=1e-9)


def answer(probe, F=150.0, phases=None, **torques):
    """Answer every joint_states message once with joint_commands of its stamp."""
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Header
    pub = probe.node.create_publisher(JointState, ifc.JOINT_COMMANDS.name, 10)
    names = [AXIAL, *torques]
    seen = set()

    def on_state(m):
        key = (m.header.stamp.sec, m.header.stamp.nanosec)
        if key not in seen:
            seen.add(key)
            frame = phases[len(seen) - 1] if phases else ''
            pub.publish(JointState(header=Header(stamp=m.header.stamp, frame_id=frame),
                                   name=names, effort=[F, *torques.values()]))
    probe.on_state.append(on_state)
    return pub


def start_answering(probe, proc, *readers, **answered):
    """
    Answer every state (:func:`answer`), then start the paused plant once it hears us.

    Started only once the plant's reader of our commands and our readers of joint_states
    and ``readers`` are matched: what is sent before that is lost.
    """
    from std_srvs.srv import SetBool
    pub = answer(probe, **answered)
    spin_until(probe.node, lambda: pub.get_subscription_count() and
               probe.matched('joint_states', *readers), proc=proc)
    probe.call(SetBool, '/sim_node/pause', SetBool.Request(data=False), proc)


@pytest.mark.parametrize('rtf', [0.0, 1.0])                # as fast as possible; paced
def test_each_tick_applies_the_command_that_answered_the_state_before(ros, procs, rtf):
    proc = procs(lockstep=True, real_time_factor=rtf, lockstep_timeout=30.0, t_end=0.05,
                 start_paused=True)
    probe = Probe()
    try:
        start_answering(probe, proc, 'dw', 'guard', F=-10.0, sleeve=100.0,
                        gear=-4.0)                                  # against the stop
        n = probe.node
        spin_until(n, lambda: len(probe.msgs['joint_states']) == 51 and
                   proc.p.poll() is not None, timeout=60, proc=proc)   # answering meanwhile
        assert proc.wait() == 0, proc.output()
    finally:
        probe.destroy()
    js = probe.msgs['joint_states']
    assert [rosutil.stamp_s(m.header.stamp) for m in js] == \
        pytest.approx([k * 1e-3 for k in range(51)], abs=1e-12)
    assert all(m.effort[I_AXIAL] == -10.0 for m in js[1:])
    assert proc.output().count('rejected') == 0 and probe.diag('lockstep_misses') in (None, '0')
    # the torques act from the first tick: omega_s = T_s / J_s t, omega_g = dw0 + T_g / J_g t
    w_s, w_g = js[-1].velocity[I_SLEEVE], js[-1].velocity[I_GEAR]
    assert w_s == pytest.approx(100.0 / 2.0 * 0.05, rel=1e-9)
    assert w_g == pytest.approx(500 * math.pi / 30 - 4.0 / 0.2 * 0.05, rel=1e-9)


def test_each_message_goes_to_the_subscriber_and_the_bag_alike(ros, procs, tmp_path):
    """The recorder sends each message to its publisher and the bag: the same ticks."""
    bag = tmp_path / 'tee'
    proc = procs(lockstep=True, real_time_factor=0.0, lockstep_timeout=30.0, t_end=0.05,
                 start_paused=True, record=str(bag), idle_force=150.0)
    probe = Probe()
    try:
        start_answering(probe, proc, 'dw', 'guard')   # each answer awaited: nothing dropped
        n = probe.node
        spin_until(n, lambda: len(probe.msgs['joint_states']) == 51 and
                   len(probe.msgs['dw']) == 51 and proc.p.poll() is not None, timeout=60,
                   proc=proc)
        assert proc.wait() == 0, proc.output()
    finally:
        probe.destroy()
    rec = streams(str(bag))
    live = [(m.header.stamp.sec * 10**9 + m.header.stamp.nanosec, list(m.position))
            for m in probe.msgs['joint_states']]
    assert live == [(t, m[3]) for t, m in rec['/joint_states']]
    assert probe.msgs['dw'] == [m for _, m in rec['/dw']]
    assert len(rec['/joint_commands']) == 50


PHASES = ['a', 'a', 'b,c', 'c', 'c', 'd', 'done', 'done', 'done', 'done', 'done']


def test_the_phases_commands_carry_are_published_and_recorded_at_their_ticks(
        ros, procs, tmp_path):
    """Each phase a command names anew: on shift_phase and in the bag, at its tick."""
    bag = tmp_path / 'phases'
    proc = procs(lockstep=True, real_time_factor=0.0, lockstep_timeout=30.0, t_end=0.01,
                 start_paused=True, record=str(bag), idle_force=150.0)
    probe = Probe()
    live = []
    probe.subs['shift_phase'] = ifc.SHIFT_PHASE.subscription(probe.node, live.append)
    try:
        start_answering(probe, proc, 'shift_phase', phases=PHASES)
        n = probe.node
        spin_until(n, lambda: len(live) == 5 and proc.p.poll() is not None, timeout=60,
                   proc=proc)
        assert proc.wait() == 0, proc.output()
    finally:
        probe.destroy()
    want = [(0, 'a'), (2, 'b'), (2, 'c'), (5, 'd'), (6, 'done')]
    assert [(m.stamp.nanosec // 1_000_000, m.frame_id) for m in live] == want
    rec = [(t_ns, m.stamp.nanosec, m.frame_id) for topic, _, t_ns, m in read_messages(str(bag))
           if topic.endswith('/shift_phase')]
    assert [(st // 1_000_000, n) for _, st, n in rec] == want
    assert all(t_ns == st for t_ns, st, _ in rec)          # logged at the tick it answers


def test_a_reset_in_lockstep_restarts_a_tick_on_with_a_new_stamp(ros, procs):
    """Every state's stamp is new across ~/reset: no answer to the last one is the restart's."""
    from std_srvs.srv import Trigger
    proc = procs(lockstep=True, real_time_factor=1.0, lockstep_timeout=30.0,
                 start_paused=True, idle_force=150.0)
    probe = Probe()
    try:
        start_answering(probe, proc)
        n = probe.node
        js = probe.msgs['joint_states']
        spin_until(n, lambda: len(js) > 30, proc=proc)
        assert probe.call(Trigger, '/sim_node/reset', Trigger.Request(), proc).success
        k = len(js)
        spin_until(n, lambda: len(js) > k + 30, proc=proc)
        assert probe.diag('lockstep_misses') in (None, '0')
    finally:
        probe.destroy()
    ns = [m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for m in js]
    assert all(b - a == 1_000_000 for a, b in zip(ns, ns[1:])), ns   # one tick apart, also
    back = next(i for i in range(k - 1, len(js)) if js[i].position[I_AXIAL] <          # there
                js[i - 1].position[I_AXIAL])
    assert js[back].position[I_AXIAL] == js[0].position[I_AXIAL]     # the restarted state


def test_an_unanswered_tick_times_out_and_counts_a_miss(ros, procs):
    proc = procs(lockstep=True, real_time_factor=0.0, lockstep_timeout=0.05, idle_force=150.0)
    probe = Probe()                                # listens, never answers
    try:
        spin_until(probe.node, lambda: len(probe.msgs['joint_states']) > 3 and
                   probe.diag('lockstep_misses') not in (None, '', '0'), proc=proc)
    finally:
        probe.destroy()
    from diagnostic_msgs.msg import DiagnosticStatus
    assert probe.msgs['diagnostics'][-1].status[0].level == DiagnosticStatus.WARN
    assert probe.msgs['joint_states'][-1].effort[I_AXIAL] == 150.0          # idle_force holds


@pytest.mark.parametrize('efforts', [[150.0, math.nan], [150.0, 2e4], [math.inf, 0.0]])
def test_bad_joint_commands_rejected(ros, procs, efforts):
    from sensor_msgs.msg import JointState
    proc = procs(max_torque=1e4)
    probe = Probe()
    try:
        pub = probe.node.create_publisher(JointState, ifc.JOINT_COMMANDS.name, 10)
        spin_until(probe.node, lambda: pub.get_subscription_count() > 0, proc=proc)

        def rejected():
            pub.publish(JointState(name=['sleeve_axial', 'sleeve'], effort=efforts))
            return probe.diag('rejected_commands') not in (None, '0')
        spin_until(probe.node, rejected, proc=proc)
    finally:
        probe.destroy()
    assert all(rosutil.finite(js) for js in probe.msgs['joint_states'])
    assert 'rejected sleeve' in proc.output() or 'rejected sleeve_axial' in proc.output()


def test_joint_command_keeps_what_it_does_not_name():
    held = Command(10.0, 1.0, 2.0, 0.0)
    c = joint_command(['gear'], [-3.0], held, 0.5, 100.0, 10.0)
    assert c == Command(10.0, 1.0, -3.0, 0.5)
    with pytest.raises(CommandError, match='no effort'):
        joint_command([], [], held, 0.5, 100.0, 10.0)
    with pytest.raises(CommandError, match='sleeve effort'):
        joint_command(['sleeve'], [11.0], held, 0.5, 100.0, 10.0)


# each once taken by pairing names and efforts with zip: F = 300 N applied
MALFORMED = [
    (['sleeve_axial'], [300.0, 1.0, 2.0], '1 names and 3 efforts'),
    (['sleeve_axial', 'sleeve_axial'], [300.0], '2 names and 1 efforts'),
    (['sleeve_axial', 'sleeve_axial'], [300.0, 300.0], 'naming sleeve_axial more than once'),
    (['sleeve_axial', 'wheel'], [300.0, 0.0], "naming 'wheel': the joints are"),
    (['sleeve_axial'], [], '1 names and 0 efforts'),
]


@pytest.mark.parametrize('names,efforts,words', MALFORMED)
def test_a_malformed_joint_command_is_refused_saying_why(names, efforts, words):
    held = Command(10.0, 1.0, 2.0, 0.0)
    with pytest.raises(CommandError, match=words):
        joint_command(names, efforts, held, 0.5, 1000.0, 10.0)


@pytest.mark.parametrize('names,efforts,words', MALFORMED[:4])
def test_a_malformed_joint_command_over_dds_is_rejected_and_the_last_good_holds(
        ros, procs, names, efforts, words):
    from sensor_msgs.msg import JointState
    proc = procs(command_timeout=3600.0)     # freshness is a wall-clock race; not tested here
    probe = Probe()
    try:
        pub = probe.node.create_publisher(JointState, ifc.JOINT_COMMANDS.name, 10)
        spin_until(probe.node, lambda: pub.get_subscription_count() > 0, proc=proc)

        def applied():
            pub.publish(JointState(name=[AXIAL], effort=[150.0]))
            js = probe.msgs['joint_states']
            return js and js[-1].effort[I_AXIAL] == 150.0
        spin_until(probe.node, applied, proc=proc)

        def rejected():
            pub.publish(JointState(name=names, effort=efforts))
            return probe.diag('rejected_commands') not in (None, '0')
        spin_until(probe.node, rejected, proc=proc)
        n = len(probe.msgs['joint_states'])
        spin_until(probe.node, lambda: len(probe.msgs['joint_states']) > n + 100, proc=proc)
    finally:
        probe.destroy()
    F = [js.effort[I_AXIAL] for js in probe.msgs['joint_states']]
    assert set(F[F.index(150.0):]) == {150.0}            # the good command held
    line = next(ln for ln in proc.output().splitlines() if 'rejected joint_commands' in ln)
    assert words in line and 'holding the last valid command' in line


@pytest.mark.parametrize('mode', ['speed_sync', 'recover'])
def test_shift_law_live_in_lockstep_is_its_closed_loop(tmp_path, mode):
    bag = demo_bag(tmp_path, mode=mode)
    with open(os.path.join(bag, 'summary.json')) as f:
        live = json.load(f)
    # the motor torque went out on joint_commands, named, every tick
    cmds = streams(bag)['/joint_commands']
    assert cmds and all(m[2] == [AXIAL, 'sleeve'] for _, m in cmds)
    p = case_params('default')
    offline = closed_loop(Simulator(p), ShiftLaw(mode, plant_of(p), shift_config()), 2.0)
    assert live['outcome'] == 'engaged'
    assert [t['guard'] for t in live['transitions']] == [t.guard for t in offline]
    assert [t['t'] for t in live['transitions']] == \
        pytest.approx([t.t for t in offline], abs=1e-9)
    if mode == 'speed_sync':
        assert live['face_impacts'] == 0 and live['side_impacts'] == 0
    # replay counts the motor's work from the recorded joint_commands: nothing from nowhere
    assert replay_json(bag, 'config/default.yaml')['figures']['energy_dissipated_J'] > 0.0


def test_full_shift_demo_pulls_out_and_engages_again(tmp_path):
    bag = demo_bag(tmp_path, 'config/shift.yaml', 'full_shift')
    summ = replay_json(bag, 'config/shift.yaml')
    # engaged at the start, out of the gear (g11), in again (g10), as the offline shift
    assert [(t['from'], t['to'], t['guard']) for t in summ['transitions']][0] == (4, 1, 11)
    assert summ['transitions'][-1]['guard'] == 10 and summ['outcome'] == 'engaged'
    assert summ['time_in_location_s']['l4'] > 0.0
    p = case_params('shift')
    offline = closed_loop(Simulator(p), ShiftLaw('full_shift', plant_of(p), shift_config()), 2.0)
    cut = next(i for i, t in enumerate(offline) if t.guard == 10) + 1
    assert [t['guard'] for t in summ['transitions']] == [t.guard for t in offline[:cut]]


FULL = ['unload', 'pull_out', 'neutral', 'sync', 'push', 'land', 'reload']


def offline_shift(name, **over):
    """Run the full shift of config/<name>.yaml offline: return (law, transitions)."""
    p = case_params(name, **over)
    law = ShiftLaw('full_shift', plant_of(p), shift_config())
    return law, closed_loop(Simulator(p), law, 2.0)


def test_full_shift_demo_on_the_default_starts_engaged_and_reports_its_phases(tmp_path):
    r = subprocess.run([EXE, 'demo', '--mode', 'full_shift', '--lockstep',
                        '--real-time-factor', '0', '--out', str(tmp_path), '--timeout', '120'],
                       capture_output=True, text=True, timeout=170, cwd=rosutil.ROOT)
    assert r.returncode == 0, r.stdout + r.stderr
    said = [ln for ln in r.stdout.splitlines() if 'starts engaged' in ln]
    assert said == ['dogclutch: full_shift starts engaged (start_engaged: true; default.yaml '
                    'does not set it)']
    shift_line = next(ln for ln in r.stdout.splitlines() if ln.startswith('  shift: '))
    assert [part.split()[0] for part in shift_line[9:].split(', ')] == FULL
    assert '  phases: travel' in r.stdout and 'dissipated' in r.stdout
    bag = next(os.path.join(tmp_path, d) for d in os.listdir(tmp_path)
               if os.path.isdir(os.path.join(tmp_path, d)))
    with open(os.path.join(bag, 'summary.json')) as f:
        node = json.load(f)
    summ = replay_json(bag, 'config/default.yaml')
    # mu_flank 0: out (g11) and in again (g10), the transitions of the offline shift
    law, offline = offline_shift('default', start_engaged=True)
    assert [t['guard'] for t in summ['transitions']] == [t.guard for t in offline] == [11, 10]
    assert summ['outcome'] == 'engaged'
    # every phase recorded, each as long as offline (the law sees the lock in joint_states)
    assert list(summ['shift_phases_s']) == FULL
    for name, t in law.phase_times().items():
        assert summ['shift_phases_s'][name] == pytest.approx(t, abs=1e-9), name
    # sim_node's summary.json: the replay's figures and phases
    assert node['figures'] == summ['figures'] and node['shift_phases_s'] == summ['shift_phases_s']
    assert node['figures']['t_engaged_s'] > 0.0 and node['figures']['face_impacts'] == 0
    # the phases need no file: the plant announced the engaged start
    bare = replay_json(bag, None)['figures']
    assert {k: bare[k] for k in PHASE_KEYS} == {k: node['figures'][k] for k in PHASE_KEYS}
    # a file of other initial conditions is refused: its energies would be another run's
    other = tmp_path / 'other.yaml'
    other.write_text(open(os.path.join(rosutil.ROOT, 'config', 'default.yaml')).read()
                     .replace('dw0_rpm: 50.0', 'dw0_rpm: 500.0'))
    rep = subprocess.run([EXE, 'replay', bag, '--params', str(other)], capture_output=True,
                         text=True, cwd=rosutil.ROOT)
    assert rep.returncode == 2 and rep.stderr.count('\n') == 1, rep.stderr
    assert '--params does not match' in rep.stderr and 'gear 45.45 rpm' in rep.stderr
    # each CSV row is in the location its tick ends in: before a jump later in the next tick
    csv = tmp_path / 'replay.csv'
    subprocess.run([EXE, 'replay', bag, '--csv', str(csv)], check=True, capture_output=True,
                   cwd=rosutil.ROOT)
    lines = csv.read_text().splitlines()
    col = lines[0].split(',').index('location')
    for row in lines[1:]:
        t, loc = float(row.split(',')[0]), int(row.split(',')[col])
        assert loc == next((tr['to'] for tr in reversed(summ['transitions'])
                            if tr['t'] <= t + 1e-12), 4), row


def test_the_full_shift_recording_goes_on_until_the_reload_is_done(tmp_path):
    bag = demo_bag(tmp_path, 'config/shift.yaml', 'full_shift')
    summ = replay_json(bag, 'config/shift.yaml')
    t_eng = summ['t_engaged']
    reload = summ['shift_phases_s']['reload']
    assert reload > 0.0                                   # 20 N m at 20000 N m/s: a tick
    # stopped a tick after the law's 'done': its last command (the drive torque) was stepped
    marks = [(t_ns, m.stamp.sec * 10**9 + m.stamp.nanosec, m.frame_id)
             for topic, _, t_ns, m in read_messages(bag) if topic.endswith('/shift_phase')]
    assert [n for _, _, n in marks] == FULL + ['done']
    # sim_node's record of the phases its commands carry: at the tick each was entered,
    # the offline law's to the nanosecond, whenever the controller's own topic arrived
    law, _ = offline_shift('shift', start_engaged=True)
    entered = [(ph.t0, ph.name) for ph in law.phases] + [(law.phases[-1].t1, 'done')]
    assert [(round(t * 1e9), n) for t, n in entered] == [(st, n) for _, st, n in marks]
    assert all(t_ns == st for t_ns, st, _ in marks)
    marks = [(st * 1e-9, n) for _, st, n in marks]
    assert summ['t_end'] == pytest.approx(marks[-1][0] + 1e-3, abs=1e-9)
    assert summ['t_end'] >= t_eng + reload
    last = [m for topic, _, _, m in read_messages(bag) if topic.endswith('/joint_commands')][-1]
    assert dict(zip(last.name, last.effort))['sleeve'] == case_params('shift').T_s


def test_a_constant_speed_output_over_dds_keeps_the_gear_speed(tmp_path):
    # output: constant_speed in the plant's file: every joint_states has the gear at its
    # initial speed, and speed_sync (which sees J_g = inf) engages without an impact
    src = open(os.path.join(rosutil.ROOT, 'config', 'default.yaml')).read()
    params = tmp_path / 'held.yaml'
    params.write_text(src.replace('    contact: unilateral\n',
                                  '    contact: unilateral\n    output: constant_speed\n'))
    bag = demo_bag(tmp_path / 'out', str(params), 'speed_sync')
    p = case_params('default', output='constant_speed')
    w_g = [m.velocity[I_GEAR] for topic, _, _, m in read_messages(bag)
           if topic.endswith('/joint_states')]
    assert len(w_g) > 10 and set(w_g) == {p.omega_s0 + p.dw0}
    summ = replay_json(bag, str(params))
    assert summ['outcome'] == 'engaged' and summ['face_impacts'] == summ['side_impacts'] == 0
