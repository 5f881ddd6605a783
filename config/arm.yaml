# RealMan RM75-B: the arm the executor plans for and simulates in MuJoCo.
# SI units (metres, kilograms, seconds, radians) unless a key ends in _deg or _mm,
# which keep the datasheet's own numbers so they can be checked against it;
# hot_core.arm.config converts them once on load.
#
# Sources:
#   [RM]  RealMan RM75-B published specifications (datasheet and URDF).
#   [EST] our own estimate; the reasoning is written next to the number.
version: 1

kinematics:
  # [RM] modified (Craig) DH, one row per joint i: [a_{i-1} mm, alpha_{i-1} deg, d_i mm];
  # all joint offsets are 0. d7 = 144 mm is the B version (flange at z = 850.5 mm, zero pose).
  mdh_mm_deg:
    - [0.0,   0.0, 240.5]
    - [0.0, -90.0,   0.0]
    - [0.0,  90.0, 256.0]
    - [0.0, -90.0,   0.0]
    - [0.0,  90.0, 210.0]
    - [0.0, -90.0,   0.0]
    - [0.0,  90.0, 144.0]
  flange_height_zero_pose_mm: 850.5    # [RM] used as a self-check of the model
  working_radius_mm: 610               # [RM]
  tcp_speed_max_m_s: 1.8               # [RM] the handle (our TCP) is slowed to this; refused beyond max_time_stretch x

joints:
  names: [joint1, joint2, joint3, joint4, joint5, joint6, joint7]
  position_limit_deg: [178, 130, 178, 135, 178, 128, 360]     # [RM] symmetric +-
  velocity_limit_deg_s: [180, 180, 225, 225, 225, 225, 225]   # [RM]
  effort_limit_n_m: [60, 60, 30, 30, 10, 10, 10]              # [RM] URDF
  # [EST] not published. "Full speed in 0.5 s" (a = v_max / 0.5 s), rounded down:
  # about a tenth of what the effort limits allow for the stretched arm with a
  # 1 kg gripper and tool (J2: ~40 N m left after gravity over ~0.7 kg m^2).
  acceleration_limit_rad_s2: [6.0, 6.0, 7.5, 7.5, 7.5, 7.5, 7.5]
  # [EST] not published. "Full acceleration in 0.1 s" (j = a_max / 0.1 s).
  jerk_limit_rad_s3: [60.0, 60.0, 75.0, 75.0, 75.0, 75.0, 75.0]
  # [EST] reflected rotor inertia of a harmonic-drive joint module of this size
  # class; not published. It also keeps the light wrist links numerically stiff.
  armature_kg_m2: [0.20, 0.20, 0.10, 0.10, 0.05, 0.05, 0.05]
  damping_n_m_s_rad: [0.5, 0.5, 0.3, 0.3, 0.1, 0.1, 0.1]     # [EST] viscous joint friction

links:
  base_mass_kg: 1.862                                         # [RM]
  mass_kg: [1.574, 1.217, 1.11, 0.685, 0.619, 0.602, 0.107]  # [RM] links 1..7
  # [EST] the inertia tensors are not published: each link is a solid capsule
  # of this radius along its kinematic segment (MuJoCo derives the inertia
  # from the geom and the published mass). Radii match the housings' look.
  radius_m: [0.05, 0.045, 0.04, 0.04, 0.035, 0.035, 0.03]
  base_radius_m: 0.06
  base_height_m: 0.10

gripper:
  # [EST] a parallel-jaw gripper of the size used with this arm (for example
  # RealMan's own or a DH-Robotics AG-95 class gripper): flange to grasp centre,
  # housing radius and mass. The paper's experiments gripped the handle with one.
  length_m: 0.12          # flange to the grasp centre, along the flange's +Z
  radius_m: 0.035
  housing_length_m: 0.084 # the housing's cylinder from the flange (the fingers reach on to the grasp)
  mass_kg: 0.45

tool_mount:
  # The tool hangs off the gripper with its handle axis (handle-frame +Y) along
  # the flange's -Z: the grip end points back toward the arm and the head end
  # (-Y, where primitives hang) points out along the flange's +Z. Rolling the
  # tool about its handle is then joint 7, the joint with the widest range.
  # Handle-frame +X is flange +X, so handle +Z is flange +Y.
  grip_inset_m: 0.015     # the grasp centre sits this far in from the handle's +Y end
  # The tool's mass comes from its volume and config/assets.yaml's
  # material_density_kg_m3 (printed PLA).
  default_handle_half_length_m: 0.04   # config/assets.yaml handle, used when no tool is given
  default_handle_radius_m: 0.0045

