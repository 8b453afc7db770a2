# The aliquoting cell: geometry of both robots, the table, the zone build and the layout (Figure 26).
# SI units; every key names its unit. Defaults are the values of Khalapyan et al., Machines 2025, 13, 310
# (Sections 2, 5 and 6) unless a comment gives another source or the reason for a choice the paper left open.
# Frame `cell`: origin at the centre of the delta's fixed base, z up, x toward the dosing side of the table.
# The sections delta, aubo, table and zones feed the zone build; their hash (config_sha256) ties a zones
# artifact to this file, so the drivers refuse an artifact built from other geometry.

delta:
  # Section 5: a = 560 mm, c = 95 mm, d = 400 mm, e = 960 mm (Fig. 4).
  base_side_a_m: 0.560        # side of the fixed-base triangle; the drive axes A_i sit at its side midpoints
  platform_side_c_m: 0.095    # side of the platform triangle; the rod ends C_i sit at its vertices
  upper_arm_d_m: 0.400        # drive-arm length |A_i B_i|
  rod_e_m: 0.960              # parallelogram rod length |B_i C_i|
  # Not given in the paper: the spacing of the two rods of each parallelogram (B_i1 B_i2 = C_i1 C_i2 = h).
  # 80 mm is the ball-joint spacing of delta robots of this size (GSK C4 photographs; ABB IRB 360 ~ 70 mm).
  parallelogram_width_h_m: 0.080
  # Drive-angle range. Not given in the paper; theta = 0 is a horizontal arm, positive is downward.
  # Zones engineer: -57.3 deg (-1.0 rad) up puts the top of the workspace on the axis at z = -0.5675 m, the
  # paper's home P_h = (0, 0, -570 mm) (Eq. 26); +108.9 deg (1.9 rad) down lets the arm fold far enough
  # that the ball joints, not the drive, bound the workspace's rim (as on the real robot).
  joint_min_rad: -1.0
  joint_max_rad: 1.9
  # Ball-joint opening: the largest skew of a parallelogram, the angle between a rod and the plane normal to
  # its ball studs' axis (B_i1 - B_i2). Not in the paper. The cups turn freely about the studs, so the rods'
  # swing in the arm's plane is not limited; their sideways deflection is. Ratings of delta ball joints are
  # 40-50 deg. 48 deg puts Eq. 23's x_O at -249 mm, the paper's -250 mm (45: -284, 46: -272, 47: -260,
  # 50: -227), and the delta's reach in x is the same over a band of heights (~0.7 m from z = -0.6 to
  # -1.04 m; the C4-1100 is rated for an 1100 mm working diameter). A 45 deg cone of the rods about the
  # vertical (the model before) left 0.40 m^3 and 0.19 m of inscribed radius at z = -0.80 m, outside the
  # paper's Figure 26 sites.
  ball_joint_max_skew_rad: 0.8378
  # Dosing head below the platform centre P (its tip is the point that meets the tube), Fig. 1 item 3.
  tool_length_m: 0.150
  # Spherocylinder radii (Fig. 8), each the half-width of the part plus its clearance:
  link_radius_m:
    upper_arm: 0.045          # cast drive arm ~70 mm wide + 10 mm clearance
    rod: 0.020                # carbon rods ~20 mm diameter + 10 mm clearance
    platform: 0.065           # platform plate spans the C_i triangle (~55 mm circumradius) + 10 mm clearance
    tool: 0.035               # dosing head body ~50 mm diameter + 10 mm clearance
  # Minimum distance between non-adjacent link axes for the link-intersection check (ref. [26]).
  min_link_clearance_m: 0.0

