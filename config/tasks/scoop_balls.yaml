# ScoopBalls: scoop two balls floating on water and lift them clear.
name: scoop_balls
grammar:
  assets: [cube, panel, small_cuboid]
  max_head_links: 4
  functions: [scoop]
  leaf_depth_delta: 1
  rotation_modes: [roll, pitch, yaw]
  rollout: {policy: uniform}

# ---- simulation (hot_core/sim, hot_core/tasks/scoop_balls.py) ----
# Conversions: reference lengths are model units of 1 cm -> x 0.01 m. The
# reference has no water (zero gravity, damped balls, the tool passing through
# the box). Here: gravity on, a real pool in box A (buoyancy and drag below a
# surface, hot_core/sim/water.py), and the tool collides with the box.
sim:
  timestep: 0.002             # optimization step (s)
  # a stage-1 success is re-simulated from scratch at each of these steps and must hold at both
  certify_timesteps: [0.001, 0.0005]
  integrator: implicitfast
  gravity: [0.0, 0.0, -9.81]
  cone: elliptic
  impratio: 1.0
  contact_solref: [0.004, 1.0]
  contact_solimp: [0.95, 0.99, 0.0005, 0.5, 2.0]
  tool_friction: [0.2, 0.005, 0.0001]     # reference tool-ball mu 0.2
  tool_priority: 1            # tool-scene contacts use tool_friction (scene geoms default to 1.0)
  max_speed: 500.0
water:
  # surface 0.5 mm below box A's wall tops (-0.066); balls float in it
  level_z: -0.0665
  density: 1000.0              # kg/m^3
  drag_coefficient: 0.47       # sphere, scaled by the submerged fraction
  rot_damping: 2.0e-7          # N m s/rad at full submersion
  region: [[0.0335, -0.0163, -0.076], [0.2363, 0.1863, -0.076]]   # box A's inside, for drawing the pool
  bodies: [ball3, ball4]
scene:
  ground_z: -0.10
  static_geoms:
    # box A (source): floor 20 x 20 x 2.4 at (13.5, 8.5, -8.8), top z = -0.076; walls 3.4 tall
    - {name: a_floor, type: box, pos: [0.135, 0.085, -0.088], size: [0.10, 0.10, 0.012], rgba: [0.55, 0.55, 0.6, 1], contype: 1, conaffinity: 3}
    - {name: a_wall_px, type: box, pos: [0.23825, 0.085, -0.083], size: [0.002, 0.105250, 0.017], rgba: [0.55, 0.55, 0.6, 1], contype: 1, conaffinity: 3}
    - {name: a_wall_mx, type: box, pos: [0.03175, 0.085, -0.083], size: [0.002, 0.105250, 0.017], rgba: [0.55, 0.55, 0.6, 1], contype: 1, conaffinity: 3}
    - {name: a_wall_py, type: box, pos: [0.135, 0.18825, -0.083], size: [0.101250, 0.002, 0.017], rgba: [0.55, 0.55, 0.6, 1], contype: 1, conaffinity: 3}
    - {name: a_wall_my, type: box, pos: [0.135, -0.01825, -0.083], size: [0.101250, 0.002, 0.017], rgba: [0.55, 0.55, 0.6, 1], contype: 1, conaffinity: 3}
    # box B (destination): floor 8.3 x 8.3 x 0.4 at (12, -8.5, -9.8), walls 3 tall
    - {name: b_floor, type: box, pos: [0.12, -0.085, -0.098], size: [0.0415, 0.0415, 0.002], rgba: [0.5, 0.6, 0.5, 1], contype: 1, conaffinity: 3}
    - {name: b_wall_px, type: box, pos: [0.1595, -0.085, -0.081], size: [0.002, 0.0415, 0.015], rgba: [0.5, 0.6, 0.5, 1], contype: 1, conaffinity: 3}
    - {name: b_wall_mx, type: box, pos: [0.0805, -0.085, -0.081], size: [0.002, 0.0415, 0.015], rgba: [0.5, 0.6, 0.5, 1], contype: 1, conaffinity: 3}
    - {name: b_wall_py, type: box, pos: [0.12, -0.0455, -0.081], size: [0.0375, 0.002, 0.015], rgba: [0.5, 0.6, 0.5, 1], contype: 1, conaffinity: 3}
    - {name: b_wall_my, type: box, pos: [0.12, -0.1245, -0.081], size: [0.0375, 0.002, 0.015], rgba: [0.5, 0.6, 0.5, 1], contype: 1, conaffinity: 3}
  bodies:
    # radius 0.5 -> 5 mm; reference centres (11.25, 5.75, -6.55) and (11.25, 7.25, -6.55).
    # Hollow plastic balls, 300 kg/m^3: afloat they sink 3.65 mm, centre 1.35 mm above the surface.
    - name: ball3
      pos: [0.1125, 0.0575, -0.06515]
      joint: {name: ball3, type: free, damping: 1.0e-7}
      geoms:
        - {name: ball3, type: sphere, size: [0.005], density: 300, friction: [0.2, 0.005, 0.0001], rgba: [0.95, 0.6, 0.1, 1], contype: 1, conaffinity: 3}
    - name: ball4
      pos: [0.1125, 0.0725, -0.06515]
      joint: {name: ball4, type: free, damping: 1.0e-7}
      geoms:
        - {name: ball4, type: sphere, size: [0.005], density: 300, friction: [0.2, 0.005, 0.0001], rgba: [0.95, 0.2, 0.5, 1], contype: 1, conaffinity: 3}