base_placement:
  # Automatic: the wrist centres of the whole path should sit at a comfortable
  # distance from the shoulder (the shoulder-wrist distance can range from
  # 0.183 m at |q4| = 135 deg to 0.466 m, singular, at q4 = 0), so the base goes
  # along the mean direction from the handle towards the gripper, horizontally,
  # with the wrist centroid this far from the shoulder and this much below it.
  # The base is turned so that joint 1 is near zero (mid-range) at the centroid.
  wrist_distance_m: 0.33
  wrist_below_shoulder_m: 0.10
  base_z_m: null                # height of the surface the arm stands on; null: free (a pedestal of any height)
  fallback_azimuth_deg: 180     # arm on the world's -X side when the tool points straight up or down
  shoulder_wrist_min_m: 0.20    # cheap pre-check of reachability, inside the 0.183 m geometric bound
  shoulder_wrist_max_m: 0.455   # keeps q4 away from its 0 singularity
  comfort_margin_m: 0.06        # below this margin to either bound, search for a better placement
  max_candidates: 3             # placements planning tries in turn when IK fails from one
  base_clearance_m: 0.2         # searched placements keep the base this far (horizontally) from the handle's path
  search_azimuth_offsets_deg: [0, -20, 20, -40, 40, -60, 60, -90, 90]

ik:
  # damped least squares on MuJoCo's site Jacobian, with the 7th DOF spent in
  # the null space on a preferred posture and on staying off joint limits
  # tight, because the timing differentiates the joint path three times
  position_tolerance_m: 1.0e-5
  orientation_tolerance_rad: 1.0e-4
  unreachable_position_m: 5.0e-4    # residual beyond this after solving: pose refused
  unreachable_orientation_rad: 5.0e-3
  orientation_length_m: 0.1         # 1 rad of orientation error weighs like this many metres
  damping: 1.0e-3                   # DLS damping (m), raised near singularities
  damping_max: 5.0e-2
  singular_value_threshold: 0.02    # below this smallest singular value of the weighted Jacobian, damping ramps up
  max_iterations: 60
  max_step_rad: 0.15                # per-iteration joint step cap: keeps solutions continuous
  subdivide_m: 0.01                 # targets further apart than this (or subdivide_rad) are approached in steps
  subdivide_rad: 0.05
  weight_joints_by_range: true      # weighted least-norm steps: a joint's share grows with its range
  null_gain: 0.5                    # posture step per iteration, solving a first pose
  first_pose_posture_tolerance_rad: 1.0e-3   # a first pose stops optimizing its posture below this swivel step
  null_rate_per_s: 5.0              # along a path: the swivel approaches its preferred posture with a 0.2 s time constant
  null_speed_rad_s: 0.2             # along a path the swivel drifts towards the posture at most this fast
  null_speed_near_limit_rad_s: 1.0  # and at most this fast when a joint is inside the limit zone
  limit_margin_deg: 2.0             # the solver keeps every joint this far inside its limits
  limit_zone_deg: 15.0              # inside this band the null space pushes away from the limit
  singular_at_zero: [4, 6]          # [RM] joints whose zero is a singularity (elbow q4, wrist q6)
  singular_zone_deg: 20.0           # inside this band around zero the null space pushes them away
  clear_enough: 0.5                 # a path keeping half of both zones clear ends the search over base placements
  # Preferred posture: mid-range for J1, J3, J5, J7, and bent (off the q4 = 0
  # elbow and q6 = 0 wrist singularities) for J2, J4, J6. Pure mid-range would
  # pull the elbow and wrist straight, onto the singularities.
  preferred_posture_deg: [0, 30, 0, 90, 0, 60, 0]
  # joint 7 is free: its +-360 deg range is for rolling the tool, and it sits
  # wherever the tool's roll puts it (only its limit zone pushes it)
  posture_weights: [0.2, 0.2, 1.0, 0.3, 1.0, 0.3, 0.0]
  max_joint_step_rad: 0.25          # a larger jump between consecutive path points is a discontinuity