aubo:
  # Section 5: L0 = 125, L1 = 140, L2 = 430, L3 = 375, L3' = 125, L4 = 108, L5 = 106, L6 = 102 mm (Fig. 5).
  # The paper prints the symbol L3 for two lengths: the forearm (375 mm) and the elbow's lateral step back
  # (125 mm), here L3 and L3b. The net lateral offset L1 - L3b + L5 = 121 mm matches the AUBO-i5's 121.5 mm.
  L0_m: 0.125                 # base to the shoulder joint centre D (vertical)
  L1_m: 0.140                 # shoulder lateral offset D -> E (along the joint-2 axis)
  L2_m: 0.430                 # upper arm E -> F
  L3_m: 0.375                 # forearm K -> J
  L3b_m: 0.125                # elbow lateral step back F -> K (the paper's second "L3")
  L4_m: 0.108                 # wrist link G -> H (perpendicular to the forearm, turned by theta4)
  L5_m: 0.106                 # wrist lateral offset J -> G (along the joint-4 axis)
  L6_m: 0.102                 # flange link H -> P
  # AUBO-i5 datasheet: +-175 deg on all six joints. theta2 is measured from the horizontal here (paper's
  # Eq. 10: F = E + L2 (c1 c2, s1 c2, s2)), so the arm can fold down only as far as the table allows.
  joint_min_rad: [-3.054, -3.054, -3.054, -3.054, -3.054, -3.054]
  joint_max_rad: [3.054, 3.054, 3.054, 3.054, 3.054, 3.054]
  # Orientation limits: delta_alpha for carrying a rack (Eq. 16), delta_beta for a tube (Eq. 17), pi/36.
  delta_alpha_rad: 0.0872665
  delta_beta_rad: 0.0872665
  # Spherocylinder radii (Fig. 8): AUBO-i5 link tubes are ~120 mm (base) to ~80 mm (wrist) in diameter.
  link_radius_m:
    base: 0.075               # O -> D
    shoulder: 0.065           # D -> E
    upper_arm: 0.060          # E -> F
    elbow: 0.055              # F -> K
    forearm: 0.050            # K -> J
    wrist1: 0.045             # J -> G
    wrist2: 0.045             # G -> H
    flange: 0.040             # H -> P
  # What the AUBO carries, as spherocylinders fixed to its flange (kinematics/payload.py), in the zones, the
  # guard, the plan check and the contact monitor, switched by what the Scenario says it carries. Not in the
  # paper; each value is ours, with its reason. One place: the sequencer and the vision read them from here.
  payload:
    gripper_length_m: 0.16    # flange centre P to the held tube's axis along the flange normal: a 2-finger
                              # parallel gripper (~60 mm body) with 100 mm fingers. At 0.10 m the dosing head
                              # (r 35 mm) inside the tube passed 25 mm from the flange, less than the drivers'
                              # separation check needs (the AUBO grown by its travel before it stops, ~30 mm)
    gripper_radius_m: 0.020   # fingers ~20 mm across + 10 mm clearance (the link-radius rule of the arm)
    tube_length_m: 0.10       # 13 x 100 mm blood-collection tube (Section 2)
    tube_radius_m: 0.0165     # 13 mm tube: 6.5 mm + 10 mm clearance
    grip_below_mouth_m: 0.05  # the fingers close at the tube's middle, below its cap seat
    tube_bore_radius_m: 0.0055  # inner radius of a 13 mm tube (0.75 mm wall): the dosing tip meets it inside
    rack_length_m: 0.30       # a 5 x 10 rack of 13 mm tubes, ~300 mm long
    rack_radius_m: 0.060      # its 100 mm height / 2 + 10 mm clearance

table:
  # Section 6.1: a table of about 150 x 110 cm, the delta mounted above its centre.
  # Zones engineer: the 110 cm side runs along x. Section 6.1 puts the AUBO "in the center of the left half of
  # the table"; with O_x = -250 mm (Eq. 23, paper) that half is ~0.5 m wide, i.e. the table is ~1.1 m in x
  # (the left half's centre is then -275 mm); the 150 cm side runs along y, between the new- and the
  # spent-tube racks of Fig. 26 (y = +-0.45 m in `layout:`).
  size_x_m: 1.10
  size_y_m: 1.50
  centre_xy_m: [0.0, 0.0]
  # The table surface height is z_O (Eq. 25), where the AUBO base stands; null = computed by the zone build.
  surface_z_m: null
  # The guard checks every link against the table (and the fixtures below) by the exact distance from its
  # capsule to the box, not by cells (zones/obstacles.py). The link radii already hold 10 mm of clearance
  # each (the radius rule above); this is the least further gap to the table's surface: 5 mm covers the
  # AUBO's repeatability (+-0.02 mm), the table's flatness over 1.5 m (~1-2 mm) and its height's measurement.
  clearance_m: 0.005
  depth_m: 0.75               # the box reaches this far below the surface (the table's frame and the floor)
  # Fixed fixtures no link may enter, boxes [m, cell]: {name, min_m: [x, y, z], max_m: [x, y, z]}. None in
  # Figure 26 beyond the racks and the tip and tube holders, which the robots reach into by design.
  fixtures: []