mount:
  root_pos: [0.1977766148, 0.065, 0.006]   # reference root (19.77766148, 6.5, 0.6)
  root_quat: [1.0, 0.0, 0.0, 0.0]
  handle_quat: [0.70710678, 0.70710678, 0.0, 0.0]   # vertical, head end down
drive:
  slide: {armature: 1.0, kp: 1600.0, kv: 80.0, force_limit: 40.0}
  hinge: {armature: 1.0e-3, kp: 1.6, kv: 0.08, force_limit: 1.0}
action:
  horizon_s: 3.0               # reference 3000 steps x 1e-3 s
  knots: 12
  # reference scales x 110, y 30, z 30 (cm), pitch 10 rad with raw bound 3 (tanh): far beyond
  # the pool; here the reach the task needs: 12 cm along x, 6 cm across, 12 cm up, 1 rad
  bounds: [0.12, 0.06, 0.12, 1.0]
  # The drive's motion envelope (hot_core.sim.envelope), as SweepBalls': the designed motion stays
  # within what the RM75-B follows at about its own timing. Without it the lift was followed 1.6-2x
  # slower (3.4x in the lift window) and a slow lift lets the balls roll off: 5 of 8 reference
  # successes kept under the arm; with it 7 of 7 at 1.05-1.37x (`hot bench arm-tasks`, README).
  # smoothing_s is the knot interval (0.25 s), so the slope may change by accel x 0.25 s per knot.
  envelope: {speed: [0.3, 0.3, 0.3, 2.0], accel: [1.5, 1.5, 1.5, 5.0], jerk: [30.0, 30.0, 30.0, 100.0], smoothing_s: 0.25}
milestones:
  - {name: approach, end_knot: 3}
  - {name: sweep, end_knot: 7}
  - {name: lift, end_knot: 12, credit: scoop}     # the payload rises resting on the scoop group's parts
thresholds:
  ball_radius: 0.005
  approach_offset: 0.02        # reference: cluster moved 4 r to the +X side
  sweep_offset: -0.0185        # reference: cluster + 3.7 r along the sweep direction (-X)
  approach_distance: 0.0105    # reference 2.1 r
  approach_ball_motion: 0.00125   # reference 0.25 r
  approach_angle_deg: 10.0
  sweep_distance: 0.005        # reference 1.0 r
  lift_height: 0.04            # balls' centres this far above the water (8 r): lifted clear of the pool
  carry_fraction: 0.9          # reference lift-carry check: inside the scoop on >= 90 % of the lift
  credit_share: 0.9            # of each ball's rise made after the scoop group's parts, and no other part, last touched it
  support_z: -0.076            # box A's floor top: the reference's source support plane
  pool_wall_top_z: -0.066      # box A's wall tops
  marker_lift_height: 0.048    # reference: marker >= 9.6 r above the support at the lift gate
  payload_clearance: 0.010     # reference: payload clearance >= 2 r (ball bottoms above the pool's walls)
  lift_pitch_deg: 15.0         # reference: pitch >= 15 deg at the lift gate
  max_penetration: 0.001
  severe_penetration: 0.004
  capture_scale: 0.01
