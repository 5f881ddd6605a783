# SweepBalls: sweep two balls into a dustpan.
name: sweep_balls
grammar:
  assets: [cube, panel, small_cuboid]
  max_head_links: 3
  functions: [sweep]            # one functional group per entry, bound positionally
  leaf_depth_delta: 0
  rotation_modes: [roll, pitch, yaw]
  rollout: {policy: depth_biased, addlink_prob: [0.9, 0.8, 0.65, 0.45, 0.3], reuse_penalty: [0.2, 0.3, 0.5, 0.8, 1.0]}