zones:
  delta_m: 0.05               # approximation accuracy delta of Eq. 18 (Section 5 uses 50 mm)
  delta_position_step_m: 0.025  # grid step of the delta's end-effector positions (set A of Fig. 9)
  # Joint-space steps of the AUBO enumeration (lattice k*step, which holds 0 and +-pi/2 when the step divides
  # pi/2): the free 5-D lattice, the 4-D tube sub-manifolds (alpha = pi/2) and the 3-D rack one (alpha = 0).
  aubo_joint_step_rad: 0.2617993877991494   # 15 deg
  aubo_tube_step_rad: 0.2617993877991494    # 15 deg (10 deg: 2 s more of the build for <= 10 % more tube zone B)
  aubo_rack_step_rad: 0.08726646259971647   # 5 deg (3 deg took 5.4 s of the build for 0.5-3 % more rack zone B)
  # Table 1's AUBO workspaces W come from a per-cell search (zones/reach.py): 'touch' (default) counts a cell
  # when an admissible configuration puts P at its centre or at one of its 8 corners, i.e. the cells the
  # workspace meets: the paper's W holds the cells (Eq. 18) of the P of its joint lattice, which for a fine
  # lattice are exactly those (+8-16 % over 'centre', the cells whose centre it holds). Table 1 only; the
  # guard uses the zones B.
  aubo_workspace_membership: touch
  # The redundancy left once P is fixed is sampled on this step: the
  # (theta5, phi = theta2+theta3+theta4) lattice for 'none', a 1-D one for 'tube' (alpha = pi/2 exactly).
  # Halving it (20 -> 10 deg) changes no Table 1 entry by more than 2 % (bench/zones.py --convergence).
  # 'rack' (Eq. 16, alpha <= delta_alpha) tries alpha = 0 (theta5 = phi = +-pi/2), then this many (theta5, phi)
  # offsets on the rim of the 5 deg cone and half as many at half its radius: +3 / +6 / +8 % rack volume over
  # alpha = 0 alone; 16 changes no entry by more than 0.1 % (test_zones_reach). 0 = alpha = 0 only.
  aubo_rack_cone_ring: 8
  aubo_redundancy_step_rad: 0.3490658503988659   # 20 deg
  # Speed only: every cell is first searched on a lattice this many times coarser (60 deg, a subset of the
  # 20 deg one), then only the cells lacking a bit that a face neighbour has are searched on the fine lattice,
  # until nothing changes. 2.6x faster; on the full build it misses 1 cell of 17,930 in one entry and adds
  # none (test_zones_reach checks equality on a reduced problem). 1 = search every cell on the fine lattice.
  aubo_redundancy_coarse_factor: 3
  home_tolerance_m: 0.01        # servo tolerance around P_h for the delta's home zone (keep-in)
  # O and P_h (Eqs. 23-26): 'refined' bisects the extremes off the lattices (zones/extremes.py: O = (-249, 0,
  # -1042) mm at any step, so Table 1 converges within 0.3 % on halving the position step); 'lattice' takes them
  # from the position and joint lattices as printed (they move with the steps: halving the position step moves
  # O by 25 mm and the table a cell, and the dosing entries went to 0). See zones/README.md, "Placement".
  placement: refined
  # The guard's delta zones (dosing, interaction) inflate every link by this, so that a platform between the
  # 25 mm position lattice points keeps its cells inside; the delta keeps in and the AUBO keeps out of the
  # same inflated zone, so any value is safe: larger admits more delta paths, smaller leaves the AUBO more.
  guard_margin_m: 0.02
  # The guard's dosing zone is the work safety zone of the delta's dosing work at the layout's sites (tips,
  # small tubes, the moves between, zones/dosing_work.py), each link inflated by this: the tip's path error
  # (the delta's xy limit is 1 mm, Section 6) and the guard's sampling between build samples (5 mm apart,
  # links moving < 10 mm) stay inside. Table 1's dosing column keeps the paper's x >= 0 half.
  dosing_work_tolerance_m: 0.02
  # Scenario 2's delta positions keep their links out of the cells of the AUBO's first this-many links swept
  # over theta1 (its pedestal: base and shoulder, which no joint but theta1 moves and every configuration
  # holds somewhere on that sweep). 1 (the base alone) leaves the delta's zone free to hug the shoulder's
  # sweep, where one cell shuts the AUBO out of a sector of theta1: Table 1's dosing column then fell 3-5 %
  # at each halving of the position step (not converged). 2 converges within 0.7 %.
  delta_keep_off_aubo_links: 2
  threads: 2                    # worker threads of the compiled AUBO enumeration

