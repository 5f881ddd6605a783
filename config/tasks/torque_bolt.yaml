# TorqueBolt: engage a hex bolt head and turn it by 120 degrees.
name: torque_bolt
grammar:
  assets: [cube, panel, small_cuboid]
  max_head_links: 3
  functions: [torque]
  leaf_depth_delta: 0
  rotation_modes: [roll, pitch, yaw]
  rollout: {policy: depth_biased, addlink_prob: [0.9, 0.8, 0.65, 0.45, 0.3, 0.2], reuse_penalty: [0.2, 0.3, 0.5, 0.8, 1.0, 1.0]}
