"""
Console entry points of the nodes.

A node's module imports rclpy, which takes a second or two, then reads its parameter files
before rclpy (and the node's own handlers) take the signals over; a Ctrl-C in that window
(as ``ros2 launch`` sends to everything it started) ends the process quietly with 130
instead of a KeyboardInterrupt traceback.
"""
import importlib
import sys


def _run(module):
    try:
        main = importlib.import_module(module).main
        # also main's own start-up before rclpy.init, such as reading the parameter files
        return main()
    except KeyboardInterrupt:
        return 130
    except ImportError as e:     # rpyutils re-raises the C extension's interrupted import
        if isinstance(e.__cause__, KeyboardInterrupt):
            return 130
        raise


def sim_node():
    """``sim_node``: :func:`dogclutch_ros.sim_node.main`."""
    sys.exit(_run('dogclutch_ros.sim_node'))


def controller_node():
    """``controller_node``: :func:`dogclutch_ros.controller_node.main`."""
    sys.exit(_run('dogclutch_ros.controller_node'))
