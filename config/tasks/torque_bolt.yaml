# TorqueBolt: engage a hex bolt head and turn it by 120 degrees.
name: torque_bolt
grammar:
  assets: [cube, panel, small_cuboid]
  max_head_links: 3
  functions: [torque]
  leaf_depth_delta: 0
  rotation_modes: [roll, pitch, yaw]
  rollout: {policy: depth_biased, addlink_prob: [0.9, 0.8, 0.65, 0.45, 0.3, 0.2], reuse_penalty: [0.2, 0.3, 0.5, 0.8, 1.0, 1.0]}

# ---- simulation (hot_core/sim, hot_core/tasks/torque_bolt.py) ----
# Conversions: reference lengths are model units of 1 cm -> x 0.01 m.
# Reference: gravity 0, dt 1e-3, penalty contact. Here: gravity on, MuJoCo soft
# constraints, the tool held (gravity-compensated) by a stiff drive.
sim:
  timestep: 0.002             # optimization step (s)
  # a stage-1 success is re-simulated from scratch at each of these steps and must hold at both
  certify_timesteps: [0.001, 0.0005]
  integrator: implicitfast    # implicit in the drive's damping, which keeps the stiff drive stable
  gravity: [0.0, 0.0, -9.81]
  cone: elliptic
  impratio: 1.0
  # dry friction as a threshold: the bolt's seat does not act as a damper. 10 iterations left the
  # turning bolt's friction under-resolved (median 0.137 of its 0.2 N m, seed 0). The arm's
  # combined model (hot_core.execution.task_scene copies this) needs many more sweeps than this
  # small one: at 100 the jaw wedged deeper on the head as the turn slowed and the contact
  # points' normal forces rose to 1.8x stage 1's (seed 12; 1.10x at 300, 1.12x at 1,000, 1.13x at
  # 3,000); stage 1 itself moved by up to 18 % from 100 to 300 (seed 8). The sweeps stop at
  # MuJoCo's noslip_tolerance, so the cap costs nothing where they converge early
  # (tests/test_solver_convergence.py).
  noslip_iterations: 1000
  contact_solref: [0.004, 1.0]   # time constant 2 dt: the stiffest MuJoCo accepts at dt 2 ms
  contact_solimp: [0.95, 0.99, 0.0005, 0.5, 2.0]
  # PLA on steel, dry: 0.4, the middle of published values (about 0.3-0.5; the reference's 2.5 is a
  # penalty-model value). 0.8 made the two-prong jaw a self-locking wedge on the bolt head under
  # the arm's slower turn: 1.6 kN of pinch against 69 N in stage 1 (0.3: 177 N; README "What the simulator promised").
  tool_friction: [0.4, 0.005, 0.0001]
  tool_priority: 1            # tool-scene contacts use tool_friction (scene geoms default to 1.0)
  max_speed: 500.0            # any joint faster than this (m/s or rad/s): the run diverged
