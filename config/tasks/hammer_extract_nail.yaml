# Hammer&ExtractNail: hammer one nail down, then pry a second one out.
name: hammer_extract_nail
grammar:
  assets: [cube, small_cuboid]  # no panel, as in the paper
  max_head_links: 4
  functions: [hammer, extract]
  leaf_depth_delta: 0
  rotation_modes: [roll, pitch, yaw]
  rollout: {policy: factorized}

# ---- simulation (hot_core/sim, hot_core/tasks/hammer_extract_nail.py) ----
# Conversions: reference lengths are model units of 1 cm -> x 0.01 m. The
# reference resists nails with damping 225 and a 5e6 limit stiffness in model
# units; here the resistance is physical: dry (Coulomb) friction in each nail's
# joint, a threshold at rest (MuJoCo's noslip solver) and a constant force against
# the motion while it slides (sim.dry_friction). The down-nail needs more than the
# arm's compliant wrist can press: blows drive it. The up-nail needs a pull under
# its cap: the shank is low-friction steel, so squeezing it lifts nothing.
sim:
  timestep: 0.002             # optimization step (s)
  # a stage-1 success is re-simulated from scratch at each of these steps and must hold at both
  certify_timesteps: [0.001, 0.0005]
  integrator: implicitfast
  gravity: [0.0, 0.0, -9.81]
  cone: elliptic
  impratio: 1.0
  # dry friction as a threshold (nail joints and contacts), not a damper. 10 iterations were not
  # enough where the tool presses on a nail: a steady push on the nail alone is a clean
  # threshold at 10 or 100, but with a nail of 60 N and a drive of 40 N a strike optimized at 10
  # was a 0.19 m/s press that sank the down-nail 21 mm (at 100: 0 mm; with the stiffest soft
  # friction and no noslip: 1 mm). At 100 the nail goes down only under a real impact.
  noslip_iterations: 100
  contact_solref: [0.004, 1.0]
  contact_solimp: [0.95, 0.99, 0.0005, 0.5, 2.0]
  tool_friction: [0.8, 0.005, 0.0001]   # tool-scene mu (reference 0.8); tool geoms carry tool_priority
  tool_priority: 1
  max_speed: 500.0
