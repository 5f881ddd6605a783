"""The HOT executor node: verified Designs in, RM75-B plans and execution reports out.

Subscribes
  hot/design      std_msgs/String (latched): a Design JSON. Executed only when verified
                  (hot_core.design.verification: a certified success the arm executed in its
                  task scene); preview_unverified:=true previews others on the simulated arm
  hot/trajectory  trajectory_msgs/MultiDOFJointTrajectory: handle poses (first transform of each
                  point) in the task world. Executed only with execute_bare_trajectories:=true;
                  the copy of a Design's motion (the designer publishes both) is skipped
Publishes
  hot/arm/plan          trajectory_msgs/JointTrajectory (latched): the timed joint plan
  hot/arm/joint_states  sensor_msgs/JointState: the simulated arm while it executes
  hot/arm/report        std_msgs/String (latched, the last history_depth kept): one report per
                        input, executed, refused, skipped or dropped, as JSON whose "schema" and
                        "version" keys name its format (hot.execution_report, 1); "sequence"
                        numbers the inputs in order of arrival, "source" names the topic
  hot/arm/status        diagnostic_msgs/DiagnosticArray (latched): the same, for rqt/diagnostics
Serves
  hot/arm/cancel        std_srvs/Trigger: stop the running job and drop the waiting ones (each reported)

Every input is screened before anything is planned (hot_core.execution.inputs, limits in
config/executor.yaml): a size cap on the serialized message, a nesting-depth cap on the text,
then JSON with bounded integers and every number finite, the Design's checks and its
verification, the plan's limits, and the agreement of its stored trajectory with the replay
of its action (the replay is what runs). Planning, every check of the plan and the rehearsal
on the MuJoCo arm are hot_core.execution (the task scene, or free space); only a plan that
passed them all is published and commanded. The arm is the in-process MuJoCo RM75-B or, with
arm_interface:=joint_trajectory_controller, a real arm's ros2_control controller through
hot_ros.arm_bridge (its base pose then given, never searched).

Three threads: the ROS callbacks only take each message (serialized) into a bounded intake;
a screening thread checks it and queues the job (hot_core.execution.queueing: bounded, a
full queue drops the oldest or refuses the newest, and a newer Design may cut the running
job); a worker plans and executes one job at a time. Nothing leaves without a report, and
no input, however malformed, stops the node. All parameters are read-only.
"""
import collections
import itertools
import math
import threading
import time

import rclpy
from builtin_interfaces.msg import Duration
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint, MultiDOFJointTrajectory

from hot_ros.parameters import FLOATS, ParameterError, declare

