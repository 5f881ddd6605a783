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