loss:
  outcome: 100.0
  geometry: 10.0
  interaction: 0.5
  regularization: 0.01   # reference control 0.001 (smooth weight 1)
  carry_angle_deg: 15.0  # reference carry pitch 15 deg, as a soft term
  angle: 1.0
  penetration: 2000.0
  severe: 50.0          # on (deepest penetration - half the severe depth) / 1 mm, squared
  pose_scale: 0.005
optimizer:
  default: cma
  # simulation steps per stage (the counts that stop stage 1; unused steps are not carried over):
  # each stage's generations (30, 50, 50 x 16 rollouts of its window), which stopped every stage
  # before the former 8 core-s did
  stage_budget_steps: [180000, 400000, 500000]
  cma: {popsize: 16, sigma: [0.15, 0.15, 0.2], max_generations: [30, 50, 50], patience: [8, 12, 12]}
  trust_region: {radius: 0.05, radius_max: 0.3, radius_min: 1.0e-3, fd_step: 0.01, max_iterations: [15, 25, 25], growth_ratio: 0.75}
# stage 2: the reference skips its ground check for Scoop, whose tool starts in a basin
shape: {ground_check: false}
# ---- the geometric oracle (hot_core/search/geometric.py, the rules module's geometric_outcome):
# what a terminal's boxes must show for each milestone, metres in the handle frame ----
oracle:
  # Handle frame under the task's mount (handle_quat +90 deg about x, root (0.19778, 0.065, 0.006)):
  # world (x, y, z) = root + (x, -z, y): the head hangs down (-y is world down), the sweep runs
  # toward world -x = -x, and the two floating balls (centres world y 0.0575 / 0.0725, z -0.06515)
  # lie side by side along z at z = -/+0.0075, their bottoms at y = -0.07615, 5.85 mm above
  # box A's floor (world z -0.076, y = -0.082).
  mode: pitch             # the lift tips the scoop 15 deg about the pitch axis
  ball_radius: 0.005
  floor_thickness_max: 0.00585   # approach: a floor that slides between a floating ball's bottom and the pool's floor
  cavity_width: 0.025     # sweep/lift: across (z) both balls as they float, 15 mm apart, radius 5 mm
  cavity_depth: 0.010     # along the sweep (x): one ball diameter
  wall_height: 0.005      # walls stand a ball radius proud of the floor's top: above a resting ball's centre
  wall_gap: 0.002         # a wall may stand this far off the floor's edge (a 10 mm ball cannot pass)
  handle_half: [0.0045, 0.04, 0.0045]   # the handle's box: the cavity's mouth must be free of it too
search:
  # the 4-head space is too large to sweep: its terminal count, estimated (hot space --estimate)
  terminal_estimate: {terminals: 167118755, stderr: 1125580, source: "hot space scoop_balls --estimate 400000 --estimator superset --seed 1 --json"}
render: {lookat: [0.13, 0.065, -0.06], distance: 0.26, azimuth: 130.0, elevation: -30.0}   # hot render's offscreen camera (metres, degrees)

# ---- reference tool (the reference implementation's), in the Design structure format ----
# read by hot_core.design.reference_design; checked by hot_core.validate on load
# open box scoop: a base panel on the end cap and three panels butt-joined on its edges
# (the side walls meet the base along a seam line; the floor's faces hold them)
reference_tool:
  rotation_mode: pitch
  links:
    - {asset: panel, parent: 0, parent_face: 5, parent_dock: 0, child_face: 0, child_dock: 0, facing: 1, starts_group: true}
    - {asset: panel, parent: 1, parent_face: 1, parent_dock: 1, child_face: 0, child_dock: 0, facing: 2, starts_group: false}
    - {asset: panel, parent: 1, parent_face: 3, parent_dock: 2, child_face: 0, child_dock: 0, facing: 2, starts_group: false}
    - {asset: panel, parent: 1, parent_face: 4, parent_dock: 3, child_face: 0, child_dock: 0, facing: 0, starts_group: false}
  groups:
    - {label: scoop, root: 1, leaves: [2, 3, 4]}