scene:
  ground_z: -0.10
  static_geoms:
    # board 16 x 36 x 2 at (18.5, 0, -9): top face at z = -0.08
    - {name: board, type: box, pos: [0.185, 0.0, -0.09], size: [0.08, 0.18, 0.01], rgba: [0.7, 0.55, 0.35, 1], contype: 1, conaffinity: 3}
  bodies:
    - name: nail_down
      pos: [0.185, 0.03, -0.048]       # reference joint (18.5, 3, -4.8), axis -Z
      joint:
        name: nail_down
        type: slide
        axis: [0, 0, -1]
        range: [0.0, 0.025]            # reference limit [0, 2.5]
        # A nail the arm can hammer: 26 N of dry friction is well above what the arm's compliant
        # wrist presses with in this task (18 N, the drive's force_cap below), so a press alone
        # never drives it (tests/tasks/test_hammer_extract_nail.py) and only a blow's momentum
        # does: the 1 kg moving mass (drive below) at 0.2-0.3 m/s, a 10-15 cm stroke within the
        # drive's envelope, sinks it about 1 mm; blows drive it past the 2 mm the milestone asks
        # (thresholds.down_depth). At 19 N, 1 N above the press, a moving nail crept on under
        # the press for tens of ms after a blow in stage 1's drive, which presses at once, and
        # not under the arm, whose wrist force rises more slowly after the impact: 5 of 16
        # stage-1 successes lost under the arm (seed 11: 3.8 mm in stage 1 at 1 ms, 1.8 under
        # the arm); at 26 N the press adds nothing and the two agree (`hot bench arm-tasks`)
        frictionloss: 26.0
        damping: 10.0                  # N s/m: further loss while it moves
        # The joint's inertia (the nail with the wood it drags). At 0.01 kg the contact with a
        # 1 kg hammer is soft in force terms (MuJoCo's contact is acceleration-based) and the
        # strike's outcome changed with the step; at 0.5 kg a nail launched at 1 m/s slides
        # 18 ms under its friction, nine steps at 2 ms: the depth a blow drives agrees from 2 ms
        # to 0.5 ms, and the cap stays within the 1 mm limit (0.3 kg: 10 ms, five steps).
        armature: 0.3
      geoms:
        # steel shaft 0.4 x 0.4 x 6 and cap 1.8 x 1.8 x 0.4 at +3.2; nails never collide with the board.
        # The shank is smooth steel (mu 0.05, priority above the tool's so it is the value used).
        - {name: nail_down_shaft, type: box, size: [0.002, 0.002, 0.03], density: 7850, friction: [0.05, 0.005, 0.0001], priority: 2, rgba: [0.6, 0.6, 0.65, 1], contype: 0, conaffinity: 2}
        # Smooth steel like the shank: a tool sweeping down past the cap's rim cannot drag the nail
        # down by friction (at the tool's mu 0.8 a sideways blow sank it 24 mm at 2 ms, 10 at 0.25 ms)
        - {name: nail_down_cap, type: box, pos: [0.0, 0.0, 0.032], size: [0.009, 0.009, 0.002], density: 7850, friction: [0.05, 0.005, 0.0001], priority: 2, rgba: [0.8, 0.3, 0.3, 1], contype: 0, conaffinity: 2}
    - name: nail_up
      pos: [0.185, -0.12, -0.051]      # reference joint (18.5, -12, -5.1), axis +Z
      joint:
        name: nail_up
        type: slide
        axis: [0, 0, 1]
        range: [0.0, 0.025]
        frictionloss: 10.0             # N: pulling with the drive (18 N at most) extracts it; a brush does not
        damping: 10.0
        armature: 0.1                  # at 0.01 kg a launched nail stopped within a step: a slide the step could not resolve
      geoms:
        - {name: nail_up_shaft, type: box, size: [0.002, 0.002, 0.03], density: 7850, friction: [0.05, 0.005, 0.0001], priority: 2, rgba: [0.6, 0.6, 0.65, 1], contype: 0, conaffinity: 2}
        # The cap in five parts around the shaft's column: left (-x) and right (+x) of the shaft,
        # and in front of (near, +y), over (mid) and behind (far) it. A pry needs the cap pushed
        # up on the left and on the right with nothing under the middle column: a slot that
        # straddles the shaft. One convex block pushing on both sides would have material under
        # the column in front of or behind the shaft; one block under one side tips a real nail
        # and binds it in the wood. Smooth steel like the shank: a block pressed against the
        # cap's rim cannot drag it up by friction (the slide joint takes the side load that
        # would bend a real nail).
        - {name: nail_up_cap_left, type: box, pos: [-0.0055, 0.0, 0.032], size: [0.0035, 0.009, 0.002], density: 7850, friction: [0.05, 0.005, 0.0001], priority: 2, rgba: [0.3, 0.3, 0.8, 1], contype: 0, conaffinity: 2}
        - {name: nail_up_cap_right, type: box, pos: [0.0055, 0.0, 0.032], size: [0.0035, 0.009, 0.002], density: 7850, friction: [0.05, 0.005, 0.0001], priority: 2, rgba: [0.3, 0.3, 0.8, 1], contype: 0, conaffinity: 2}
        - {name: nail_up_cap_near, type: box, pos: [0.0, 0.0055, 0.032], size: [0.002, 0.0035, 0.002], density: 7850, friction: [0.05, 0.005, 0.0001], priority: 2, rgba: [0.25, 0.25, 0.7, 1], contype: 0, conaffinity: 2}
        - {name: nail_up_cap_mid, type: box, pos: [0.0, 0.0, 0.032], size: [0.002, 0.002, 0.002], density: 7850, friction: [0.05, 0.005, 0.0001], priority: 2, rgba: [0.25, 0.25, 0.7, 1], contype: 0, conaffinity: 2}
        - {name: nail_up_cap_far, type: box, pos: [0.0, -0.0055, 0.032], size: [0.002, 0.0035, 0.002], density: 7850, friction: [0.05, 0.005, 0.0001], priority: 2, rgba: [0.25, 0.25, 0.7, 1], contype: 0, conaffinity: 2}
contact_force_geoms: [nail_up_cap_left, nail_up_cap_right, nail_up_cap_near, nail_up_cap_mid, nail_up_cap_far]
mount:
  root_pos: [0.123, 0.0, 0.0]               # reference root (12.3, 0, 0)
  root_quat: [0.0, 1.0, 0.0, 0.0]           # flipped 180 deg about X: root-frame y and z are mirrored
  handle_quat: [0.70710678, 0.0, 0.0, 0.70710678]   # handle along X, head end toward +X
  # the RM75-B's gripper housing (config/arm.yaml) rides behind the grip end, where the arm
  # carries it: along the drive's filtered set-points (arm.follow), which run on below the cap
  # after a blow while the compliant wrist holds the tool back; stage 1 keeps it out of the scene
  gripper_housing: setpoint
