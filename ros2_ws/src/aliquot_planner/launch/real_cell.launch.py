"""The REAL cell on a full ROS 2 install: `ros2 launch aliquot_planner real_cell.launch.py`.

Run `aliquot preflight` first: it checks everything this file relies on. Both drivers start on their real
backends with config/<driver>.yaml overlaid by config/hardware/<driver>.yaml (the serial device, baud rate,
unit id, the AUBO's address; the AUBO login from the environment variables that file names, exported in this
shell), unconfigured: configure and activate each by hand, then enable (docs/bringup.md). No emulator and no
simulated vision: the lab's vision publishes /aliquot/events/tube_photographed. Every node in /aliquot.
"""
import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

NS = "aliquot"


def _cfg(pkg: str, name: str) -> str:
    return os.path.join(get_package_share_directory(pkg), "config", name)


def _hw(name: str) -> str:
    return os.path.join(get_package_share_directory("aliquot_planner"), "config", "hardware", name)


def generate_launch_description() -> LaunchDescription:
    """Both drivers on the real backends, the coordinator, the sequencer, the recorder, the contact monitor
    and the zones markers; nothing moves until a person enables the drivers and starts the sequencer."""
    strategy = LaunchConfiguration("strategy")
    args = [DeclareLaunchArgument("strategy", default_value="photo", description="photo|stop|photo_motion|motion")]
    nodes = [
        Node(package="aliquot_delta_driver", executable="delta_driver", namespace=NS, output="screen",
             parameters=[_cfg("aliquot_delta_driver", "delta_driver.yaml"), _hw("delta_driver.yaml")]),
        Node(package="aliquot_aubo_driver", executable="aubo_driver", namespace=NS, output="screen",
             parameters=[_cfg("aliquot_aubo_driver", "aubo_driver.yaml"), _hw("aubo_driver.yaml")]),
        Node(package="aliquot_planner", executable="coordinator", namespace=NS, output="screen",
             parameters=[_cfg("aliquot_planner", "coordinator.yaml")]),
        Node(package="aliquot_planner", executable="sequencer", namespace=NS, output="screen",
             parameters=[_cfg("aliquot_planner", "sequencer.yaml"), {"strategy": strategy, "autostart": False}]),
        Node(package="aliquot_planner", executable="recorder", namespace=NS, output="screen",
             parameters=[_cfg("aliquot_planner", "recorder.yaml")]),
        Node(package="aliquot_planner", executable="contact_monitor", namespace=NS, output="screen",
             parameters=[_cfg("aliquot_planner", "contact_monitor.yaml")]),
        Node(package="aliquot_planner", executable="zones_publisher", namespace=NS, output="screen",
             parameters=[_cfg("aliquot_planner", "zones_publisher.yaml")]),
    ]
    return LaunchDescription(args + nodes)
