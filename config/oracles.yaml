# Geometric outcome oracles (hot_core/search/geometric.py) for `hot bench search TASK
# --oracle geometric`. Lengths in metres, in the handle frame of the task's grammar
# (handle along y, head end at y = -0.04; each task YAML's mount puts that frame in
# the scene). Thresholds were set so that 1e-6..1e-5 of terminals succeed (the
# measured densities are in the README).
version: 1
noise:                      # per terminal, fixed by the oracle seed; successes are never hidden
  invalid_rate: 0.05        # the evaluation crashed: no evidence
  infeasible_rate: 0.02     # a hard constraint failed: category 0
  milestone_drop_rate: 0.03 # one milestone fewer than the geometry earns (not below 0)
  milestone_rise_rate: 0.01 # one more, never to success
  progress_sigma: 0.05      # Gaussian noise on progress, clipped to [0, 1)
tasks:
  torque_bolt:
    stages: 3               # align, engage, turn
    mode: roll              # the turn needs the roll axis
    bolt_centre: [0.0, -0.081035, 0.0]   # world (0.23, 0, 0) under the task's mount
    bolt_half: 0.003        # 6 mm head
    wall_y: -0.098035       # the wall's near face: no box may reach past it
    align_distance: 0.005   # a box within this of the head: aligned
    jaw_clearance: 0.002    # a jaw's face at most this far from the head's side
    jaw_depth: 0.003        # and overlapping the head this much along the axis
    progress_scale: 0.02    # progress falls from 1 to 0 over this distance
  sweep_balls:
    stages: 3               # sweep, contain, hold
    mode: pitch             # the sweeping swing is about the pitch axis
    ball_height_y: -0.0742  # the balls' centres (world z -0.044 under the task's mount)
    ground_y: -0.0802       # the table: no box may reach below it
    face_width_min: 0.012   # sweep: a face at ball height at least one ball wide
    face_width: 0.024       # contain: a face across both balls (z in +-0.012: balls at +-0.005, radius 0.006, 1 mm margin), centred
    lip_depth: 0.010        # hold: a lip at each end standing this far proud of the face
    lip_tolerance: 0.0      # a lip lies wholly beyond the face's span
    progress_scale: 0.02
  scoop_balls:
    # Handle frame under the task's mount (handle_quat +90 deg about x, root (0.19778, 0.065, 0.006)):
    # world (x, y, z) = root + (x, -z, y): the head hangs down (-y is world down), the sweep runs
    # toward world -x = -x, and the two floating balls (centres world y 0.0575 / 0.0725, z -0.06515)
    # lie side by side along z at z = -/+0.0075, their bottoms at y = -0.07615, 5.85 mm above
    # box A's floor (world z -0.076, y = -0.082).
    stages: 3               # approach, sweep, lift
    mode: pitch             # the lift tips the scoop 15 deg about the pitch axis
    ball_radius: 0.005
    floor_thickness_max: 0.00585   # approach: a floor that slides between a floating ball's bottom and the pool's floor
    cavity_width: 0.025     # sweep/lift: across (z) both balls as they float, 15 mm apart, radius 5 mm
    cavity_depth: 0.010     # along the sweep (x): one ball diameter
    wall_height: 0.005      # walls stand a ball radius proud of the floor's top: above a resting ball's centre
    wall_gap: 0.002         # a wall may stand this far off the floor's edge (a 10 mm ball cannot pass)
    handle_half: [0.0045, 0.04, 0.0045]   # the handle's box: the cavity's mouth must be free of it too
  hammer_extract_nail:
    # Handle frame under the task's mount (root (0.123, 0, 0) flipped 180 deg about x, handle_quat
    # +90 deg about z): world (x, y, z) = root + (-y, -x, -z). At roll 0 world down is +z; the roll
    # axis is the handle's own (y), so a roll turns any face across the handle (normal x or z) down
    # and stands a shank direction x or z up, never y. Nails (world x 0.185: y = -0.062): the
    # down-nail's cap top at x = -0.03, z = +0.014, the up-nail's cap (18 x 18 x 4 mm, its
    # underside world z -0.021) over a 4 x 4 mm shank at x = +0.12.
    stages: 5               # hammer_contact, nail_down, transfer, engage, extract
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
# Terminal counts of the spaces too large to sweep (all rotation modes): the one place the
# bench (hot_core.search.geometric.terminal_count) reads them from. Estimates from the
# README's space table: the exact uniform sampler's acceptance rate (hot_core/space_uniform.py,
# an unbiased binomial estimate; its stderr is the real one, about 1%).
terminal_estimates:
  scoop_balls: {terminals: 167118755, stderr: 1125580, source: "hot space scoop_balls --estimate 400000 --estimator superset --seed 1 --json"}
  hammer_extract_nail: {terminals: 92415514, stderr: 912533, source: "hot space hammer_extract_nail --estimate 150000 --estimator superset --seed 1 --json"}
