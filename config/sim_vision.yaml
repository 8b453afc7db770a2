# Simulated vision node (aliquot_planner.nodes.sim_vision): publishes events/tube_photographed when aubo/status
# shows the AUBO IDLE at the photography point (once per arrival). Start:
#   sim_vision --ros-args --params-file config/sim_vision.yaml
/**:
  ros__parameters:
    source: "seeded"              # seeded (numpy Generator with `seed`) | file (tubes_file, YAML or CSV)
    seed: 0
    tubes_file: ""
    repeat: true                  # source=file: start again after the last tube (ids get '#<round>')
    tube_id_prefix: "T"
    cell_config: ""               # "" = config/cell.yaml of the checkout
    photo_point_m: [0.0]          # [x, y, z] in `cell` [m]; a single value = layout.photo_point_m of cell.yaml
    tolerance_m: 0.01             # the tube is "at the point" within this distance [m]
    rearm_m: 0.03                 # a new arrival needs the pose to have left this radius first [m]
    settle_s: 0.0                 # IDLE at the point for this long before the photograph [s]
    tool_point: "tube_mouth"      # tube_mouth: status pose_m (flange centre P) + gripper geometry along the flange
                                  # normal from the status joints (cell.yaml aubo.payload); pose: pose_m itself
    recheck_period_s: 0.1
    # Seeded model: 13 mm bore tubes after centrifuging; the aliquots come from the top fraction.
    surface_min_m: 0.050          # liquid surface above the tube bottom, uniform [m]
    surface_max_m: 0.085
    top_fraction_min_m: 0.020     # thickness of the top fraction, uniform [m]
    top_fraction_max_m: 0.040
    bore_radius_m: 0.0065
    boundary_margin_m: 0.003      # liquid left above the fraction boundary [m]
    aliquot_volumes_m3: [2.0e-7, 2.5e-7, 5.0e-7]   # 200, 250, 500 ul, one chosen per tube
    max_aliquots: 8