scene:
  ground_z: -0.10              # reference ground at -10
  bodies:
    - name: wall
      pos: [0.25, 0.0, -0.035]  # reference (25, 0, -3.5)
      geoms:
        - {name: wall, type: box, size: [0.003, 0.01, 0.065], rgba: [0.6, 0.6, 0.6, 1], contype: 1, conaffinity: 2}
    - name: bolt
      pos: [0.23, 0.0, 0.0]     # reference bolt joint at world (23, 0, 0), axis +X
      joint:
        name: bolt
        type: hinge
        axis: [1, 0, 0]
        # Reference damping 12 is a model-unit number; the prototype needed about
        # 1.2e-3 N m s/rad for a light PLA wrench to turn a steel bolt head at all.
        damping: 1.2e-3
        # The threaded shank's reflected inertia: a seated bolt does not spin freely when a jaw
        # knocks it (a bare 6 mm steel head is only 1e-8 kg m^2). 2e-4 kg m^2 makes a knock's
        # coast a motion the step resolves: from 5 rad/s the 0.2 N m of dry friction stops it in
        # 5 ms (5 steps at 1 ms) after 0.72 deg; at 1e-5 it stopped within one step at any step
        # we use, whatever the friction model.
        armature: 2.0e-4
        # Dry friction of a seated bolt: a threshold at rest (the noslip solver) and a constant
        # torque against the motion while it turns (sim.dry_friction: the friction constraint at
        # the stiffest time constant MuJoCo allows):
        # 0.2 N m is more than the drive's 40 N can apply at the head's corner radius (4.2 mm:
        # 0.17 N m), so only a tool that applies torque about the bolt axis turns it.
        frictionloss: 0.2
      geoms:
        # head 0.6 cm cube -> 6 mm; steel 7850 kg/m^3
        - {name: bolt_head, type: box, size: [0.003, 0.003, 0.003], density: 7850, rgba: [0.8, 0.7, 0.2, 1], contype: 1, conaffinity: 2}
        # rod 2.4 x 0.4 x 0.4 cm centred 1 cm along +x (it runs into the wall; never collides with it)
        - {name: bolt_rod, type: box, pos: [0.01, 0.0, 0.0], size: [0.012, 0.002, 0.002], density: 7850, rgba: [0.5, 0.5, 0.5, 1], contype: 1, conaffinity: 2}
        # rotation indicator: no collision, no mass
        - {name: bolt_flag, type: box, pos: [-0.0031, 0.0, 0.0022], size: [0.0002, 0.0006, 0.0008], rgba: [0.9, 0.1, 0.1, 1], contype: 0, conaffinity: 0, mass: 0.0}
mount:
  root_pos: [0.148965, 0.0, 0.0]            # reference root (14.8965, 0, 0)
  root_quat: [1.0, 0.0, 0.0, 0.0]
  handle_quat: [0.70710678, 0.0, 0.0, 0.70710678]   # +90 deg about Z: handle along X, head end toward +X
# The drive models a held tool: the arm's reflected inertia (armature) and a stiff
# position servo. Reference gains P 2000 / D 200 are model-unit numbers; these are
# chosen so the servo has natural frequency about 40 rad/s and damping ratio 1.
# The slides push with at most 15 N each: the three together then stay within 26 N, about what
# the RM75-B's 10 N m wrist joints hold at the jaw (0.3 m out). At 25 N per slide (43 N together)
# three of 15 stage-1 successes pressed with 29 N, joint 6 saturated at its 10 N m and the arm
# lost 6.3-6.8 mm of tracking (at 40 N: 5 mm); at 20 N one lost 5.3 mm (`hot bench arm-tasks`, README).
drive:
  slide: {armature: 1.0, kp: 1600.0, kv: 80.0, force_limit: 15.0}       # kg, N/m, N s/m, N
  hinge: {armature: 1.0e-3, kp: 1.6, kv: 0.08, force_limit: 1.0}       # kg m^2, N m/rad, N m s/rad, N m
action:
  # reference 1200 steps x 1e-3 s; here 3 s, so that the turn window (knots 6-12, 1.5 s) holds
  # a 135 deg turn within the RM75-B's joint-7 speed, acceleration and jerk (envelope below)
  horizon_s: 3.0
  knots: 12                    # piecewise-linear set-points at t_k = k T / knots, knot 0 = initial pose
  # bounds of the set-point offsets from the initial pose: reference scales x 5, y 5, z 5 (cm), roll 3 rad
  bounds: [0.05, 0.05, 0.05, 3.0]
  # The drive's motion envelope (hot_core.sim.envelope) is the arm's: the roll is joint 7's
  # (config/arm.yaml: 90 % of 225 deg/s, 7.5 rad/s^2, 75 rad/s^3), the slides SweepBalls'.
  # With the 1.2 s reference horizon and a 6 rad/s speed cap only, the arm followed the turn
  # 3.4-4.2x slower and met the bolt 2.1x harder (median peak force) than stage 1 did; with this
  # envelope it follows at the design's timing (`hot bench arm-tasks`, README).
  envelope: {speed: [0.3, 0.3, 0.3, 3.5], accel: [1.5, 1.5, 1.5, 7.5], jerk: [30.0, 30.0, 30.0, 75.0], smoothing_s: 0.25}