# Every parameter of the node: (default, kind, meaning). None: the default is config/executor.yaml's.
PARAMETERS = {
    "fastest": (False, bool, "run a design as fast as the arm's limits allow (its timing scaled uniformly) "
                             "instead of at its own timing"),
    "joint_state_rate_hz": (50.0, float, "rate of hot/arm/joint_states during playback of an execution"),
    "realtime_factor": (1.0, float, "playback speed of joint states: 1 = real time, 0 = as fast as possible"),
    "base_pose": ([0.0], FLOATS, "arm base in the task world as [x, y, z, yaw_deg]; [0.0]: placed automatically "
                                 "(the simulated arm only: joint_trajectory_controller needs it given)"),
    "base_z": (float("nan"), float, "with automatic placement, height of the surface the arm stands on; NaN: free"),
    "frame_id": ("world", str, "frame of the task world, for message headers"),
    # On by default: the question a Design's execution answers is whether the task still succeeds
    # when the arm moves the tool (under a second per Design); set it off to check only planning
    # and tracking of a Design's motion, in free space.
    "task_scene": (True, bool, "execute a Design inside its task scene and judge the task's milestones "
                               "(hot_core.execution.task_scene): the report adds task_success, milestones and the "
                               "task outcome, and success then also needs the task achieved; a bare trajectory "
                               "runs in trajectory_scene's scene"),
    "arm_interface": ("", str, "the arm to command: mujoco (in-process, joint states on hot/arm/joint_states) or "
                               "joint_trajectory_controller (the bridge to a ros2_control controller); empty: "
                               "config/arm.yaml interface.kind"),
    "controller_topic": ("", str, "the bridge's trajectory_msgs/JointTrajectory topic; empty: config/arm.yaml "
                                  "interface.trajectory_topic"),
    "controller_joint_states_topic": ("", str, "the bridge's sensor_msgs/JointState topic; empty: config/arm.yaml "
                                               "interface.joint_states_topic"),
    # config/executor.yaml: the limits and policies (its comments say more)
    "preview_unverified": (("verification", "preview_unverified"), None,
                           "also run Designs that are not verified, on the simulated arm only"),
    "execute_bare_trajectories": (("trajectories", "execute"), None, "execute bare hot/trajectory messages"),
    "trajectory_scene": (("trajectories", "scene"), None, "the task whose scene bare trajectories are checked in"),
    "trajectory_grace_s": (("trajectories", "grace_s"), None, "a hot/trajectory equal to a Design's motion received "
                                                              "within this long of it is its copy: skipped"),
    "max_message_bytes": (("input", "max_message_bytes"), None, "serialized size cap of an input message"),
    "max_json_depth": (("input", "max_json_depth"), None, "nesting cap of a Design's JSON, checked before parsing"),
    "max_number_digits": (("input", "max_number_digits"), None, "digits cap of a JSON integer"),
    "history_depth": (("input", "history_depth"), None, "depth of the input subscriptions and of hot/arm/report"),
    "intake_max_messages": (("input", "intake_max_messages"), None, "messages received, not yet screened"),
    "intake_max_bytes": (("input", "intake_max_bytes"), None, "their serialized bytes"),
    "max_plan_points": (("plan", "max_points"), None, "points of a trajectory that may be planned"),
    "max_plan_duration_s": (("plan", "max_duration_s"), None, "duration of a trajectory that may be planned"),
    "queue_max_jobs": (("queue", "max_jobs"), None, "screened jobs waiting while one runs"),
    "queue_policy": (("queue", "policy"), None, "a full queue: newest_wins or reject_when_full"),
    "supersede": (("queue", "supersede"), None, "a newer screened Design cuts the running job"),
    "agreement_position_m": (("agreement", "position_m"), None, "stored trajectory vs the action's replay"),
    "agreement_orientation_rad": (("agreement", "orientation_rad"), None, "stored trajectory vs the action's replay"),
    "agreement_time_s": (("agreement", "time_s"), None, "stored trajectory's span vs the action's replay"),
}

# hot/arm/report's JSON names its format, as the Design JSON does ("schema": "hot.design").
REPORT_SCHEMA, REPORT_VERSION = "hot.execution_report", 1
ARM_KINDS_SIMULATED = ("mujoco",)
LATCHED = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL, reliability=ReliabilityPolicy.RELIABLE)


def _latched(depth: int) -> QoSProfile:
    return QoSProfile(depth=depth, durability=DurabilityPolicy.TRANSIENT_LOCAL, reliability=ReliabilityPolicy.RELIABLE)


def _duration(t: float) -> Duration:
    sec = int(math.floor(t))
    return Duration(sec=sec, nanosec=int(round((t - sec) * 1e9)) % 1_000_000_000)


def trajectory_from_msg(msg: MultiDOFJointTrajectory) -> dict:
    """MultiDOFJointTrajectory -> the handle trajectory dict of hot_core.arm."""
    t, pos, quat = [], [], []
    for k, p in enumerate(msg.points):
        if not p.transforms:
            raise ValueError(f"hot/trajectory point {k} has no transform")
        tf = p.transforms[0]
        t.append(p.time_from_start.sec + p.time_from_start.nanosec * 1e-9)
        pos.append([tf.translation.x, tf.translation.y, tf.translation.z])
        quat.append([tf.rotation.w, tf.rotation.x, tf.rotation.y, tf.rotation.z])
    return {"t": t, "position": pos, "quaternion": quat}