layout:
  # The sites the cell runs (sequencer, DES, plan check, demo), in `cell` [m]; AUBO points are tube mouths,
  # delta points tool tips. The guard's dosing zone is built from the delta's sites (zones/dosing_work.py) and
  # the artifact's hash covers this section: a change rebuilds the zones.
  # Figure 26 gives: the table (150 x 110 cm), the delta's release point at the new tips (150, 450) mm and the
  # photography point's y1 = 500 mm; the other sites are drawn, not dimensioned. With the Figure 26 sites
  # (photo (0, 0.50), new tips (0.15, 0.45), used tips (0.45, 0.10), small tubes (0.45, -0.25), racks at
  # (-0.35, +0.45 / -0.40)) the offline plan check finds 10-20 refusals and contacts of 47-75 mm (rod 3a in the
  # AUBO's elbow: the delta at its new tips hangs chain 3's rods over the AUBO's reach toward y = +0.5), in
  # `interaction` and in `dosing` alike. The compact sites below pass it in `interaction` (sequencer.yaml
  # use_dosing_scenario: false), payload included, and pass the drivers' separation check (each robot's
  # motions against the other grown by its travel before it stops, `safety:`) at state ages up to 60 ms: the
  # photography point at (0.12, 0.25) keeps the AUBO's raised upper arm clear of chain 1's rods during the
  # meeting, the new tips at (0.30, 0.20) keep chain 3's rods clear of it at the new rack. Each moved from
  # Figure 26 by (mm, in xy): photo point 277, new tips 335, used tips 219, small tubes 269, new rack 36,
  # spent rack 36 (zones/README.md, "Layout").
  # Heights: the table surface is z_O = -1.042 m (the refined placement); every site at -0.85 m keeps a 100 mm
  # tube held at the photography point 92 mm above it and the dosing head (r 35 mm, 30 mm descents) >= 27 mm
  # clear of it (exact distance); the rack mouths at -0.87 m are a 100 mm tube in a rack with a 72 mm floor.
  photo_point_m: [0.12, 0.25, -0.85]        # where the AUBO holds a tube for the camera (tube mouth)
  interaction_direction: [0.0, -1.0, 0.0]   # unit vector of the red line, toward the spent rack
  interaction_segment_length_m: 0.40        # usable length of the red line from the photography point
  new_rack_m: [-0.37, 0.42, -0.87]          # rack of new tubes (bottom left in Fig. 26); tube mouths
  spent_rack_m: [-0.37, -0.37, -0.87]       # rack of spent tubes (top left); tube mouths
  new_tips_m: [0.30, 0.20, -0.85]           # tip pick-up: the delta's release point of Section 6.2
  used_tips_m: [0.36, -0.10, -0.85]         # tip drop: outside the AUBO's arc from the line to the spent
                                            # rack (at (0.25, -0.04) its tube passed 9 mm from the tool)
  small_tubes_m: [0.32, 0.00, -0.85]        # where the delta dispenses aliquots: to +x of the line, so that the
                                            # dosing head leaving the tube moves away from it (toward -y as the
                                            # AUBO's tube, at (0.21, -0.10) it came 14 mm into the tube's rim)
  # tip height before the descent into the held tube and after the withdrawal: 80 mm above the mouth, so the
  # dosing head's capsule (r 35 mm) clears the tube's (r 16.5 mm) as the tube moves off (at 50 mm: -1.5 mm);
  # at -0.76 m the tip is at the top of the delta's reach around the photography point, and the line of
  # interaction would be usable for 75 mm of its 400 mm only
  delta_approach_z_m: -0.77

figure26:
  # The paper's own sites (Figure 26 and Section 6.2), kept as data: the Section 6.2 worked case (release point
  # (150, 450) mm, y1 = 500 mm, the red line along -y) is checked on them (interaction tests, `aliquot
  # interaction solve --config` with these as `layout:`). The cell runs `layout:` above; why it differs, there.
  photo_point_m: [0.0, 0.50, -0.95]
  interaction_direction: [0.0, -1.0, 0.0]
  interaction_segment_length_m: 0.40
  new_rack_m: [-0.35, 0.45, -0.92]
  spent_rack_m: [-0.35, -0.40, -0.92]
  new_tips_m: [0.15, 0.45, -0.95]
  used_tips_m: [0.45, 0.10, -0.95]
  small_tubes_m: [0.45, -0.25, -0.95]
  delta_approach_z_m: -0.90