timing:
  # segment-by-segment ruckig (no intermediate_positions: in the community
  # version they need a cloud service)
  velocity_fraction: 0.9            # plan under 90% of the published speed: room for tracking error
  acceleration_fraction: 1.0
  jerk_fraction: 1.0
  follow_input_timing: true         # never faster than the design's own timing
  # Each segment between path points is ruckig's motion into the next point's state on a
  # cubic spline timed inside spline_limit_fraction of the limits; where ruckig's profile
  # would be more than segment_slack longer than the spline's own piece (its synchronized
  # profiles cannot take every duration into a moving target: measured 0.7-1.0 s for a
  # 0.05 s piece of TorqueBolt's turn), the spline's piece, itself within every limit, is used.
  spline_limit_fraction: 0.98
  # A design's motion is cut by its horizon, not brought to rest: the arm passes the
  # path's last point at the path's own speed and brakes after it (time-optimal, ruckig).
  # Stopping on the point instead slowed the whole end of TorqueBolt's turn 3-5x (the
  # roll still turns at 2.3 rad/s there); false: stop on it.
  stop_past_end: true
  segment_slack: 0.02
  min_segment_s: 0.06               # input points closer than this in time are decimated for IK and ruckig
  check_dt_s: 0.01                  # the timed plan is re-checked against the published limits at this spacing
  max_time_stretch: 8.0             # a design the arm can only follow 8x slower (or 8x over the TCP speed) is refused as limit-violating
  # path points are kept at least this close (a fast motion keeps more input
  # points), and input points further apart than this get interpolated poses
  # in between (linear position, slerp), so the joint path follows the Cartesian one
  max_gap_m: 0.03
  max_gap_rad: 0.1
  # and a point is kept where skipping it would cut a corner of the design's
  # path by more than this, at the handle centre or at a probe this far out
  # along the head end (so turning is seen too)
  max_deviation_m: 5.0e-4
  deviation_probe_m: 0.06

execution:
  timestep_s: 0.002                 # the task scenes' step (their contact parameters are tuned at 2 ms)
  settle_s: 0.2                     # hold the last set-point this long before measuring the end
  # Computed-torque feed-forward (mj_inverse of the plan on the arm and tool
  # alone) plus joint PD, clipped at the effort limits. The PD is what resists
  # contact; the feed-forward is what makes free-space tracking tight.
  # [EST] gains: stiff (1 mrad of error at J2 pushes back with 4 N m) yet
  # well inside explicit-step stability at 2 ms with the armature above
  # (sqrt(kp / armature) * dt <= 0.3 for every joint); kd near 2 sqrt(kp * armature),
  # critical damping of the armature alone (the links add inertia, so less).
  kp_n_m_rad: [4000, 4000, 2000, 2000, 800, 800, 400]
  kd_n_m_s_rad: [60, 60, 30, 30, 10, 10, 6]
  # [EST] integral action of each joint's position loop, as ratio ki / kp (1/s): an
  # industrial joint servo holds its position under a steady load (the tool pressing
  # through the compliant wrist), where PD alone would yield kp^-1 of the load torque
  # (33 N at the tool: 7 mm). 50 ms time constant, slow against the PD loop.
  integral_rate_per_s: 20.0
  tracking_rms_tolerance_m: 0.002   # the tolerance a success needs (the aim is 0.001)
  tracking_max_tolerance_m: 0.005
  velocity_violation_tolerance: 1.0e-6   # fraction over a published limit that counts as a violation

validation:
  max_points: 100000
  max_duration_s: 3600.0
  max_abs_position_m: 10.0          # no task world is bigger than a room
  min_dt_s: 1.0e-4
  quaternion_norm_range: [0.5, 2.0] # outside this the quaternion is not a rotation written with rounding