def read_parameters(node) -> tuple[dict, dict]:
    """(parameter values, executor settings with the parameters applied), or ParameterError."""
    from hot_core.errors import ConfigError
    from hot_core.execution.inputs import check_setting, executor_settings
    settings = executor_settings()
    table = {}
    for name, (default, kind, text) in PARAMETERS.items():
        if kind is None:   # from config/executor.yaml: its value is the default, its type the kind
            value = settings[default[0]][default[1]]
            table[name] = (value, type(value), text + f" (config/executor.yaml {'.'.join(default)})")
        else:
            table[name] = (default, kind, text)
    values = declare(node, table)
    for name, (default, kind, _text) in PARAMETERS.items():
        if kind is None:
            try:
                settings[default[0]][default[1]] = check_setting("config/executor.yaml", default, values[name])
            except ConfigError as exc:
                raise ParameterError(name, str(exc).split(": ", 2)[-1]) from None
    return values, settings


class ExecutorNode(Node):
    def __init__(self):
        super().__init__("hot_executor")
        from hot_core.execution.queueing import JobQueue, Twins
        self.p, self.settings = read_parameters(self)
        self._check_start()
        depth = self.settings["input"]["history_depth"]
        self.pub_plan = self.create_publisher(JointTrajectory, "hot/arm/plan", LATCHED)
        self.pub_joints = self.create_publisher(JointState, "hot/arm/joint_states", 10)
        self.pub_report = self.create_publisher(String, "hot/arm/report", _latched(depth))
        self.pub_status = self.create_publisher(DiagnosticArray, "hot/arm/status", LATCHED)
        self._report_lock = threading.Lock()
        self._seq = itertools.count(1)
        self._make_arm()
        # the intake: (Job, serialized bytes) in order of arrival, bounded in count and bytes
        self._intake = collections.deque()
        self._intake_bytes = 0
        self._intake_cv = threading.Condition()
        q = self.settings["queue"]
        self.jobs = JobQueue(q["max_jobs"], q["policy"])
        self.twins = Twins(self.settings["trajectories"]["grace_s"])
        self._run_lock = threading.Lock()
        self.running = None            # the Job the worker holds
        self._newest_design = 0        # sequence of the newest Design queued
        self.stopping = threading.Event()
        self._subscribe("hot/design", String, self.on_design, _latched(depth))
        self._subscribe("hot/trajectory", MultiDOFJointTrajectory, self.on_trajectory,
                        QoSProfile(depth=depth, reliability=ReliabilityPolicy.RELIABLE))
        self.create_service(Trigger, "hot/arm/cancel", self.on_cancel)
        self.screener = threading.Thread(target=self._screen_loop, name="hot-executor-screen", daemon=True)
        self.worker = threading.Thread(target=self._work_loop, name="hot-executor-work", daemon=True)
        self.screener.start()
        self.worker.start()
        self.get_logger().info(
            "ready: send a verified Design on hot/design"
            + (" (unverified ones previewed)" if self.settings["verification"]["preview_unverified"] else "")
            + (" or poses on hot/trajectory" if self.settings["trajectories"]["execute"] else
               "; bare hot/trajectory messages are refused (execute_bare_trajectories:=false)"))

    # -- start-up: settings that make no sense, or are unsafe, stop the node here ----------------
    def _check_start(self):
        from hot_core.arm.config import load_arm_config
        from hot_core.arm.interface import KINDS, interface_settings
        from hot_core.tasks import task_names
        p = self.p
        self.arm_cfg = load_arm_config()
        self.arm_kind = p["arm_interface"] or interface_settings(self.arm_cfg)["kind"]
        if self.arm_kind not in KINDS:
            raise ParameterError("arm_interface", f"must be one of {', '.join(KINDS)}, got {self.arm_kind!r}")
        bp = p["base_pose"]
        if len(bp) == 4 and all(math.isfinite(v) for v in bp):
            self.base = (bp[:3], math.radians(bp[3]))
        elif bp == [0.0]:
            self.base = None
        else:
            raise ParameterError("base_pose", f"must be [x, y, z, yaw_deg] (4 finite numbers) or [0.0] for automatic "
                                              f"placement, got {bp}")
        if not (math.isnan(p["base_z"]) or math.isfinite(p["base_z"])):
            raise ParameterError("base_z", f"must be finite or NaN, got {p['base_z']}")
        if not (math.isfinite(p["realtime_factor"]) and p["realtime_factor"] >= 0):
            raise ParameterError("realtime_factor", f"must be 0 or positive, got {p['realtime_factor']}")
        if not (math.isfinite(p["joint_state_rate_hz"]) and p["joint_state_rate_hz"] > 0):
            raise ParameterError("joint_state_rate_hz", f"must be positive, got {p['joint_state_rate_hz']}")
        if self.arm_kind not in ARM_KINDS_SIMULATED:
            if self.base is None:
                raise ParameterError("base_pose", f"arm_interface {self.arm_kind} commands a real arm: give its base "
                                                  "pose in the task world as [x, y, z, yaw_deg] (it is never searched)")
            if self.settings["verification"]["preview_unverified"]:
                raise ParameterError("preview_unverified", f"previews run on the simulated arm only, not with "
                                                           f"arm_interface {self.arm_kind}")
        scene = self.settings["trajectories"]["scene"]
        if scene and scene not in task_names():
            raise ParameterError("trajectory_scene", f"{scene!r} is not a known task ({', '.join(task_names())})")
        if self.settings["trajectories"]["execute"] and p["task_scene"] and not scene:
            raise ParameterError("trajectory_scene", "execute_bare_trajectories needs the scene they are checked in "
                                                     "(trajectory_scene:=TASK), or task_scene:=false for free space")

    def _make_arm(self):
        """The arm interface (hot_core.arm.interface): in-process MuJoCo, or the bridge."""
        self.bridge = None
        if self.arm_kind == "joint_trajectory_controller":
            from hot_ros.arm_bridge import JointTrajectoryBridge
            self.bridge = JointTrajectoryBridge(self, self.arm_cfg, self.p["controller_topic"] or None,
                                                self.p["controller_joint_states_topic"] or None)
            self.get_logger().info(f"arm: joint_trajectory_controller bridge on {self.bridge.trajectory_topic} "
                                   f"(feedback {self.bridge.joint_states_topic}), base at {self.p['base_pose']}")

    def _subscribe(self, topic, msg_type, callback, qos):
        """A raw subscription (the serialized message is sized before anything is built from it);
        messages the middleware reports lost are reported."""
        from rclpy.event_handler import SubscriptionEventCallbacks

        def lost(info, topic=topic):
            self._report_unnumbered(topic, {"reason": "lost", "message": f"{info.total_count_change} message(s) on "
                                                                         f"{topic} lost in the middleware"})
        try:
            self.create_subscription(msg_type, topic, callback, qos, raw=True,
                                     event_callbacks=SubscriptionEventCallbacks(message_lost=lost))
        except Exception:   # a middleware without the event: the subscription alone
            self.create_subscription(msg_type, topic, callback, qos, raw=True)

    # -- inputs: only take them in ------------------------------------------------------------------
    def on_design(self, raw: bytes):
        self._receive("design", raw)

    def on_trajectory(self, raw: bytes):
        self._receive("trajectory", raw)

    def _receive(self, source: str, raw: bytes):
        from hot_core.execution.queueing import Job
        job = Job(next(self._seq), source, time.monotonic())
        try:
            size, lim = len(raw), self.settings["input"]
            if size > lim["max_message_bytes"]:
                self._refuse(job, "too_large", f"hot/{source}: {size} serialized bytes; at most "
                                               f"{lim['max_message_bytes']} are accepted (max_message_bytes)")
                return
            with self._intake_cv:
                full = (len(self._intake) >= lim["intake_max_messages"]
                        or self._intake_bytes + size > lim["intake_max_bytes"])
                if not full:
                    self._intake.append((job, raw))
                    self._intake_bytes += size
                    self._intake_cv.notify()
            if full:
                self._refuse(job, "intake_full", f"hot/{source}: {len(self._intake)} messages "
                                                 f"({self._intake_bytes} bytes) wait to be screened; not taken")
        except Exception as exc:   # nothing an input does may stop the node
            self._failed(job, exc)

    def on_cancel(self, request, response):
        running = self.running
        cut = running is not None and running.cut_with("cancelled", "cancelled (hot/arm/cancel)")
        dropped = self.jobs.drain()
        for job in dropped:
            self._refuse(job, "cancelled", f"dropped from the queue by hot/arm/cancel (it waited "
                                           f"{time.monotonic() - job.received:.2f} s)")
        parts = ([f"stopping #{running.sequence}"] if cut else []) + [f"dropped #{j.sequence}" for j in dropped]
        response.success = True
        response.message = "; ".join(parts) if parts else "nothing to cancel"
        self.get_logger().info(f"hot/arm/cancel: {response.message}")
        return response

    # -- screening: every check before planning ------------------------------------------------------
    def _screen_loop(self):
        while not self.stopping.is_set():
            with self._intake_cv:
                if not self._intake:
                    due = self.twins.next_due()
                    self._intake_cv.wait(0.5 if due is None else max(0.0, min(0.5, due - time.monotonic())))
                item = self._intake.popleft() if self._intake else None
                if item is not None:
                    self._intake_bytes -= len(item[1])
            upto = time.monotonic() if item is None else item[0].received
            try:
                if item is not None:
                    self._screen(*item)
                for job in self.twins.due(upto):
                    self._bare(job)
            except Exception as exc:   # nothing an input does may stop the node
                self._failed(item[0] if item is not None else None, exc)

    def _screen(self, job, raw: bytes):
        from hot_core.execution.inputs import InputRefused, motion_key, parse_document, screen_design
        try:
            if job.source == "design":
                doc = parse_document(deserialize_message(raw, String).data, self.settings)
                del raw
                job.key = motion_key(doc.get("trajectory")) if isinstance(doc, dict) else None
                for twin in self.twins.design(job.key, job.sequence, job.received):
                    self._skip_twin(twin, job.sequence, job.received)
                if isinstance(doc, dict) and "schema" not in doc and "trajectory" in doc:
                    job.payload = doc["trajectory"]      # a bare trajectory document, on hot/design
                    self._bare(job)
                    return
                job.payload = screen_design(doc, self.settings, where="hot/design",
                                            preview_unverified=self.settings["verification"]["preview_unverified"])
                self._enqueue(job)
                return
            msg = deserialize_message(raw, MultiDOFJointTrajectory)
            del raw
            cap = self.settings["plan"]["max_points"]
            if len(msg.points) > cap:
                raise InputRefused("over_limit", f"hot/trajectory: {len(msg.points)} points; at most {cap} are "
                                                 "planned (max_plan_points)")
            try:
                job.payload = trajectory_from_msg(msg)
            except ValueError as exc:
                raise InputRefused("invalid", str(exc)) from None
            job.key = motion_key(job.payload)
            twin_of = self.twins.trajectory(job)
            if twin_of is not None:
                self._skip_twin(job, *twin_of)
            elif self.twins.grace_s <= 0:
                self._bare(job)
            # else: held until trajectory_grace_s has passed without its Design (Twins.due)
        except InputRefused as exc:
            self._refuse(job, exc.reason, str(exc))

    def _skip_twin(self, job, design_sequence: int, design_received: float):
        self._refuse(job, "duplicate", f"the motion of the Design received as #{design_sequence} "
                                       f"({abs(job.received - design_received):.3f} s apart): that Design's report "
                                       "says what became of it; not executed a second time")

    def _bare(self, job):
        """A bare trajectory whose grace has passed: refused unless execute_bare_trajectories."""
        from hot_core.execution.inputs import InputRefused, screen_trajectory
        if not self.settings["trajectories"]["execute"]:
            self._refuse(job, "bare_trajectories_off", f"hot/{job.source}: a bare trajectory (no Design, no tool); "
                                                       "executed only with execute_bare_trajectories:=true")
            return
        try:
            job.payload = {"trajectory": screen_trajectory(job.payload, self.settings, f"hot/{job.source}")}
        except InputRefused as exc:
            self._refuse(job, exc.reason, str(exc))
            return
        job.payload["bare"] = True
        self._enqueue(job)

    def _enqueue(self, job):
        with self._run_lock:
            accepted, dropped = self.jobs.put(job)
            is_design = accepted and not job.payload.get("bare")
            if is_design:
                self._newest_design = job.sequence
            running = self.running
        for d in dropped:
            if d is job:
                self._refuse(job, "queue_full", f"{len(self.jobs)} jobs wait for the arm (queue_max_jobs, "
                                                "queue_policy reject_when_full): not taken")
            else:
                self._refuse(d, "dropped", f"dropped from the full queue for the newer #{job.sequence} "
                                           "(queue_policy newest_wins)")
        if is_design and running is not None and self.settings["queue"]["supersede"]:
            running.cut_with("superseded", f"superseded by the Design received as #{job.sequence}")

    # -- the work: one job at a time -------------------------------------------------------------------
    def _work_loop(self):
        while True:
            job = self.jobs.get(timeout=0.5)
            if job is None:
                if self.stopping.is_set():
                    return
                continue
            with self._run_lock:
                self.running = job
                newer = self._newest_design > job.sequence
            if newer and self.settings["queue"]["supersede"]:
                job.cut_with("superseded", f"superseded by the Design received as #{self._newest_design}")
            try:
                self._execute(job)
            except Exception as exc:   # nothing an input does may stop the node
                self._failed(job, exc)
            finally:
                with self._run_lock:
                    self.running = None

    def _execute(self, job):
        from hot_core.arm.errors import TrajectoryRefused
        from hot_core.execution import execute_design, safety_refusal
        if job.cut.is_set():
            self._refuse(job, job.cut_reason, job.cut_message + "; not planned")
            return
        p, bare = self.p, bool(job.payload.get("bare"))
        bz = None if math.isnan(p["base_z"]) else p["base_z"]
        timing = False if p["fastest"] else None
        # 1. plan, check every limit and clearance, rehearse on the MuJoCo arm (in the task scene,
        #    or the configured scene for a bare trajectory, unless task_scene is off): nothing is
        #    commanded yet
        if bare and p["task_scene"]:
            from hot_core.execution.bare import execute_in_scene
            out = execute_in_scene(job.payload["trajectory"], self.settings["trajectories"]["scene"],
                                   base_pose=self.base, base_z=bz, cfg=self.arm_cfg, follow_timing=timing, keep=True)
        elif bare:
            out = execute_design({"trajectory": job.payload["trajectory"]}, task_scene=False, base_pose=self.base,
                                 base_z=bz, cfg=self.arm_cfg, follow_timing=timing, keep=True,
                                 where=f"hot/{job.source}")
        else:
            out = execute_design(job.payload["doc"], task_scene=p["task_scene"], base_pose=self.base, base_z=bz,
                                 cfg=self.arm_cfg, follow_timing=timing, keep=True, where="hot/design")
            out["verified"] = job.payload["verified"]
            if not job.payload["verified"]:
                out["preview"] = f"not verified ({job.payload['why_not']}): previewed on the simulated arm"
        report = out.pop("report", None)
        refusal = safety_refusal(out)
        if out["refused"] or refusal is not None or report is None:
            # refused: published only as a report, never as a plan or a command
            if refusal is not None:
                out.update(success=False, refused=True, **refusal)
            out.setdefault("refused", True)
            self._publish_report(out, job)
            return
        if job.cut.is_set():
            out.update(success=False, refused=True, reason=job.cut_reason,
                       message=job.cut_message + "; planned, never commanded")
            self._publish_report(out, job)
            return
        # 2. the plan passed every check: command the arm
        out["interface"] = self.arm_kind
        if self.bridge is not None:
            try:
                arm_report = self.bridge.execute(report.plan, job.cut)
            except TrajectoryRefused as exc:
                out.update(success=False, refused=True, **exc.as_dict())
                self._publish_report(out, job)
                return
            except TimeoutError:
                if not job.cut.is_set():
                    raise
                arm_report = None
            self.pub_plan.publish(self._plan_msg(report))
            if job.cut.is_set():
                self.bridge.hold()
                out.update(success=False, cut=True, reason=job.cut_reason,
                           message=job.cut_message + "; the controller was told to hold")
                self._publish_report(out, job)
                return
            out["rehearsal"] = {k: out.get(k) for k in ("tracking_rms_m", "tracking_max_m", "limit_violations",
                                                        "success", "reasons")}
            arm = arm_report.summary()
            out["arm"] = {k: arm[k] for k in ("tracking_rms_m", "tracking_max_m", "orientation_rms_rad",
                                              "orientation_max_rad", "servo_rms_m", "limit_violations",
                                              "violations", "effort_saturated_steps", "duration_s", "reasons")}
            out.update(tracking_rms_m=arm["tracking_rms_m"], tracking_max_m=arm["tracking_max_m"])
            out["limit_violations"] = int(out["limit_violations"]) + int(arm["limit_violations"])
            if arm["reasons"]:
                out["success"] = False
                out["reasons"] = list(out.get("reasons") or []) + [f"arm: {r}" for r in arm["reasons"]]
        else:
            self.pub_plan.publish(self._plan_msg(report))
            played = self._play(report, job)
            if played is not None:
                out.update(success=False, cut=True, reason=job.cut_reason, message=job.cut_message
                           + f"; playback stopped at {played:.2f} s of {report.duration_s:.2f} s")
        self._publish_report(out, job)

    def _plan_msg(self, report) -> JointTrajectory:
        plan = report.plan
        msg = JointTrajectory()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.header.frame_id = self.p["frame_id"]
        msg.joint_names = list(plan.cfg.joint_names)
        t, q, qd, qdd = plan.timed.waypoints()
        for k in range(len(t)):
            msg.points.append(JointTrajectoryPoint(
                positions=q[k].tolist(), velocities=qd[k].tolist(), accelerations=qdd[k].tolist(),
                time_from_start=_duration(float(t[k]))))
        return msg

    def _play(self, report, job):
        """Joint states of the rehearsed execution; None when played to the end, else the time
        at which the job was cut."""
        ex = report.executed
        names = list(report.plan.cfg.joint_names)
        dt = report.timestep_s
        stride = max(1, int(round(1.0 / (self.p["joint_state_rate_hz"] * dt))))
        factor = self.p["realtime_factor"]
        start = time.monotonic()
        for k in range(0, len(ex["t"]), stride):
            if job.cut.is_set():
                return float(ex["t"][k])
            if factor > 0:
                wait = start + ex["t"][k] / factor - time.monotonic()
                if wait > 0:
                    job.cut.wait(wait)
                    if job.cut.is_set():
                        return float(ex["t"][k])
            msg = JointState(name=names, position=ex["q"][k].tolist(), velocity=ex["qd"][k].tolist(),
                             effort=ex["tau"][k].tolist())
            msg.header.stamp = self.get_clock().now().to_msg()
            msg.header.frame_id = self.p["frame_id"]
            self.pub_joints.publish(msg)
        return None

    # -- reports -----------------------------------------------------------------------------------------
    def _refuse(self, job, reason: str, message: str):
        self._publish_report({"success": False, "refused": True, "reason": reason, "message": message}, job)

    def _error(self, job, exc: BaseException):
        self._refuse(job, "error", f"{type(exc).__name__}: {str(exc)[:2000]}")

    def _failed(self, job, exc: BaseException):
        """An input's handling failed unexpectedly: its report says why. Should even that fail
        (the context going away at shutdown, memory), the thread goes on regardless."""
        try:
            if job is None:
                self.get_logger().error(f"screening: {type(exc).__name__}: {str(exc)[:2000]}")
            else:
                self._error(job, exc)
        except Exception:
            pass

    def _report_unnumbered(self, source: str, fields: dict):
        from hot_core.execution.queueing import Job
        self._publish_report({"success": False, "refused": True, **fields}, Job(0, source, time.monotonic()))

    def _publish_report(self, report: dict, job):
        import json
        report = {"schema": REPORT_SCHEMA, "version": REPORT_VERSION, **report, "sequence": job.sequence,
                  "source": job.source}
        try:
            text = json.dumps(report, default=float)
        except (TypeError, ValueError):
            text = json.dumps({k: report[k] for k in ("schema", "version", "sequence", "source", "success", "refused",
                                                      "reason", "message") if k in report}, default=str)
        st = DiagnosticStatus(name="hot executor", hardware_id="rm75b_" + self.arm_kind)
        if report.get("refused"):
            st.level = DiagnosticStatus.ERROR
            st.message = f"refused ({report.get('reason')}): {report.get('message')}"
            line = f"{job.source} #{job.sequence} {st.message}"
        elif report.get("cut"):
            st.level = DiagnosticStatus.WARN
            st.message = f"cut ({report.get('reason')}): {report.get('message')}"
            line = f"{job.source} #{job.sequence} {st.message}"
        else:
            st.level = DiagnosticStatus.OK if report.get("success") else DiagnosticStatus.WARN
            st.message = ("executed within tolerance and limits" if report.get("success")
                          else "executed, but " + "; ".join(report.get("reasons") or []))
            line = (f"{job.source} #{job.sequence} {st.message}: tracking RMS "
                    f"{(report.get('tracking_rms_m') or 0.0) * 1e3:.3f} mm, {report.get('limit_violations')} limit "
                    f"violations, plan {(report.get('plan_seconds') or 0.0) * 1e3:.0f} ms, duration "
                    f"{report.get('duration_s') or 0.0:.2f} s")
        # units in the key names (m, s); time_stretch is a ratio (executed / designed duration)
        for key in ("success", "refused", "reason", "task", "tracking_rms_m", "tracking_max_m", "limit_violations",
                    "plan_seconds", "duration_s", "nominal_duration_s", "time_stretch", "sequence", "task_success",
                    "milestones", "milestones_total", "verified"):
            if key in report:
                st.values.append(KeyValue(key=key, value=str(report[key])))
        arr = DiagnosticArray(status=[st])
        arr.header.frame_id = self.p["frame_id"]
        with self._report_lock:
            if not self.context.ok():
                return
            arr.header.stamp = self.get_clock().now().to_msg()
            self.pub_report.publish(String(data=text))
            self.pub_status.publish(arr)
            if report.get("refused"):
                self.get_logger().error(line[:4000])
            elif report.get("cut"):
                self.get_logger().warning(line[:4000])
            else:
                self.get_logger().info(line[:4000])

    # -- shutdown: the backlog is reported ---------------------------------------------------------------
    def close(self, timeout_s: float = 30.0):
        """Stop: the running job is cut (the bridge tells the controller to hold), and every input
        still waiting (intake, pending trajectories, queue) is reported as dropped."""
        self.stopping.set()
        with self._intake_cv:
            self._intake_cv.notify_all()
        self.screener.join(timeout=timeout_s)
        with self._intake_cv:
            waiting = [job for job, _raw in self._intake]
            self._intake.clear()
        waiting += self.twins.pending() + self.jobs.close()
        running = self.running
        if running is not None:
            running.cut_with("shutdown", "the executor shut down")
        self.worker.join(timeout=timeout_s)   # an execution in hand ends at its next joint state
        waiting.sort(key=lambda j: j.sequence)
        for job in waiting:
            self._refuse(job, "shutdown", f"not executed: the executor shut down with it waiting "
                                          f"({time.monotonic() - job.received:.2f} s after it arrived)")
        if waiting:
            self.get_logger().info(f"shut down with {len(waiting)} input(s) not executed: "
                                   + ", ".join(f"{j.source} #{j.sequence}" for j in waiting))
        try:
            from rclpy.duration import Duration as RclDuration
            self.pub_report.wait_for_all_acked(RclDuration(seconds=2.0))
        except Exception:
            pass


def main(args=None):
    from rclpy.signals import SignalHandlerOptions
    from hot_core.stopping import stop_on_signals
    from hot_ros.spinning import spin_until_stopped
    # Our handlers only ask the work to stop; rclpy's would invalidate the context under a
    # publish of the work thread (a traceback on Ctrl-C).
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    stop = stop_on_signals()
    try:
        node = ExecutorNode()
    except (ParameterError, ValueError) as exc:
        import sys
        print(f"[hot_executor] ERROR: {exc}", file=sys.stderr, flush=True)
        rclpy.try_shutdown()
        return 2
    try:
        spin_until_stopped(node, stop)
        node.close()
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
