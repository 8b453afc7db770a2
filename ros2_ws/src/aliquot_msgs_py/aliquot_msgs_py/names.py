"""Topic and service names of the cell (docs/interfaces.md), relative to the NAMESPACE every node runs in."""

NAMESPACE = "/aliquot"

# Events (vision/HMI/sequencer → coordinator, anything → HMI)
TUBE_PHOTOGRAPHED = "events/tube_photographed"
TIP_INSTALLED = "events/tip_installed"
REJECTED = "events/rejected"

# Coordinator outputs
INTERACTION_POINT = "interaction/point"
INTERACTION_PLAN = "interaction/plan"

# Sequencer output: the active zone scenario
SCENARIO = "scenario"

# Drivers
DELTA_JOINT_STATES = "delta/joint_states"
AUBO_JOINT_STATES = "aubo/joint_states"
DELTA_STATUS = "delta/status"
AUBO_STATUS = "aubo/status"
DELTA_TRAJECTORY = "delta/joint_trajectory"
AUBO_TRAJECTORY = "aubo/joint_trajectory"
DELTA_CARTESIAN_TARGET = "delta/cartesian_target"

# Planner
ZONES_MARKERS = "zones/markers"
# Both robots' links and payload from the measured joints (robot_markers), beside the zones
ROBOT_MARKERS = "robots/markers"

# Contact monitor
CONTACTS = "monitor/contacts"
# The interlock: a ProtectiveStop here stops both robots (drivers latch a fault until an explicit enable)
PROTECTIVE_STOP = "safety/protective_stop"

# Absolute: the ROS-wide diagnostics topic
DIAGNOSTICS = "/diagnostics"

# Services
SEQUENCER_START = "sequencer/start"
SEQUENCER_PAUSE = "sequencer/pause"
SEQUENCER_RESUME = "sequencer/resume"
SEQUENCER_STOP = "sequencer/stop"
COORDINATOR_RESET = "coordinator/reset"

ROBOTS = ("delta", "aubo")
FRAME_CELL = "cell"
FRAME_AUBO_BASE = "aubo_base"


def robot_topic(robot: str, leaf: str) -> str:
    """`<robot>/<leaf>` for robot in ROBOTS (e.g. robot_topic('aubo', 'status') == AUBO_STATUS)."""
    if robot not in ROBOTS:
        raise ValueError(f"unknown robot {robot!r}; expected one of {ROBOTS}")
    return f"{robot}/{leaf}"


DRIVER_SERVICES = ("enable", "stop", "claim_control")


def driver_service(robot: str, leaf: str) -> str:
    """`<robot>_driver/<leaf>`: the drivers' services, leaf 'enable' (SetBool), 'stop' (Trigger) or
    'claim_control' (rcl_interfaces/SetParametersAtomically: holder, lease_s, release)."""
    if robot not in ROBOTS:
        raise ValueError(f"unknown robot {robot!r}; expected one of {ROBOTS}")
    if leaf not in DRIVER_SERVICES:
        raise ValueError(f"unknown driver service {leaf!r}; expected one of {DRIVER_SERVICES}")
    return f"{robot}_driver/{leaf}"


def absolute(name: str) -> str:
    """The fully qualified name of a relative topic or service (names starting with / stay as they are)."""
    return name if name.startswith("/") else f"{NAMESPACE}/{name}"


#: Every topic of the cell and its message type (the recorder and the bag report use this table).
TOPIC_TYPES = {
    TUBE_PHOTOGRAPHED: "std_msgs/msg/String",
    TIP_INSTALLED: "std_msgs/msg/String",
    REJECTED: "std_msgs/msg/String",
    INTERACTION_POINT: "geometry_msgs/msg/PointStamped",
    INTERACTION_PLAN: "std_msgs/msg/String",
    SCENARIO: "std_msgs/msg/String",
    DELTA_JOINT_STATES: "sensor_msgs/msg/JointState",
    AUBO_JOINT_STATES: "sensor_msgs/msg/JointState",
    DELTA_STATUS: "std_msgs/msg/String",
    AUBO_STATUS: "std_msgs/msg/String",
    DELTA_TRAJECTORY: "trajectory_msgs/msg/JointTrajectory",
    PROTECTIVE_STOP: "std_msgs/msg/String",
    AUBO_TRAJECTORY: "trajectory_msgs/msg/JointTrajectory",
    DELTA_CARTESIAN_TARGET: "geometry_msgs/msg/PointStamped",
    ZONES_MARKERS: "visualization_msgs/msg/MarkerArray",
    CONTACTS: "std_msgs/msg/String",
    ROBOT_MARKERS: "visualization_msgs/msg/MarkerArray",
    DIAGNOSTICS: "diagnostic_msgs/msg/DiagnosticArray",
}
