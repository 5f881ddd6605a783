# SweepBalls: sweep two balls into a dustpan.
name: sweep_balls
grammar:
  assets: [cube, panel, small_cuboid]
  max_head_links: 3
  functions: [sweep]            # one functional group per entry, bound positionally
  leaf_depth_delta: 0
  rotation_modes: [roll, pitch, yaw]
  rollout: {policy: depth_biased, addlink_prob: [0.9, 0.8, 0.65, 0.45, 0.3], reuse_penalty: [0.2, 0.3, 0.5, 0.8, 1.0]}

# ---- simulation (hot_core/sim, hot_core/tasks/sweep_balls.py) ----
# Conversions: reference lengths are model units of 1 cm -> x 0.01 m. Reference
# gravity 0 and planar ('free2d') balls; here gravity on and free balls that
# roll on the table with rolling friction.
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
  tool_friction: [0.5, 0.005, 0.0001]
  tool_priority: 1            # tool-scene contacts use tool_friction (scene geoms default to 1.0)
  max_speed: 500.0
scene:
  ground_z: -0.05              # reference ground at -5
  ground_friction: [0.6, 0.005, 0.0002]   # rolling friction 0.2 mm: the balls come to rest in about a second
  static_geoms:
    # dustpan: back wall (reference 6 x 0.2 x 2 at (-0.7, 0, -3.9), turned to span y)
    - {name: pan_back, type: box, pos: [-0.007, 0.0, -0.039], size: [0.001, 0.03, 0.01], rgba: [0.4, 0.6, 0.4, 1], contype: 1, conaffinity: 3}
    # bottom plate (reference 4 x 6 x 0.2 at (1.3, 0, -5.0)): its top is 1 mm above the table
    - {name: pan_bottom, type: box, pos: [0.013, 0.0, -0.05], size: [0.02, 0.03, 0.001], rgba: [0.4, 0.6, 0.4, 1], contype: 1, conaffinity: 3, friction: [0.6, 0.005, 0.0002]}
    # sides (reference 4 x 0.2 x 2 at (1.3, +-3.1, -3.9))
    - {name: pan_left, type: box, pos: [0.013, 0.031, -0.039], size: [0.02, 0.001, 0.01], rgba: [0.4, 0.6, 0.4, 1], contype: 1, conaffinity: 3}
    - {name: pan_right, type: box, pos: [0.013, -0.031, -0.039], size: [0.02, 0.001, 0.01], rgba: [0.4, 0.6, 0.4, 1], contype: 1, conaffinity: 3}
  bodies:
    # balls: radius 0.6 -> 6 mm, reference (10, 0.5, -4.3) and (15, -0.5, -4.3); placed resting
    # on the table (z = ground + r). Hollow-free ABS plastic, 1050 kg/m^3 (about 1 g each).
    - name: ball1
      pos: [0.10, 0.005, -0.044]
      joint: {name: ball1, type: free, damping: 1.0e-6}
      geoms:
        - {name: ball1, type: sphere, size: [0.006], density: 1050, condim: 6, friction: [0.6, 0.005, 0.0002], rgba: [0.9, 0.2, 0.2, 1], contype: 1, conaffinity: 3}
    - name: ball2
      pos: [0.15, -0.005, -0.044]
      joint: {name: ball2, type: free, damping: 1.0e-6}
      geoms:
        - {name: ball2, type: sphere, size: [0.006], density: 1050, condim: 6, friction: [0.6, 0.005, 0.0002], rgba: [0.2, 0.2, 0.9, 1], contype: 1, conaffinity: 3}
mount:
  root_pos: [0.1691646, 0.0, 0.0302]        # reference root (16.91646, 0, 3.02)
  root_quat: [1.0, 0.0, 0.0, 0.0]
  handle_quat: [0.70710678, 0.70710678, 0.0, 0.0]   # +90 deg about X: handle vertical, head end down
# The drive pushes no harder than the arm's compliant wrist can (config/arm.yaml
# compliant_wrist.force_limit_max: 25 N per slide, 5 N m). At 40 N / 10 N m the wrist, capped,
# pressed the panel with less than stage 1 had, and the arm lost three of 29 stage-1 successes
# of seeds 0-31 (a sweep falling short, a ball still rolling, joint 5 saturated at 10 N m with
# 10 mm of tracking lost); at the wrist's numbers it keeps all 29 (README "What the simulator promised").
drive:
  slide: {armature: 1.0, kp: 1600.0, kv: 80.0, force_limit: 25.0}
  hinge: {armature: 0.05, kp: 80.0, kv: 4.0, force_limit: 5.0}
action:
  horizon_s: 1.8               # reference 1800 steps x 1e-3 s
  knots: 12
  bounds: [0.24, 0.04, 0.04, 0.7853982]     # reference scales x 24, y 4, z 4 (cm), rotation pi/4
  # The drive's motion envelope (hot_core.sim.envelope): per DOF x, y, z (m/s, m/s^2, m/s^3)
  # and rot (rad/s, ...). Chosen so that the RM75-B (config/arm.yaml) follows the designed
  # motion at about its own timing: with the RM75-B's estimated acceleration and jerk limits
  # a handle at ~0.4 m from the shoulder gets ~2 m/s^2; 0.3 m/s keeps the balls pushed rather
  # than flicked, which is what the arm's slightly other timing leaves unchanged. The turn is
  # slower than joint 7 alone allows: the wrist centre sits 0.26 m behind the grasp, so a turn
  # of the tool swings it, and the elbow (joint 4) carries that swing. At 5 rad/s^2 and
  # 100 rad/s^3 the elbow needed 22 rad/s^2 and 290 rad/s^3 (7.5 and 75 allowed) and the arm
  # followed 1.19x slower (median of seeds 0-15, worst 1.38x), two stage-1 successes lost; at
  # 2 rad/s^2, 20 rad/s^3: 1.12x, one lost on seeds 0-15 and 16-31 each (README "What the simulator promised").
  envelope: {speed: [0.3, 0.3, 0.3, 2.0], accel: [1.5, 1.5, 1.5, 2.0], jerk: [30.0, 30.0, 30.0, 20.0], smoothing_s: 0.1}
