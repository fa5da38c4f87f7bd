"""ament_python package: colcon builds it; pip installs it into .venv as well."""
from glob import glob

from setuptools import find_packages, setup

package_name = 'dogclutch_ros'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
        ('share/' + package_name + '/launch', glob('launch/*.launch.py')),
    ],
    install_requires=['setuptools'],
    extras_require={'test': ['pytest']},      # colcon test runs pytest only when it sees this
    zip_safe=True,
    maintainer='dogclutch_ros maintainers',
    maintainer_email='dogclutch@example.com',
    description='Real-time dog clutch engagement simulation (hybrid automaton) for ROS 2',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'dogclutch = dogclutch_ros.cli:main',
            'sim_node = dogclutch_ros.entry:sim_node',
            'controller_node = dogclutch_ros.entry:controller_node',
        ],
    },
)
