# ScoopBalls: scoop two balls floating on water and lift them clear.
name: scoop_balls
grammar:
  assets: [cube, panel, small_cuboid]
  max_head_links: 4
  functions: [scoop]
  leaf_depth_delta: 1
  rotation_modes: [roll, pitch, yaw]
  rollout: {policy: uniform}
