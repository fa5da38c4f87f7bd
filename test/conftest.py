"""Shared helpers: paths and parameter sets of the shipped configuration."""
import os
import signal

from dogclutch_ros.core import from_values, load_file
import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CONFIG = os.path.join(ROOT, 'config')

# A suite started in the background of a script (`cmd &`, nohup) inherits SIGINT ignored,
# and so would every node it starts: a Ctrl-C before rclpy takes the signals over would be
# lost (test_entry: killed after 20 s).  The nodes are tested as a terminal starts them.
if signal.getsignal(signal.SIGINT) == signal.SIG_IGN:      # an int, not the enum
    signal.signal(signal.SIGINT, signal.default_int_handler)


def case_params(name, **over):
    """Params of config/<name>.yaml with file-unit overrides."""
    vals = load_file(os.path.join(CONFIG, name + '.yaml'))
    vals.update(over)
    return from_values(vals)


@pytest.fixture(scope='module')
def ros():
    """Initialise rclpy for the nodes (probes) of a test module."""
    import rclpy
    rclpy.init()
    yield
    rclpy.shutdown()


@pytest.fixture
def procs(tmp_path):
    """Start sim_node processes (rosutil.sim_node arguments); stop them after the test."""
    from rosutil import sim_node
    started = []

    def start(**kw):
        pr = sim_node(str(tmp_path), **kw)
        started.append(pr)
        return pr
    yield start
    for pr in started:
        pr.stop()


@pytest.fixture
def case():
    return case_params
