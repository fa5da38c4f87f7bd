"""
``dogclutch demo`` as a launch file: sim_node and controller_node, recorded, then the summary.

When sim_node exits (engaged or t_end) the summary and plot of ``dogclutch demo`` follow, then
the launch shuts down.  It returns 1 when sim_node, controller_node or the summary fails, or
an argument is refused (an existing ``record:=``, say): launch has no other failing code, the
node's own is in the error line.  The logic is dogclutch_ros.launch_demo's; this file only
hands it to launch.
"""
import os

from ament_index_python.packages import get_package_share_directory
from dogclutch_ros import launch_demo
from launch import LaunchDescription
from launch.actions import (DeclareLaunchArgument, ExecuteProcess, LogInfo, OpaqueFunction,
                            RegisterEventHandler, Shutdown)
from launch.event_handlers import OnProcessExit
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

ARGUMENTS = ('params', 'mode', 'record', 'lockstep', 'real_time_factor')   # launch_demo.plan's


def _exited(name, then, otherwise=None, bag=None):
    """
    Exit handler of ``name``: ``then`` after 0, ``otherwise`` in a shutdown; or it raises.

    With ``bag`` (sim_node's), an exit that ends the run early removes its half-made files
    (demo.discard: the mode file, the bag unless it holds data).
    """
    def handler(event, context):
        if bag is not None and (event.returncode != 0 or context.is_shutdown):
            launch_demo.demo.discard(bag)
        if launch_demo.check_exit(name, event.returncode, context.is_shutdown):
            return then
        return otherwise
    return handler


def _processes(context):
    """Both nodes, the summary after sim_node, and what their exits do (launch_demo.plan)."""
    run = launch_demo.plan(**{a: LaunchConfiguration(a).perform(context) for a in ARGUMENTS})
    sim = Node(package='dogclutch_ros', executable='sim_node', name='sim_node',
               output='screen', ros_arguments=run.sim)
    ctl = Node(package='dogclutch_ros', executable='controller_node', name='controller_node',
               output='screen', ros_arguments=run.controller)
    summary = ExecuteProcess(cmd=run.summary, name='summary', output='screen',
                             output_format='{line}')
    return [
        sim, ctl,
        RegisterEventHandler(OnProcessExit(target_action=sim, on_exit=_exited(
            'sim_node', [summary], [LogInfo(msg=f'stopped before the end: no summary; '
                                            f'`dogclutch replay {run.bag}` gives it')], run.bag))),
        RegisterEventHandler(OnProcessExit(target_action=ctl, on_exit=_exited(
            'controller_node', None))),
        RegisterEventHandler(OnProcessExit(target_action=summary, on_exit=_exited(
            'the summary', [Shutdown(reason='sim_node ended, summary written')]))),
    ]


def generate_launch_description():
    """Declare the arguments; the processes follow once they are known (_processes)."""
    share = get_package_share_directory('dogclutch_ros')
    return LaunchDescription([
        DeclareLaunchArgument(
            'params', default_value=os.path.join(share, 'config', 'default.yaml'),
            description='ROS 2 parameter file of both nodes'),
        DeclareLaunchArgument('mode', default_value='constant',
                              description='controller mode: ' + ', '.join(
                                  launch_demo.MODES)),
        DeclareLaunchArgument('record', default_value='',
                              description='recording to write (refused if it exists); '
                              'empty: out/run-YYYYmmdd-HHMMSS-MODE'),
        DeclareLaunchArgument('lockstep', default_value='false',
                              description='run the pair in lockstep (README, "Lockstep")'),
        DeclareLaunchArgument('real_time_factor', default_value='',
                              description="sim_node's real_time_factor; empty: the file's, "
                              '0: as fast as possible'),
        OpaqueFunction(function=_processes),
    ])
