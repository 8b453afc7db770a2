# robot_markers node (aliquot_planner/nodes/robot_markers.py): both robots' links and the AUBO's payload as
# visualization_msgs/MarkerArray on /aliquot/robots/markers, from the measured joint states, in frame `cell`.
robot_markers:
  ros__parameters:
    cell_config: ""                   # "" = config/cell.yaml of the checkout
    zones_dir: "build/zones"          # the AUBO base O from zones.json (placement)
    aubo_base_m: [-0.25, 0.0, -1.13]  # used only when zones.json is absent [m, cell]
    frame_id: "cell"
    rate_hz: 10.0                     # at most this often, while joint states come in [Hz]
    lifetime_s: 1.0                   # markers vanish this long after the last one (robots not heard) [s]
    delta_rgba: [0.12, 0.53, 0.90, 0.9]
    aubo_rgba: [0.98, 0.55, 0.00, 0.9]
    payload_rgba: [0.26, 0.63, 0.28, 0.9]