task_scene:
  # hot_core.execution.task_scene: a Design executed by the arm inside its task scene
  trajectory_rate_hz: 100           # a replayed action's handle path is sampled at this rate for planning (as hot_core.evaluate stores it)
  # The executed motion is measured against the scene this often as well (the
  # plan was checked before it was commanded; scene bodies move): a penetration
  # deeper than safety.clearance_tolerance_m fails the execution.
  clearance_interval_s: 0.01
  # The peak tool-scene contact force, here and in stage 1, is the peak of the net force
  # averaged over this window (what a wrist force sensor filtered at 100 Hz reads). A single
  # 2 ms step is not a measurement of a soft-constraint contact: TorqueBolt's jaw lost its
  # contact for one step and came back at twice its force the next (0, then 40.5 N, about
  # 22 N before and after), the impulse unchanged; the single-step peak is reported as well.
  force_window_s: 0.01
  # The step the arm executes at: `certify` (the first of the task's sim.certify_timesteps, the step a
  # stage-1 success must hold at), `sim` (its optimization step) or seconds (a finer step,
  # at most sim.timestep: `hot bench arm-tasks --also-at` probes a verdict with it). At 2 ms TorqueBolt's seed 1
  # kept its engage under the arm, at 1 ms and 0.5 ms it did not (1.48 / 2.29 / 2.46 mm of 2).
  timestep: certify

compliant_wrist:
  # hot_core.arm.model.Wrist: the tool is held through a compliant wrist (a
  # compliance unit / compliant grasp between gripper and tool) instead of
  # rigidly. Stage 1 holds the tool with a compliant, force-limited drive
  # (hot_core/sim: config/tasks/*.yaml `drive`); a stiff arm pressing the same
  # path into a table or a nail met 94-217 N where the drive met at most 40 N
  # (README "Arm execution"). The wrist gives the arm the drive's compliance: three
  # slides along the handle frame and one hinge about the drive's rotation axis,
  # each a servo at zero with this stiffness (kp), damping (kv), force limit and
  # armature: the hinge's is a rotor on it; the slides' is the unit's moving mass
  # (the drive's reflected mass), a body moving with the tool (hot_core.arm.model.add_tool):
  # as the slides' armature it pushed the tool with that mass times the arm's acceleration.
  enabled: true
  # In a task scene the wrist takes the numbers of that task's own drive (they
  # differ: SweepBalls' hinge is stiffer), so the tool meets the scene through
  # exactly the compliance stage 1 assumed; these numbers are the free-space
  # default (the drive of TorqueBolt, ScoopBalls and Hammer).
  match_task_drive: true
  slide: {armature: 1.0, kp: 1600.0, kv: 80.0, force_limit: 40.0}     # kg, N/m, N s/m, N (per axis)
  hinge: {armature: 1.0e-3, kp: 1.6, kv: 0.08, force_limit: 1.0}     # kg m^2, N m/rad, N m s/rad, N m
  # [EST] The most the unit pushes with, whatever the task's drive: what the RM75-B's 10 N m
  # wrist joints (5-7) hold with the tool 0.3-0.4 m beyond joint 5. At SweepBalls' 40 N / 10 N m
  # two executions saturated joints 5 and 6 and lost 9-15 mm of tracking; capped, both keep it.
  # slide: the cap of each slide and of the slides' force together, a magnitude (a force the
  # joints hold whichever way it points: a per-axis box alone let 25 N slides push 37 N and
  # brought joint 6 to 99 % of its 10 N m); hinge: the hinge's torque.
  force_limit_max: {slide: 25.0, hinge: 5.0}
  hinge_axis_handle: [0.0, 1.0, 0.0]   # free space: the compliant turn is about the handle's own axis
  # The part this models, to be fitted between the RM75-B's gripper and the tool (docs/arm.md):
  # a passive compliance unit, translational in three axes about a centred rest (springs and a
  # damper: kp, kv above, the task's drive numbers), with a slip or breakaway limit at the
  # force cap, and a compliant turn about the drive's axis. Its stroke: the arm's verdict fails
  # an execution whose tool deflects further (the reference tools' executions deflect 0.6-10 mm,
  # Hammer's blows 32 mm: the set-point runs on into the board after each blow).
  stroke_m: 0.04
  # the unit's springs are preloaded for the weight of the tool and of its moving mass, as the
  # sim's drive holds the tool gravity-compensated (MuJoCo gravcomp on the tool body, whose
  # chain is the drive's alone); the arm carries that weight: the preload is a force on the
  # wrist's own joints (hot_core.arm.execute.run_servo), not body gravcomp, which MuJoCo
  # applies through the whole chain and so would lift it off the arm's joints too
  gravity_compensated: true
  # What the arm moves the wrist's undeflected handle along, in a task scene
  # (hot_core.execution.task_scene.setpoint_series), measured with
  # `hot bench arm-tasks --seeds 16` (kept under the arm per task: TorqueBolt,
  # SweepBalls, ScoopBalls, Hammer; README "Arm execution"):
  #   tool_path: the tool's own path in stage 1 (the Design's trajectory); the
  #     wrist yields where the slower arm meets the scene differently from the
  #     drive. 10, 11, 11, 8 of 16, 14, 16, 14; peak contact force at most 1.25x stage 1.
  #   clipped_setpoints: the drive's set-points filtered by its time constant
  #     kv / kp (w + (kv/kp) w' = s: the wrist then exerts the drive's own force
  #     kp (s - x) - kv x' at the design's timing), kept within force_limit / kp
  #     of the tool. 4, 12, 11, 3: the arm's time stretch (3.5-6x on TorqueBolt)
  #     breaks the equivalence, and SweepBalls' and Hammer's forces saturate the
  #     RM75-B's wrist joints (10 N m), which then miss the tracking tolerance.
  #   drive_force: the tool's stage-1 path plus the drive's (force-limited)
  #     stage-1 force as the wrist's preload, kp (w - x) = F: 5, 14, 9, 2 (best on
  #     SweepBalls; the force's damping part makes the path rough, and the arm
  #     slows it 2.5-5x).
  #   filtered_setpoints (unclipped), setpoints (raw): no better on the seeds
  #     tool_path loses.
  # Those figures predate the arm's timing fix (spline pieces, braking past the end) and the
  # noslip fix. A task may choose its own (its YAML's arm.follow). Where the arm follows the
  # design at its own timing, filtered_setpoints is the drive exactly: TorqueBolt (its drive
  # envelope is the arm's) keeps 13 of 14 stage-1 successes with contact forces at most 1.46x
  # stage 1's, against 14 of 15 at up to 2.7x with tool_path. SweepBalls keeps 10 of 13 with
  # tool_path; with filtered_setpoints at its drive's 40 N / 10 N m the wrist joints saturate (2
  # of 13 lost to tracking), and at 25 N / 5 N m it kept 13 of 15 but a single cube then sweeps
  # both balls in (tests/test_degenerate_tools.py), so neither is taken; with the raw set-points
  # (setpoints) all 13 keep the task and 11 the tracking tolerance, 13 with force_limit_max
  # above. SweepBalls follows the filtered set-points, with its slide limits in the drive's frame
  # (config/tasks/sweep_balls.yaml says why).
  # ScoopBalls keeps 15 of 15 with tool_path (15 with filtered_setpoints).
  # A task's YAML may also place the slides' force limits in its drive's frame (arm:
  # {wrist_limits: task_frame}; default wrist, along the slides, which roll with joint 7):
  # hot_core.arm.model.Wrist.limit_frame, README "What the simulator promised".
  follow: tool_path