dynamics:
  # Section 6: dynamic model of the delta (the paper's Simscape model, Figs. 22-24) for the tracking-error
  # check of the interaction strategies. Lumped rigid-body model, three DC motors with gearboxes, a PID angle
  # loop per joint. The paper gives the motor data only; masses are estimates of the C4-1100's parts (the
  # paper notes its inertia estimate was "somewhat overestimated", Section 7), each with its reason.
  gravity_m_s2: 9.81
  mass:
    upper_arm_kg: 0.55            # 400 mm cast-aluminium drive arm, ~40 x 30 mm hollow section + hub
    upper_arm_com_m: 0.16         # its centre of mass from the drive axis (hub end is heavier than the elbow)
    upper_arm_inertia_kg_m2: 0.021  # about the drive axis: m com^2 (0.0141) + a 400 mm bar about its centre m d^2/12 (0.0073)
    parallelogram_kg: 0.30        # two 960 mm carbon rods (~80 g each) + 4 ball cups and 2 spring pairs
    # Each parallelogram's mass is split between the elbow and the platform. 1/2 keeps its total mass and
    # centre of mass (so the gravity torque is exact) and its translational kinetic energy; only the rods'
    # slow swing about their own centre is dropped (<= m e^2 w^2 / 24).
    rod_fraction_at_elbow: 0.5
    platform_kg: 0.35             # the triangular platform plate with its 6 ball studs (c = 95 mm)
    dosing_head_kg: 0.60          # the pipetting head of Fig. 1 (item 3) with its tip and tubing
    payload_kg: 0.0               # aspirated liquid (< 10 g) is negligible
  motor:
    # Section 6: 12 V, 10 W rated mechanical load, L = 0.01 H, rotor 2e-4 kg m^2, damping 5e-6 N m s/rad,
    # 2500 rpm at rated load. These are the defaults of Simscape's DC Motor block parameterised "by rated
    # power, rated speed and no-load speed"; the paper omits the no-load speed, so we take that block's
    # default, 4000 rpm. Then k = V / w_noload and R = k (V - k w_rated) / (P / w_rated) (motor.py).
    voltage_V: 12.0
    rated_power_W: 10.0
    rated_speed_rpm: 2500.0
    no_load_speed_rpm: 4000.0
    inductance_H: 0.01
    rotor_inertia_kg_m2: 2.0e-4
    damping_N_m_s_per_rad: 5.0e-6
  # Gearbox between motor and drive arm. 120 lies inside the bounds motor.gear_ratio_bounds() gives over the
  # workspace grid (`aliquot dynamics stability` prints them): the worst gravity torque (~7.0 N m) within 70 %
  # of the current-limited peak torque needs N >= ~116; 300 mm/s in the worst pose and direction (~2.1 rad/s
  # at the arm) within the rated 2500 rpm allows N <= ~125.
  gear_ratio: 120.0
  gear_efficiency: 1.0            # ideal gearbox: the paper's Simscape model has no gear losses either
  drive:
    voltage_limit_V: 12.0         # the supply; the controlled voltage source saturates here
    current_limit_A: 3.0          # drive current limit, ~2.25 x rated current (1.33 A), below stall (3.56 A)
  pid:
    # Angle loop per joint, error in rad at the arm, output in V. Gains inside the admissible region of
    # stability.py (all grid positions and reflected inertias stable with PM >= 45 deg, GM >= 10 dB).
    # Worst case over the workspace grid: PM 49 deg, GM 15 dB, crossover 70-84 rad/s. Scaling all three
    # gains together: stable for 0.09x..6.3x, admissible (margins kept) for 0.40x..1.26x (`aliquot dynamics stability`).
    kp_V_per_rad: 5000.0
    ki_V_per_rad_s: 30000.0
    kd_V_s_per_rad: 250.0
    derivative_filter_rad_s: 400.0   # first-order filter on the D term
    rate_hz: 1000.0                  # controller sample rate (ZOH); the plant is integrated at 2x this
  limits:
    # Section 6: accuracy limits of the interaction.
    xy_error_interaction_m: 0.001   # pipette stays aligned in the tube during the interaction
    z_error_aspiration_m: 0.0002    # depth error while aspirating
  trajectory:
    # Section 6.1 stages: I 300 mm/s to the photography point, II 90 mm/s down into the tube, III 3 mm/s
    # aspiration, IV 90 mm/s out, V 300 mm/s to the dosing area while lowering. Depths are ours (see report).
    speed_fast_m_s: 0.300
    speed_descent_m_s: 0.090
    speed_aspiration_m_s: 0.003
    accel_fast_m_s2: 1.0          # stages I and V: within the drives' torque (stall ~10 N m at the arm)
    accel_slow_m_s2: 0.3          # stages II-IV: the pipette is in the tube; gentle for the xy limit
    tube_mouth_below_approach_m: 0.05   # layout.delta_approach_z_m is 50 mm above the tube mouth
    liquid_below_mouth_m: 0.020   # stage II ends "slightly below the upper liquid level"
    aspiration_depth_m: 0.04571   # stage III length; chosen so Experiment 1 lasts the paper's 21.94 s
    dosing_height_above_mouth_m: 0.01   # stage V ends 10 mm above the small tube's mouth
    # The serial robot along the red line (Section 6.2): a = 10 mm/s^2, v1 = 37.5 mm/s, starts at t1.
    tube_accel_m_s2: 0.010
    tube_speed_m_s: 0.0375
    tube_start_s: 0.53
    delays_s: {fig31: 9.0, fig38: 9.0, fig41: 6.0}
    # The layout the paper's durations imply (`aliquot dynamics run --layout paper`): its savings (0.48 s for
    # 212 mm of relocation, 1.90 s in motion) equal the stage-V distance saved at 300 mm/s, so the dosing site
    # lies along the red line; Exp. 4 and 5 both imply that the tube brakes at ~0.72 m. Fitted: the
    # aspiration depth to Exp. 1 (21.94 s) and the dosing distance to Exp. 3 (20.04 s). Then Exp. 2 gives
    # 30.44 s (paper 30.46), Exp. 4 28.98 s (28.94) and Exp. 5 25.66 s (25.66 implied).
    paper_layout:
      segment_length_m: 0.72
      dosing_distance_along_line_m: 0.9023
      aspiration_depth_m: 0.04544

