# Hammer&ExtractNail: hammer one nail down, then pry a second one out.
name: hammer_extract_nail
grammar:
  assets: [cube, small_cuboid]  # no panel, as in the paper
  max_head_links: 4
  functions: [hammer, extract]
  leaf_depth_delta: 0
  rotation_modes: [roll, pitch, yaw]
  rollout: {policy: factorized}
