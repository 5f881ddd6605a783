# Holding: a minimal one-group grammar (1 head) for tests and quick checks.
name: holding
grammar:
  assets: [cube, panel, small_cuboid]
  max_head_links: 1
  functions: [hold]
  leaf_depth_delta: 0
  rotation_modes: [roll, pitch, yaw]
  rollout: {policy: uniform}
milestones: [{name: hold}]   # one BASS stage (no simulation: the synthetic evaluator scores it)