timing:
  # The delta's and the tube's timing model for the coordinator's delay predictor (Section 6.2 step 4).
  # Speeds are the paper's; the durations it leaves open are estimates, which the predictor corrects from the
  # events it sees (Section 7 found the model's durations too long on the real robots).
  delta_free_speed_mps: 0.300        # Section 6.1, segments I and V of Fig. 27: free moves (v0 of Eq. 31)
  delta_approach_speed_mps: 0.090    # Section 6.1, segments II and IV: descent into and withdrawal from a tube
  delta_aspiration_speed_mps: 0.003  # Section 6.1, segment III: the pipette follows the liquid down
  tube_accel_mps2: 0.010             # Section 6.2: a = g/1000, a tube tilt of 3.4 arcmin, no sloshing
  tube_speed_mps: 0.0375             # Section 6.2: v1, the tube's top speed
  aspiration_margin_m: 0.002         # stop this far above the lowest level so the next fraction stays put
  photo_analysis_s: 0.30             # photograph to levels known (camera + segmentation); t1 = stamp + this
  small_tube_pitch_m: 0.020          # spacing of the small tubes the delta dispenses into (free move each)
  small_tube_descent_m: 0.030        # descent into a small tube at the approach speed, and back up
  dispense_rate_m3ps: 2.0e-7         # 200 uL/s: dispensing pump rate (not in the paper; pipette datasheet order)
  dispense_settle_s: 0.30            # drip settling after each aliquot
  tip_descent_m: 0.030               # descent onto a tip / into the tip drop at the approach speed, and back up
  tip_drop_s: 0.50                   # ejecting the used tip
  tip_pick_s: 0.80                   # pressing a new tip on
  # Speed profiles. `profile` selects the set every consumer (coordinator, sequencer, `aliquot experiments`)
  # runs: section6 = the values above (the paper's Section 6 model, MATLAB); lab = those values overlaid with
  # profiles.lab (the real robots of Section 7 / Table 2, which the paper does not give). A profile may also set
  # the cycle's AUBO keys of config/sequencer.yaml (aubo_*, delta_fast_accel_mps2).
  profile: section6
  profiles:
    lab:
      # Datasheet values where the datasheets give one; every other value is ASSUMED (the paper gives no
      # speeds for Section 7), with why. One value is FITTED, on Table 2's baseline row only (interaction at the
      # photographing point, 2 s and 4 s): `aliquot experiments --profile lab --fit` refits it and prints the
      # prediction error of the other six numbers.
      aubo_free_speed_mps: 1.0         # ASSUMED, below the AUBO-i5 datasheet's tool speed (<= 2.8 m/s, ref. [27]):
                                       # its joint speed (150 deg/s) binds first on these routes; 1 m/s keeps
                                       # every free move within the driver's 2.5 rad/s (offline plan check)
      aubo_free_accel_mps2: 2.0        # ASSUMED: the datasheet gives no tool acceleration; a cautious lab value
      aubo_rack_speed_mps: 0.25        # ASSUMED: slow enough to enter a rack position without touching its walls
      delta_free_speed_mps: 1.0        # ASSUMED: the C4-1100's rated speed is not in our sources; 1 m/s with a tip on
      delta_fast_accel_mps2: 5.0       # ASSUMED: a light dosing head; keeps the tip's lag small
      delta_approach_speed_mps: 0.30   # ASSUMED: Section 7 says the lab relaxed the model's accuracy limits
      delta_aspiration_speed_mps: 0.05 # ASSUMED: the lab's intake was simulated (Section 7), not paced by a pump
      tube_accel_mps2: 1.0             # ASSUMED: the lab's tubes were carried well above Section 6's g/1000
      tube_speed_mps: 0.359            # FITTED on the baseline row (see above); the filled and the spent tube's v1