safety:
  # hot_core.arm.clearance: checked on the plan before anything is commanded
  # (and the executed motion is measured the same way). The arm's links and
  # gripper do not collide in the model; they are measured against the scene's
  # colliding geoms (arm-scene) and against the tool (arm-tool).
  check_interval_s: 0.01            # plan samples this far apart are checked
  clearance_tolerance_m: 0.001      # a penetration deeper than this refuses the plan
  clearance_distmax_m: 0.05         # distances beyond this are not resolved (only "clear")
  # geoms that hold the tool or stand on the ground are not measured against them
  holds_tool: [link7_geom, gripper]
  stands_on_ground: [base_geom, link1_geom]

interface:
  # The arm the executor commands (hot_core.arm.interface): `mujoco` simulates
  # the RM75-B in-process; `joint_trajectory_controller` sends the timed plan
  # as trajectory_msgs/JointTrajectory to a ros2_control
  # joint_trajectory_controller and reads tracking back from
  # sensor_msgs/JointState (hot_ros.arm_bridge). The ROS side may override
  # every topic with node parameters.
  kind: mujoco
  controller_rate_hz: 100.0         # the plan is sent sampled at this rate (positions, velocities, accelerations)
  trajectory_topic: /joint_trajectory_controller/joint_trajectory
  joint_states_topic: /joint_states
  joint_state_rate_hz: 100.0        # the MuJoCo arm node publishes its joint states this often
  start_tolerance_rad: 0.01         # the arm must be this close to the plan's first point, or the plan is refused
  feedback_timeout_s: 5.0           # after the plan's end, wait this long for the arm to report it