drive:
  # the compliant unit's 1 kg moving mass, critically damped: with 2 kg a blow drove the nail
  # twice as deep, but the arm could not carry it (joint 6 at its 10 N m, 15 mm of tracking)
  slide: {armature: 1.0, kp: 1600.0, kv: 80.0, force_limit: 18.0}
  # the three slides together push with at most 18 N whichever way (hot_core/sim/passive.py), and
  # the arm's compliant wrist, which takes this drive's numbers, as well: what the RM75-B's 10 N m
  # wrist joints hold with the hammer 0.4 m out and the blows' own accelerations on top (at the
  # wrist's general 25 N, config/arm.yaml compliant_wrist.force_limit_max, joint 6 saturated
  # through the blows and the arm lost 6.7 mm of tracking)
  force_cap: 18.0
  hinge: {armature: 1.0e-3, kp: 1.6, kv: 0.08, force_limit: 1.0}
action:
  # reference 6000 steps x 1e-3 s; here 10.5 s, so that the hammering window (6 s) holds six
  # blows within the RM75-B's acceleration (envelope below)
  horizon_s: 10.5
  knots: 42
  # reference scales x 30, y 15, z 30 (cm), roll 2.0625 rad; x and z trimmed to the
  # reachable workspace above the board (10 cm), y keeps room for the 15 cm transfer
  bounds: [0.10, 0.18, 0.10, 2.0625]
  # The drive's motion envelope (hot_core.sim.envelope) is the arm's at the tool: the slides'
  # acceleration about what joints 2-4's [EST] 6-7.5 rad/s^2 give 0.4-0.5 m from the shoulder,
  # the roll joint 7's (config/arm.yaml), and the speed a blow may hit the cap with and keep the
  # tool within 1 mm of it (MuJoCo's contact yields about v tau / e, tau 4 ms: 0.9 mm at 0.6 m/s)
  # (at 3 m/s^2 joint 2 needed 1.6x its acceleration limit through the blows, at 2 m/s^2 1.2x,
  # at 1.8 m/s^2 still some: the arm slowed them and they drove the nail half as deep)
  envelope: {speed: [0.6, 0.6, 0.6, 3.5], accel: [1.5, 1.5, 1.5, 7.5], jerk: [30.0, 30.0, 30.0, 75.0], smoothing_s: 0.25}
# `hot bench arm` times the planner on this synthetic motion with the reference tool
# the arm moves the wrist along the drive's set-points filtered by its time constant (the wrist then exerts the
# drive's own force at the design's timing); along the tool's own path, each blow's stop at the cap was a
# jump in speed the arm could only follow 1.4-1.8x slower, too slow to drive the nail
arm: {follow: filtered_setpoints, wrist_limits: task_frame, bench_trajectory: strike}
milestones:
  - {name: hammer_contact, end_knot: 4, credit: hammer}   # a hammer-group part on the cap
  - {name: nail_down, end_knot: 28, credit: hammer}       # driven by the hammer group's blows
  - {name: transfer, end_knot: 32}
  - {name: engage, end_knot: 37}
  - {name: extract, end_knot: 42, credit: extract}        # pried by the extract group's claw