# How the arm reproduces the drive (config/arm.yaml compliant_wrist.follow): at the design's
# timing, the drive's set-points filtered by its time constant give the wrist exactly the
# drive's force (hot_core.execution.task_scene.setpoint_series). The wrist's force limits lie
# in the drive's frame, not in the flange's, which rolls with the turn: rolled, the wrist's
# box let the arm press 2x harder than the drive after the path (seed 10: 51 against 26 N).
arm: {follow: filtered_setpoints, wrist_limits: task_frame, bench_trajectory: twist}
milestones:
  # (name, knot window end); the gates are in hot_core/tasks/torque_bolt.py, thresholds here
  - {name: align, end_knot: 3}
  - {name: engage, end_knot: 6}
  - {name: turn, end_knot: 12, credit: torque}   # only the torque group's parts may turn the bolt
thresholds:
  pre_engage_offset: 0.013     # reference: pre-engage target 1.3 out along the bolt axis
  align_distance: 0.002        # reference 0.2
  engage_distance: 0.002       # reference 0.2
  turn_angle_deg: 110.0        # success needs >= 110 deg
  credit_share: 0.9            # of the turn made while the torque group's parts, and no other part, last touched the bolt
  target_angle_deg: 120.0
  final_pose_error: 0.003      # reference 0.3
  max_penetration: 0.001       # at every check instant (1 mm)
  severe_penetration: 0.003    # deeper than half the head anywhere: infeasible (geometry audit)
  align_progress_scale: 0.10   # progress 1 - d / 10 cm
  engage_progress_scale: 0.013
  # the turn stage's first guess rolls to 1.2 x the target angle: the hinge spring lags the
  # seated bolt's 0.2 N m by 7 deg (1.1: 5 of 8 seeds succeed, 1.2: 7, 1.3: 6)
  guess_overshoot: 1.2
loss:
  # four kinds of terms (paper eq. 1): outcome, geometry, interaction, regularization
  outcome: 100.0        # bolt angle error to 120 deg, normalized by the target
  geometry: 20.0        # marker pose error to the stage's target, radial / 2 mm, axial / 13 mm
  interaction: 2.0      # drive effort |set-point - position| (m, rad scaled): stops jamming the jaw
  regularization: 0.05  # knot-to-knot change over the bounds
  sync: 0.25            # handle roll following the bolt
  penetration: 2000.0   # per metre of tool-bolt penetration beyond 0.5 mm
  severe: 50.0          # on (deepest penetration - half the severe depth) / 1 mm, squared
  radial_scale: 0.002
  axial_scale: 0.013