safety:
  # The drivers' interference check in `interaction` (aliquot_planner.guarded.separation) and the contact
  # monitor's interlock. Not a zone section: changing it does not rebuild the zones artifact.
  min_separation_m: 0.010           # least clearance between any link of the two robots, payload included, outside
                                    # the meeting: the link radii already carry 10 mm of clearance each; 10 mm more
                                    # keeps a measured gap of 0 (contact) a full centimetre beyond what is accepted
  meeting_corridor_radius_m: 0.04   # the meeting: the delta's tool and the held tube are exempt from each other
                                    # only while both are this close (horizontally) to the line of interaction
                                    # (layout: photo_point_m along interaction_direction). The meeting keeps
                                    # both on the line within 1 mm (dynamics: xy_error_interaction_m); 40 mm
                                    # admits the vision's placement error, and nowhere else is the pair exempt
  peer_state_max_age_s: 1.0         # the other robot's joint_states older than this: no switch, no interaction
                                    # motion. Safe at any value: the growth below uses the state's actual age;
                                    # 1 s rides out the seconds-long stalls of a loaded machine (0.52 s seen)
  scenario_confirm_timeout_s: 4.0   # a two-phase switch unconfirmed by the other driver this long is refused
                                    # (below the sequencer's 5 s wait; 2 s timed out at load average 30)
  # What each robot's links can travel before it stops, the growth of the other robot in the check:
  # per link min(link_speed_m_s, the kinematic bound of joint_speed_rad_s at its measured pose) x (state age +
  # stop_time_s). Each driver keeps its own links at or below its link_speed_m_s in `interaction` and refuses
  # to configure with a max_joint_speed_rad_s above its joint_speed_rad_s, so the other's growth of it holds.
  link_speed_m_s: {delta: 0.3, aubo: 0.3}      # the paper's interaction speeds (tip <= 300 mm/s)
  joint_speed_rad_s: {delta: 3.0, aubo: 3.0}   # bound on the drivers' max_joint_speed_rad_s (checked at configure;
                                               # the demo runs the AUBO at 2.5, the i5 controller allows 3.11)
  stop_time_s: {delta: 0.05, aubo: 0.12}       # from link_speed: delta ~1 rad/s at 40 rad/s^2 (25 ms) + a 20 ms
                                               # tick; AUBO <= 0.6 rad/s at stop_accel 6 rad/s^2 (0.1 s) + a 20 ms
                                               # poll (its driver's state_rate_hz 50)
  brake_time_s: {delta: 0.025, aubo: 0.10}     # the braking part of stop_time_s: constant deceleration from the
                                               # speed to rest covers half the distance at full speed