thresholds:
  cap_top_down: [0.185, 0.03, -0.014]       # top face centre of the down-nail cap
  # up-nail cap: centre (0.185, -0.12, -0.019), 18 x 18 x 4 mm, shaft 4 x 4 mm. The hook zone is
  # where a claw's marker (its slot's centre) sits when the slot straddles the shaft under the
  # cap: within 1.5 mm of the shaft's axis across the slot (x: the play a 7 mm slot leaves a 4 mm
  # shank), from 0.5 mm past the axis to 7.5 mm
  # on the tool's side of it along the slot (y), from 6 mm below the cap's underside to its mid-plane
  hook_zone_lo: [0.1835, -0.1195, -0.027]
  hook_zone_hi: [0.1865, -0.1125, -0.019]
  engage_point: [0.185, -0.1165, -0.0245]   # the IK start for engage: the slot around the shaft, just under the cap
  pre_engage_offset: [0.0, 0.025, 0.0]      # transfer: the hook zone moved 2.5 cm toward the tool
  contact_distance: 0.012                   # the hammer marker this close to the cap top while touching it
  # Reference 1.6 - 0.01 goal tolerance (16 mm); here 2 mm: what the arm's blows, within its
  # [EST] acceleration and its wrist joints' 10 N m, drive a nail its compliant wrist cannot press
  # in (nail_down above) in a few blows, the optimizer's gate asking 1.5 mm more (a gate asking
  # 3 mm more kept 8 of 14 stage-1 successes under the arm, against 13 of 15). 16 mm would take
  # about fifteen blows.
  down_depth: 0.002
  down_target: 0.0045
  credit_share: 0.9                         # of the down-nail's descent made after a hammer-group part, and no other part, last touched it
  # the nail_down stage's first guess: blows every strike_period knots, the set-point raised
  # strike_lift above where the tool rests on the cap, then strike_press below it (the drive pushes)
  # (the press 5 cm below the cap: the drive, at its 18 N cap, pushes on through the slide, and
  # the gripper carried along the set-points stays clear of the ground)
  strike_lift: 0.10
  strike_press: 0.05
  strike_period: 4
  transfer_distance: 0.003                  # reference 0.3, to the shifted hook zone
  engage_distance: 0.001                    # distance to the hook zone (the zone already has the reference's 0.6 cm reach)
  premature_lift: 0.0009                    # reference 0.09
  up_lift: 0.0179                           # reference 1.8 - 0.01
  up_target: 0.018
  guess_extra_lift: 0.004                   # the extract stage's first guess pulls this much past the target
  pry_force: 2.0                            # N up under the cap left and right of the shaft at once by two of the extract group's parts, less what else pushes the cap: the claw's grip
  pried_share: 0.25                         # of the up-nail's rise made with that grip (any share needs a slot: a block gives 0)
  approach_scale: 0.05                      # progress 1 - d / 5 cm
  transfer_scale: 0.15
  engage_progress_scale: 0.02
  max_penetration: 0.001                    # at every step (the envelope keeps a blow slow enough)
  severe_penetration: 0.004
loss:
  outcome: 200.0        # reference goal 200
  geometry: 5.0         # reference tool_pose 5
  interaction: 0.5      # drive effort (kept low: impacts need it)
  regularization: 0.1   # reference control 0.1
  impact: 2.0           # reference impact 2: downward hammer speed near the cap
  # m/s (reference target 8 model units/s): what the envelope lets a blow reach over a 10 cm stroke
  impact_speed: 0.4
  penetration: 2000.0
  severe: 50.0          # on (deepest penetration - half the severe depth) / 1 mm, squared
  pose_scale: 0.01
optimizer:
  default: cma
  # the optimizer's gates want the claw 0.5 mm inside the hook zone, the nail 3 mm further out,
  # a 4 N (not 2 N) grip over 40 % (not 25 %) of the rise and the down-nail 1.5 mm deeper than the milestones do,
  # so that the 1 ms certification and the arm keep them; and before that: the nail 0.5 mm
  # further out, than the milestones do: the arm's execution keeps them (tracking ~0.3 mm).
  # Held penetration 0.3 mm under the limit: the press a strike ends in goes on into the next
  # knot interval, which the next stage cannot change (seeds 0-7: 3 certified against 2 without)
  gate_margin: {max_penetration: -0.0002, engage_distance: -0.0005, transfer_distance: -0.001, premature_lift: -0.0004, up_lift: 0.003, pry_force: 2.0, pried_share: 0.15, down_depth: 0.0015}
  # simulation steps per stage (the counts that stop stage 1; unused steps are not carried over).
  # What the former 20 core-s (shares 2 : 5 : 4 : 4 : 5) bought on the 2-core development machine
  # (medians of 50 random structures: 151k, 167k, 77k, 66k, 37k steps per core-s by stage); the
  # hammering stage, eight times as long since the nail needs blows, gets 25 generations of it
  stage_budget_steps: [270000, 1200000, 320000, 475000, 600000]
  # each stage's first guess ramps from where the tool is, not from the last set-point: after a
  # strike the drive's set-point sits tens of mm inside the cap and board (hot_core.optimize.stage1)
  ramp_from: tool
  cma: {popsize: 16, sigma: [0.3, 0.1, 0.2, 0.06, 0.1], max_generations: [40, 60, 50, 50, 50]}
  trust_region: {radius: 0.05, radius_max: 0.3, radius_min: 1.0e-3, fd_step: 0.01, max_iterations: [20, 30, 25, 25, 25], growth_ratio: 0.1}
