# The executor node's limits and policies (hot_ros/executor.py). Every key is also a
# read-only node parameter of the same meaning (named in brackets), so a launch may set it
# once; nothing here can be changed while the node runs. hot_core.execution.inputs reads
# and checks this file.
version: 1

input:
  # [max_message_bytes] a hot/design or hot/trajectory message whose serialized size is
  # larger than this is refused before it is deserialized or parsed. 16 MiB holds a
  # 36,000-point trajectory as JSON (about 6 MiB) with room to spare.
  max_message_bytes: 16777216
  # [max_json_depth] JSON arrays and objects nested deeper than this are refused before
  # parsing. A Design needs 5 (trajectory.position[i][j] inside the document), its
  # evaluation details a few more.
  max_json_depth: 32
  # [max_number_digits] a JSON integer written with more digits than this is refused (the
  # JSON reader would otherwise build an integer of any length, which no float can hold).
  max_number_digits: 40
  # [history_depth] the depth (KEEP_LAST) of the hot/design and hot/trajectory
  # subscriptions: a burst waits in DDS instead of overwriting itself. Messages the
  # middleware reports lost are reported on hot/arm/report.
  history_depth: 100
  # [intake_max_messages, intake_max_bytes] messages received but not yet screened; one that
  # does not fit is refused (reported), never silently dropped.
  intake_max_messages: 256
  intake_max_bytes: 268435456

plan:
  # [max_plan_points, max_plan_duration_s] a handle trajectory (a Design's or a bare one)
  # with more points, or lasting longer, is refused before anything is planned. Task
  # designs last a few seconds at 100 Hz; two minutes plan and rehearse in about 3 s.
  max_points: 12000
  max_duration_s: 120.0

queue:
  # [queue_max_jobs] screened jobs waiting for the arm while one runs
  max_jobs: 4
  # [queue_policy] when the queue is full: newest_wins (the oldest waiting job is dropped,
  # with a report) or reject_when_full (the new job is refused, with a report)
  policy: newest_wins
  # [supersede] a newer Design that passed its checks cuts the running job: its playback
  # or controller trajectory stops at the next joint state, and it is reported superseded
  supersede: true

agreement:
  # [agreement_position_m, agreement_orientation_rad, agreement_time_s] a Design's stored
  # trajectory must match the handle path its action gives when replayed in its task scene
  # (the replay is what runs) within these, at every stored point, over the same span
  position_m: 0.001
  orientation_rad: 0.01
  time_s: 0.005

trajectories:
  # [execute_bare_trajectories] a bare hot/trajectory (poses without a tool) is executed
  # only when true; otherwise each is refused with a report
  execute: false
  # [trajectory_scene] with task_scene on, the task whose scene a bare trajectory is planned
  # and checked in (the arm's clearance to its ground, table and objects); empty: bare
  # trajectories need task_scene:=false (free space)
  scene: ""
  # [trajectory_grace_s] a hot/trajectory whose motion equals a Design's received within
  # this long of it (before or after) is that Design's copy: skipped, with a report
  grace_s: 1.0

verification:
  # [preview_unverified] run Designs that are not verified (hot_core.design.verification:
  # a certified success the arm executed in its task scene) on the simulated arm only;
  # refused at start with arm_interface joint_trajectory_controller
  preview_unverified: false