optimizer:
  default: cma
  # the turn's first guess ramps from where the tool is, not from the engage's set-point: with
  # the slides at 15 N the set-point ends the engage pressed 8 mm past the jaw and 28 deg behind
  # it, and a turn from there never reached 110 deg (seed 2; stage 1 14 -> 15 of 16 seeds)
  ramp_from: tool
  # simulation steps per stage (the counts that stop stage 1; unused steps are not carried over).
  # What the former 10 core-s (shares 1 : 3.4 : 5.6) bought on the 2-core development machine: align and
  # engage stop on their generations first (20 x 16 x 375 steps; 40 x 16 x 375 with 2 restarts); the
  # turn, up to 24x dearer a step (the noslip solver resolves the jaw on the head), got 6-10 core-s:
  # 20 generations of 16 x 750 steps (the reference's seed 0 passes after 177 rollouts)
  stage_budget_steps: [120000, 720000, 240000]
  # the optimizer's gates ask for 15 deg more turn than the milestone, and the jaw 0.5 mm
  # closer at align, engage and the end: the arm's tool follows its stage-1 path to 0.1-0.5 mm,
  # and without the distance margins 3 of 15 stage-1 successes lost engage under the arm.
  # Executed at the certification step (config/arm.yaml task_scene.timestep) the arm seats the
  # jaw later than at 2 ms (seed 1: 1.48 mm from the head's centre at 2 ms, 2.29 at 1 ms, 2.46 at
  # 0.5 ms; 2 allowed). An engage margin of 0.9 mm kept it (15 of 15 on seeds 0-15) but not on
  # seeds 16-31 (11 of 13 kept against 13 of 14 at 0.5 mm): not taken (README "What the simulator promised")
  gate_margin: {turn_angle_deg: 15.0, align_distance: -0.0005, engage_distance: -0.0005, final_pose_error: -0.0005}
  # ... and a margin in time: the engage gate must hold over the stage's last 50 ms. Seed 1's jaw
  # rested on the head's rim until 50 ms before the knot and was still sliding on (1.0 mm short
  # of seated) at it; the arm, ~8 ms behind stage 1 there (its tracking error reaches 2-4 mm at
  # that 0.14 m/s), checked it 2.15 mm short. Held 50 ms: seeds 0-15 15 of 15 kept, 16-31 14 of 15
  # (20 ms: 15 / 13 of 14; without: 14 / 13 of 14) (hot_core.tasks.base.Task.stage_gate)
  gate_hold_s: {engage: 0.05}
  # restarts: a stalled engage or turn search starts again from its first guess (another seed)
  # while the budget lasts: reference seeds 0-15, 14 -> 15 certified (seed 12's engage stalled
  # after 0.5 s); hot_core.optimize.stage1.cma_stage
  cma: {popsize: 16, sigma: [0.3, 0.1, 0.15], max_generations: [20, 40, 60], patience: [8, 8, 15], restarts: [0, 2, 2]}
  trust_region: {radius: 0.05, radius_max: 0.3, radius_min: 1.0e-3, fd_step: 0.01, max_iterations: [10, 25, 30], accept_ratio: 1.0e-4, growth_ratio: 0.75}
# ---- the geometric oracle (hot_core/search/geometric.py, the rules module's geometric_outcome):
# what a terminal's boxes must show for each milestone, metres in the handle frame ----
oracle:
  mode: roll              # the turn needs the roll axis
  bolt_centre: [0.0, -0.081035, 0.0]   # world (0.23, 0, 0) under the task's mount
  bolt_half: 0.003        # 6 mm head
  wall_y: -0.098035       # the wall's near face: no box may reach past it
  align_distance: 0.005   # a box within this of the head: aligned
  jaw_clearance: 0.002    # a jaw's face at most this far from the head's side
  jaw_depth: 0.003        # and overlapping the head this much along the axis
  progress_scale: 0.02    # progress falls from 1 to 0 over this distance
render: {lookat: [0.215, 0.0, 0.0], distance: 0.14, azimuth: 150.0, elevation: -20.0}   # hot render's offscreen camera (metres, degrees)

# ---- reference tool (the reference implementation's), in the Design structure format ----
# read by hot_core.design.reference_design; checked by hot_core.validate on load
# two-prong wrench: a cube on the end cap, two small cuboids on its far face at +-7 mm
reference_tool:
  rotation_mode: roll
  links:
    - {asset: cube, parent: 0, parent_face: 5, parent_dock: 0, child_face: 0, child_dock: 0, facing: 0, starts_group: true}
    - {asset: small_cuboid, parent: 1, parent_face: 4, parent_dock: 1, child_face: 0, child_dock: 0, facing: 0, starts_group: false}
    - {asset: small_cuboid, parent: 1, parent_face: 4, parent_dock: 2, child_face: 0, child_dock: 0, facing: 0, starts_group: false}
  groups:
    - {label: torque, root: 1, leaves: [2, 3]}