# ---- the geometric oracle (hot_core/search/geometric.py, the rules module's geometric_outcome):
# what a terminal's boxes must show for each milestone, metres in the handle frame ----
oracle:
  # Handle frame under the task's mount (root (0.123, 0, 0) flipped 180 deg about x, handle_quat
  # +90 deg about z): world (x, y, z) = root + (-y, -x, -z). At roll 0 world down is +z; the roll
  # axis is the handle's own (y), so a roll turns any face across the handle (normal x or z) down
  # and stands a shank direction x or z up, never y. Nails (world x 0.185: y = -0.062): the
  # down-nail's cap top at x = -0.03, z = +0.014, the up-nail's cap (18 x 18 x 4 mm, its
  # underside world z -0.021) over a 4 x 4 mm shank at x = +0.12.
  mode: roll              # the reference's auxiliary joint; the claw's shank direction needs it
  # Under roll (about the handle's y, world x), within the action bound 2.0625 rad (118 deg),
  # local +z (world down at roll 0) and +-x (at -+90 deg) can face down, -z cannot (180 deg):
  # world(roll t) = Rx(t) (-y, -x, -z). A strike needs its face turned down; a pry needs the
  # prongs' cap-side ends turned up (-z at roll 0, +x at -90 deg, -x at +90 deg), and the slot
  # opening toward the transfer's motion, world -y (pre_engage_offset: the claw comes from +y),
  # which is local +x, +z, -z at those rolls. The slot straddles the shank across world x
  # (the cap's left and right parts), which a roll keeps: the handle's y.
  strike_normals: ["+z", "+x", "-x"]
  cap_sides: {"-z": "+x", "+x": "+z", "-x": "-z"}   # cap side up -> the slot's open end
  claw_across: y
  strike_width_min: 0.009   # hammer_contact: a striking face at least half the cap wide
  cap_width: 0.018          # nail_down: the face covers the down-nail's 18 mm cap
  strike_clearance: 0.010   # nothing of the tool within 10 mm in front of the face
  shank_width: 0.004        # transfer: the prongs face each other along at least this
  gap_min: 0.0045           # the slot takes the 4 mm shank with 0.25 mm clearance a side
  gap_max: 0.0075           # and at most 1.75 mm play a side (the hook zone's 1.5 mm, plus rounding of the library's 7.07 mm)
  hook_depth: 0.006         # engage: the claw's marker (the prongs' mean centre) at most 6 mm under the cap (the task's hook zone)
  hook_reach: 0.0075        # and the shank's axis at most 7.5 mm beyond it along the slot (hook zone)
  flush_tolerance: 0.001    # their cap-side ends level within 1 mm: both push the cap at once
  cap_half: 0.009           # the cap's half-width: room over the prongs and open slot beyond the tip
  cap_thickness: 0.004
  handle_half: [0.0045, 0.04, 0.0045]
search:
  # the 4-head space is too large to sweep: its terminal count, estimated (hot space --estimate)
  terminal_estimate: {terminals: 92415514, stderr: 912533, source: "hot space hammer_extract_nail --estimate 150000 --estimator superset --seed 1 --json"}
render: {lookat: [0.17, -0.04, -0.04], distance: 0.38, azimuth: 150.0, elevation: -25.0}   # hot render's offscreen camera (metres, degrees)

# ---- reference tool, in the Design structure format ----
# read by hot_core.design.reference_design; checked by hot_core.validate on load
# a cube hammer head on the handle's -X side, and a claw: a cube on +X with two small cuboids
reference_tool:
  rotation_mode: roll
  links:
    - {asset: cube, parent: 0, parent_face: 3, parent_dock: 0, child_face: 0, child_dock: 0, facing: 0, starts_group: true}
    - {asset: cube, parent: 0, parent_face: 1, parent_dock: 0, child_face: 0, child_dock: 0, facing: 0, starts_group: true}
    - {asset: small_cuboid, parent: 2, parent_face: 4, parent_dock: 3, child_face: 0, child_dock: 0, facing: 0, starts_group: false}
    - {asset: small_cuboid, parent: 2, parent_face: 4, parent_dock: 4, child_face: 0, child_dock: 0, facing: 0, starts_group: false}
  groups:
    - {label: hammer, root: 1, leaves: [1]}
    - {label: extract, root: 2, leaves: [3, 4]}
