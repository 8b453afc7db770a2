"""ament_python package aliquot_planner: Offline planner (kinematics, workspaces, safety zones, placement, ZoneGuard), coordinator, sequencer and cell tools."""
import os
from glob import glob

from setuptools import find_packages, setup

package_name = 'aliquot_planner'
here = os.path.dirname(os.path.abspath(__file__))


def _rel(pattern):
    """Files matching pattern relative to this package, for data_files."""
    return sorted(os.path.relpath(f, here) for f in glob(os.path.join(here, pattern)))


setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    package_data={package_name: ['data/*', 'panel/static/*']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', _rel('config/*.yaml')),
        ('share/' + package_name + '/config/hardware', _rel('config/hardware/*.yaml')),
        ('share/' + package_name + '/launch', _rel('launch/*.py')),
    ],
    install_requires=['setuptools'],
    zip_safe=False,
    maintainer='Aliquot cell team',
    maintainer_email='dev@aliquot-cell.example',
    description='Offline planner (kinematics, workspaces, safety zones, placement, ZoneGuard), coordinator, sequencer and cell tools.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'aliquot = aliquot_planner.cli.main:main',
            'coordinator = aliquot_planner.nodes.coordinator:main',
            'zones_publisher = aliquot_planner.nodes.zones_publisher:main',
            'sequencer = aliquot_planner.nodes.sequencer:main',
            'sim_vision = aliquot_planner.nodes.sim_vision:main',
            'recorder = aliquot_planner.nodes.recorder:main',
            'contact_monitor = aliquot_planner.nodes.contact_monitor:main',
            'operator_panel = aliquot_planner.nodes.operator_panel:main',
            'robot_markers = aliquot_planner.nodes.robot_markers:main',
        ],
    },
)
