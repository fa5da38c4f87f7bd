"""Launch sim_node and controller_node on one parameter file, recording a bag."""
import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def generate_launch_description():
    share = get_package_share_directory('dogclutch_ros')
    params = LaunchConfiguration('params')
    lockstep = LaunchConfiguration('lockstep')
    return LaunchDescription([
        DeclareLaunchArgument(
            'params', default_value=os.path.join(share, 'config', 'default.yaml')),
        DeclareLaunchArgument('mode', default_value='constant'),
        DeclareLaunchArgument('record', default_value='dogclutch_run'),
        DeclareLaunchArgument('lockstep', default_value='false',
                              description='run the pair in lockstep (README, "Lockstep")'),
        Node(package='dogclutch_ros', executable='sim_node', name='sim_node', output='screen',
             parameters=[params, {'start_paused': True, 'exit_on_engaged': True,
                                  'record': LaunchConfiguration('record'),
                                  'lockstep': lockstep}]),
        Node(package='dogclutch_ros', executable='controller_node', name='controller_node',
             output='screen', parameters=[params, {'mode': LaunchConfiguration('mode'),
                                          'lockstep': lockstep}]),
    ])
