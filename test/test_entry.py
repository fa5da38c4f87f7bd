"""
A Ctrl-C at any moment of a node's start-up (as ros2 launch sends it) gives no traceback.

Only Python's own start-up (the console script's first imports, some 50 ms) is out of the
package's reach; a traceback there names neither rclpy nor this package.
"""
import signal
import time

import pytest
import rosutil

rosutil.isolate()


@pytest.mark.parametrize('exe,sig', [('sim_node', signal.SIGINT),
                                     ('controller_node', signal.SIGINT),
                                     ('controller_node', signal.SIGTERM)])
def test_a_signal_during_start_up_is_quiet(tmp_path, exe, sig):
    # delays spread over the import of rclpy, the node's construction and its first timers
    for delay in (0.1, 0.2, 0.3, 0.5, 0.8, 1.2, 1.6, 2.0, 3.0):
        proc = rosutil.Proc(exe, '--ros-args', '--params-file', 'config/default.yaml',
                            log_dir=str(tmp_path))
        time.sleep(delay)             # the input under test: when the signal comes
        code = proc.stop(sig)
        out = proc.output()
        tb = out[out.find('Traceback'):] if 'Traceback' in out else ''
        assert f'{exe}: error:' not in out, f'{sig.name} after {delay} s:\n{out}'
        assert 'rclpy' not in tb and 'dogclutch_ros' not in tb, f'{sig.name} at {delay} s:\n{out}'
        if 'Fatal Python error' in out:       # the interpreter's own start-up: exit 1
            continue
        assert code in (0, 130, -sig), f'{sig.name} after {delay} s: exit {code}\n{out}'
