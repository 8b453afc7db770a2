"""The emulated aliquoting cell on a full ROS 2 install: `ros2 launch aliquot_planner cell.launch.py`.

The same graph as `make demo` (aliquot_planner/demo.py), which is what runs where ros2 launch is not
available: both emulators, both drivers on their real backends, the coordinator, the sequencer, the
simulated vision, the recorder, the contact monitor, the robots' and zones' markers and the operator panel
(http://127.0.0.1:8080/), every node in the /aliquot namespace with its
config/<node>.yaml. The Modbus RTU line needs a serial device pair: pass serial_emulator/serial_driver (e.g. the
two ends of `socat pty,raw,echo=0,link=/tmp/ttyA pty,raw,echo=0,link=/tmp/ttyB`).
"""
import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, ExecuteProcess
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

NS = "aliquot"


def _cfg(pkg: str, name: str) -> str:
    return os.path.join(get_package_share_directory(pkg), "config", name)


def generate_launch_description() -> LaunchDescription:
    """Emulators, drivers and the cell's nodes."""
    serial_emu = LaunchConfiguration("serial_emulator")
    serial_drv = LaunchConfiguration("serial_driver")
    aubo_port = LaunchConfiguration("aubo_port")
    strategy = LaunchConfiguration("strategy")
    delay = LaunchConfiguration("delay_s")
    args = [
        DeclareLaunchArgument("serial_emulator", default_value="/tmp/ttyA", description="emulator end of the RTU line"),
        DeclareLaunchArgument("serial_driver", default_value="/tmp/ttyB", description="driver end of the RTU line"),
        DeclareLaunchArgument("aubo_port", default_value="30004", description="ARCS emulator TCP port"),
        DeclareLaunchArgument("strategy", default_value="photo", description="photo|stop|photo_motion|motion"),
        DeclareLaunchArgument("delay_s", default_value="4.0", description="delta delay t0 [s]"),
    ]
    emulators = [
        ExecuteProcess(cmd=["delta_emulator", "--register-map", _cfg("aliquot_delta_driver", "delta_modbus.yaml"),
                            "--serial", serial_emu], output="screen"),
        ExecuteProcess(cmd=["aubo_emulator", "--host", "127.0.0.1", "--port", aubo_port], output="screen"),
    ]
    nodes = [
        Node(package="aliquot_delta_driver", executable="delta_driver", namespace=NS, output="screen",
             parameters=[_cfg("aliquot_delta_driver", "delta_driver.yaml"),
                         {"backend": "modbus", "autostart": True, "transport": "rtu", "serial_port": serial_drv}]),
        Node(package="aliquot_aubo_driver", executable="aubo_driver", namespace=NS, output="screen",
             parameters=[_cfg("aliquot_aubo_driver", "aubo_driver.yaml"),
                         {"backend": "arcs", "autostart": True, "port": aubo_port, "login": False,
                          "status_period_s": 0.05, "max_joint_speed_rad_s": 2.5, "max_joint_accel_rad_s2": 12.0}]),
        Node(package="aliquot_planner", executable="coordinator", namespace=NS, output="screen",
             parameters=[_cfg("aliquot_planner", "coordinator.yaml")]),
        Node(package="aliquot_planner", executable="sequencer", namespace=NS, output="screen",
             parameters=[_cfg("aliquot_planner", "sequencer.yaml"),
                         {"strategy": strategy, "delay_s": delay, "autostart": True,
                          "aubo_joint_speed_rad_s": 2.5, "aubo_joint_accel_rad_s2": 12.0}]),
        Node(package="aliquot_planner", executable="sim_vision", namespace=NS, output="screen",
             parameters=[_cfg("aliquot_planner", "sim_vision.yaml")]),
        Node(package="aliquot_planner", executable="recorder", namespace=NS, output="screen",
             parameters=[_cfg("aliquot_planner", "recorder.yaml")]),
        Node(package="aliquot_planner", executable="contact_monitor", namespace=NS, output="screen",
             parameters=[_cfg("aliquot_planner", "contact_monitor.yaml")]),
        Node(package="aliquot_planner", executable="robot_markers", namespace=NS, output="screen",
             parameters=[_cfg("aliquot_planner", "robot_markers.yaml")]),
        Node(package="aliquot_planner", executable="zones_publisher", namespace=NS, output="screen",
             parameters=[_cfg("aliquot_planner", "zones_publisher.yaml")]),
        Node(package="aliquot_planner", executable="operator_panel", namespace=NS, output="screen",
             parameters=[_cfg("aliquot_planner", "operator_panel.yaml")]),
    ]
    return LaunchDescription(args + emulators + nodes)