# What the arm moves the compliant wrist along (config/arm.yaml compliant_wrist.follow): the
# drive's set-points filtered by its time constant, along which the wrist exerts the drive's
# own force (hot_core.execution.task_scene.setpoint_series). That equivalence is exact since
# the wrist's moving mass is a mass (hot_core.arm.model.add_tool): before, as armature of the
# wrist's slides, it pushed the tool with 1 kg times the arm's acceleration, and the raw
# set-points (kept 29 of 29 of seeds 0-31 then) did better; with the mass, the raw set-points
# kept 11 of 14 of seeds 0-15, the filtered ones 14 of 14 (README "What the simulator promised"). The wrist's
# limits lie in the drive's frame (wrist_limits: task_frame, as TorqueBolt's): the drive's own
# force law, capped at what the arm's wrist joints hold (config/arm.yaml
# compliant_wrist.force_limit_max, a magnitude).
arm: {follow: filtered_setpoints, wrist_limits: task_frame, bench_trajectory: sweep}
milestones:
  - {name: sweep, end_knot: 6, credit: sweep}     # the sweep group's parts push the balls (not the handle)
  - {name: contain, end_knot: 9}
  - {name: hold, end_knot: 12}
thresholds:
  ball_radius: 0.006
  mouth_x: 0.033               # container open toward +X; reference depth measured inward from x = 3.3
  depth_min: 0.007             # radius 0.6 + margin 0.1
  depth_max: 0.033             # 4 - 0.7
  lateral_max: 0.023           # half-width 3.0 - 0.7
  top_z: -0.029                # a ball above the walls' top is not contained
  rest_speed: 0.05             # m/s: a held ball is (nearly) at rest
  credit_share: 0.9            # of each ball's travel toward the pan made after the sweep group's parts, and no other part, last touched it
  max_penetration: 0.001
  severe_penetration: 0.004
loss:
  outcome: 7000.0        # reference ball_goal 7000: depth outside the band / 4 cm, lateral beyond 1 cm
  geometry: 100.0        # marker low and behind the balls (reference sweep_ball_contact)
  interaction: 2.0       # drive effort
  regularization: 0.1    # reference control 0.1
  swing: 5.0             # reference: rotation beyond 5 deg normalized by 25 deg
  penetration: 2000.0
  severe: 50.0          # on (deepest penetration - half the severe depth) / 1 mm, squared
  depth_scale: 0.04
  lateral_slack: 0.01
optimizer:
  default: cma
  # simulation steps per stage (the counts that stop stage 1; unused steps are not carried over).
  # What the former 6 core-s (shares 3 : 1.5 : 1.5) bought on the 2-core development machine: the
  # sweep stops on its 40 generations (x 16 x 450 steps), the contain's restarts used about 360,000
  # steps, a hold passes at once or within about 100,000
  stage_budget_steps: [288000, 360000, 100000]
  # the optimizer's gates want the balls 3 mm further inside the pan than the milestones
  # do, so that the arm's execution (slightly other timing, sub-mm tracking) keeps them in
  gate_margin: {depth_min: 0.003, depth_max: -0.003, lateral_max: -0.003}
  # restarts: a stalled contain or hold search starts again from its first guess (another seed)
  # while the budget lasts: reference seeds 0-15, 13 -> 15 certified (seed 4's contain stalled
  # after 0.5 s; seed 2's needed 4 restarts to keep 1 mm off the ball); hot_core.optimize.stage1.cma_stage
  cma: {popsize: 16, sigma: 0.3, max_generations: [40, 30, 30], restarts: [0, 4, 4]}
  trust_region: {radius: 0.05, radius_max: 0.3, radius_min: 1.0e-3, fd_step: 0.01, max_iterations: [25, 15, 15], growth_ratio: 0.75}
# ---- the geometric oracle (hot_core/search/geometric.py, the rules module's geometric_outcome):
# what a terminal's boxes must show for each milestone, metres in the handle frame ----
oracle:
  mode: pitch             # the sweeping swing is about the pitch axis
  ball_height_y: -0.0742  # the balls' centres (world z -0.044 under the task's mount)
  ground_y: -0.0802       # the table: no box may reach below it
  face_width_min: 0.012   # sweep: a face at ball height at least one ball wide
  face_width: 0.024       # contain: a face across both balls (z in +-0.012: balls at +-0.005, radius 0.006, 1 mm margin), centred
  lip_depth: 0.010        # hold: a lip at each end standing this far proud of the face
  lip_tolerance: 0.0      # a lip lies wholly beyond the face's span
  progress_scale: 0.02
search:
  bins_per_stage: [2, 0, 0]    # the reference implementation's fixed progress bins for SweepBalls
render: {lookat: [0.08, 0.0, -0.04], distance: 0.32, azimuth: 120.0, elevation: -35.0}   # hot render's offscreen camera (metres, degrees)

# ---- reference tool (the reference implementation's), in the Design structure format ----
# read by hot_core.design.reference_design; checked by hot_core.validate on load
# one panel on the handle's end cap, facing 1
reference_tool:
  rotation_mode: pitch
  links:
    - {asset: panel, parent: 0, parent_face: 5, parent_dock: 0, child_face: 0, child_dock: 0, facing: 1, starts_group: true}
  groups:
    - {label: sweep, root: 1, leaves: [1]}
