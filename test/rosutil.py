"""
Helpers for tests of the ROS interface: real nodes in real processes over DDS.

Each test run gets its own ROS_DOMAIN_ID and localhost-only discovery; waits poll the
graph or the received messages (spinning) instead of sleeping a fixed time.
"""
import math
import os
import signal
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BIN = os.path.dirname(sys.executable)


def isolate():
    """Set this run's DDS domain (from the pid) and localhost-only discovery."""
    os.environ['ROS_DOMAIN_ID'] = str(1 + os.getpid() % 200)
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    os.environ.setdefault('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp')
    prefix = os.path.dirname(BIN)
    if prefix not in os.environ.get('AMENT_PREFIX_PATH', ''):
        os.environ['AMENT_PREFIX_PATH'] = prefix + (
            os.pathsep + os.environ['AMENT_PREFIX_PATH']
            if os.environ.get('AMENT_PREFIX_PATH') else '')


class Proc:
    """A package executable run as a user would run it, output kept for the assertions."""

    def __init__(self, exe, *args, log_dir, prefix=()):
        self.out_path = os.path.join(log_dir, f'{exe}-{time.monotonic_ns()}.log')
        self._out = open(self.out_path, 'w+')
        self.p = subprocess.Popen([*prefix, os.path.join(BIN, exe), *args], stdout=self._out,
                                  stderr=subprocess.STDOUT, cwd=ROOT)

    def output(self):
        if not self._out.closed:
            self._out.flush()
        with open(self.out_path) as f:
            return f.read()

    def wait(self, timeout=60):
        return self.p.wait(timeout)

    def stop(self, sig=signal.SIGINT, timeout=20):
        if self.p.poll() is None:
            self.p.send_signal(sig)
            try:
                self.p.wait(timeout)
            except subprocess.TimeoutExpired:
                self.p.kill()
                self.p.wait()
        self._out.close()
        return self.p.returncode


def sim_node(log_dir, params='config/case2.yaml', prefix=(), args=(), **over):
    """Start sim_node with a parameter file, ``-p name:=value`` overrides, then ``args``."""
    args = ['--ros-args', '--params-file', os.path.join(ROOT, params), *args]
    over.setdefault('t_end', 0.0)                 # the case files stop at 0.5 s
    for k, v in over.items():
        v = str(v).lower() if isinstance(v, bool) else v
        args += ['-p', f'{k}:={v}']
    return Proc('sim_node', *args, log_dir=log_dir, prefix=prefix)


def rss_bytes(pid):
    """Resident set size [bytes] of process ``pid`` (VmRSS of /proc/<pid>/status)."""
    with open(f'/proc/{pid}/status') as f:
        for line in f:
            if line.startswith('VmRSS:'):
                return int(line.split()[1]) * 1024
    raise AssertionError(f'no VmRSS for process {pid}')


# [s] the longest wait for an event (a line a process prints): far above what a loaded
# machine takes, far below a CI job's limit, so a hang fails naming what never came
WAIT_S = 120.0


def wait_output(proc, text, timeout=WAIT_S):
    """Wait (polling its output) until ``proc`` has printed ``text``; fail saying it did not."""
    end = time.monotonic() + timeout
    while text not in proc.output():
        if proc.p.poll() is not None and text not in proc.output():
            raise AssertionError(f'process ended ({proc.p.returncode}) without printing '
                                 f'{text!r}; its output:\n{proc.output()}')
        if time.monotonic() > end:
            raise AssertionError(f'{text!r} not printed in {timeout:g} s; the output so far:'
                                 f'\n{proc.output()}')
        time.sleep(0.05)


def spin_until(node, cond, timeout=30.0, proc=None):
    """Spin ``node`` until ``cond()`` is true; fail with the process output otherwise."""
    import rclpy
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if cond():
            return
        rclpy.spin_once(node, timeout_sec=0.05)
        if proc is not None and proc.p.poll() is not None and not cond():
            grace = time.monotonic() + 2.0        # what it sent last may still be on its way
            while time.monotonic() < grace:
                rclpy.spin_once(node, timeout_sec=0.05)
                if cond():
                    return
            raise AssertionError(f'process ended ({proc.p.returncode}):\n{proc.output()}')
    raise AssertionError('timed out' + (f':\n{proc.output()}' if proc else ''))


class Probe:
    """A test node that listens to everything sim_node publishes and can command it."""

    def __init__(self, name='probe', namespace=None):
        import dataclasses

        from dogclutch_ros import interface as ifc
        import rclpy
        self.node = rclpy.create_node(name, namespace=namespace)
        self.msgs = {k: [] for k in ('joint_states', 'location', 'guard', 'stage', 'clock',
                                     'diagnostics', 'dw')}

        def sub(topic, cb, depth=None):       # sim_node's QoS; deeper where it floods
            return topic.subscription(self.node, cb, depth and dataclasses.replace(
                topic.qos, depth=depth))
        self.on_state = []             # more callbacks of the one joint_states reader

        def on_state(m):
            self.msgs['joint_states'].append(m)
            for cb in self.on_state:
                cb(m)
        # One reader: sim_node's lockstep waits for a matched subscriber, which a second
        # reader of the same node would not be yet (it would miss the first state).
        self.subs = {t.name: sub(t, lambda m, k=t.name: self.msgs[k].append(m.data))
                     for t in ifc.CHANGES}
        self.subs.update({
            ifc.JOINT_STATES.name: sub(ifc.JOINT_STATES, on_state, 1000),
            ifc.DW.name: sub(ifc.DW, lambda m: self.msgs['dw'].append(m.data), 1000),
            'clock': sub(ifc.CLOCK, lambda m: self.msgs['clock'].append(m.clock), 1000),
            'diagnostics': sub(ifc.DIAGNOSTICS, self.msgs['diagnostics'].append)})
        self.force = ifc.ACTUATOR_FORCE.publisher(self.node)

    def matched(self, *names):
        """
        Whether each of the probe's readers ``names`` has matched a publisher.

        The graph can list a publisher before this reader has matched it; what is
        published meanwhile does not reach it.
        """
        return all(self.subs[k].get_publisher_count() >= 1 for k in names)

    def send(self, F):
        self.force.publish(self.force.msg_type(data=F))

    def diag(self, key):
        """Value of ``key`` in the newest diagnostics message (None before any)."""
        if not self.msgs['diagnostics']:
            return None
        for kv in self.msgs['diagnostics'][-1].status[0].values:
            if kv.key == key:
                return kv.value
        return None

    def call(self, srv_type, name, request, proc=None, tries=3):
        """
        Call the service ``name`` and return its response.

        The request is sent again if no response comes in 10 s: under load Fast DDS can
        match the server to a new client's request before its response reader and then
        drops the response ("failed to send response (timeout)"); a retry is what a real
        client does.
        """
        cli = self.node.create_client(srv_type, name)
        spin_until(self.node, cli.service_is_ready, proc=proc)
        for attempt in range(tries):
            fut = cli.call_async(request)
            try:
                spin_until(self.node, fut.done, timeout=10.0, proc=proc)
                return fut.result()
            except AssertionError:
                if attempt == tries - 1 or (proc is not None and proc.p.poll() is not None):
                    raise

    def destroy(self):
        self.node.destroy_node()


def stamp_s(st):
    return st.sec + st.nanosec * 1e-9


def finite(js):
    return all(math.isfinite(v) for v in list(js.position) + list(js.velocity) +
               list(js.effort))
