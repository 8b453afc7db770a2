"""ament_python package aliquot_delta_driver: GSK C4-1100 delta robot driver over Modbus RTU/TCP, zone-guarded, with its device emulator."""
import os
from glob import glob

from setuptools import find_packages, setup

package_name = 'aliquot_delta_driver'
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
    description='GSK C4-1100 delta robot driver over Modbus RTU/TCP, zone-guarded, with its device emulator.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'delta_driver = aliquot_delta_driver.node:main',
            'delta_emulator = aliquot_delta_driver.emulator:main'
        ],
        'aliquot.preflight': ['delta_driver = aliquot_delta_driver.preflight:checks'],
    },
)
