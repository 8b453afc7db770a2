"""ament_python package aliquot_aubo_driver: AUBO-i5 driver over the ARCS JSON-RPC interface, zone-guarded, with a controller emulator."""
import os
from glob import glob

from setuptools import find_packages, setup

package_name = 'aliquot_aubo_driver'
here = os.path.dirname(os.path.abspath(__file__))


def _rel(pattern):
    """Files matching pattern relative to this package, for data_files."""
    return sorted(os.path.relpath(f, here) for f in glob(os.path.join(here, pattern)))


setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    package_data={package_name: ['data/*']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', _rel('config/*.yaml')),
        ('share/' + package_name + '/launch', _rel('launch/*.py')),
    ],
    install_requires=['setuptools'],
    zip_safe=False,
    maintainer='Aliquot cell team',
    maintainer_email='dev@aliquot-cell.example',
    description='AUBO-i5 driver over the ARCS JSON-RPC interface, zone-guarded, with a controller emulator.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'aubo_driver = aliquot_aubo_driver.node:main',
            'aubo_emulator = aliquot_aubo_driver.emulator:main'
        ],
        'aliquot.preflight': ['aubo_driver = aliquot_aubo_driver.preflight:checks'],
    },
)
