"""The HOT designer node: a design run (hot_core.run) behind ROS 2 topics.

Publishes (all latched, TRANSIENT_LOCAL, so a late subscriber gets the latest)
  hot/progress        diagnostic_msgs/DiagnosticStatus: from the first second: phase "starting",
                      "space" (the one-off sweep of the design space), "workers", then one per
                      finished evaluation (phase "calibration" or "guided"), and a last one with
                      status finished | exhausted | stopped | failed. Key/values (JSON): task,
                      phase, status, evaluations, budget, eval_index, milestones (reached, of
                      milestones_total), milestones_reached (their names), progress (0..1: how
                      far it got within its first unmet milestone, the task's own measure),
                      success, valid, reason, best_milestones, best_progress, successes,
                      first_success_index, invalid, wall_s (that evaluation), elapsed_s (run)
  hot/design          std_msgs/String: the best Design so far as JSON; its "schema" and "version"
                      keys name the format (hot.design, version 1: hot_core/design.py)
  hot/design_markers  visualization_msgs/MarkerArray: its boxes and function markers
  hot/trajectory      trajectory_msgs/MultiDOFJointTrajectory: its timed SE(3) handle trajectory
  hot/path            nav_msgs/Path: the same poses, for RViz

With reference:=true (or design_file:=FILE) it publishes that one tool, with the
trajectory stage 1 finds for it (a certified success then verified by the arm in its task
scene, as a design run verifies one), instead of searching. Every parameter is checked at
start, before any run store is created: a wrong one (a type, a negative count, an unknown
task, an existing run in output_dir without resume:=true) is named in an ERROR line and a
failed status, and the node exits with status 2. All the work is in hot_core; this file
declares parameters and converts results to messages.
"""
import json
import math
import threading
import time
import numpy as np

import rclpy
from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
from geometry_msgs.msg import Point, PoseStamped, Transform, Twist
from nav_msgs.msg import Path as PathMsg
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String
from trajectory_msgs.msg import MultiDOFJointTrajectory, MultiDOFJointTrajectoryPoint
from visualization_msgs.msg import Marker, MarkerArray

from hot_ros.parameters import ParameterError, declare

# Every parameter of the node: (default, kind, meaning); empty / -1 / 0: config/run.yaml.
PARAMETERS = {
    "task": ("torque_bolt", str, "task to design a tool for (config/tasks/TASK.yaml)"),
    "budget": (0, int, "evaluations in all, calibration included; 0: config/run.yaml"),
    "workers": (0, int, "parallel evaluations; 0: one per core"),
    "backend": ("local", str, "serial, local or ray"),
    "seed": (0, int, "seed of the search and of every evaluation (0 or positive)"),
    "output_dir": ("", str, "run directory; empty: runs/TASK-sSEED"),
    "calibration": (-1, int, "uniform random evaluations before guided search; -1: config/run.yaml"),
    "resume": (False, bool, "continue the run stored in output_dir"),
    "refine": (True, bool, "stage 2 after the search: the best verified success refined in shape and action, "
                           "certified, executed by the arm and published (config/run.yaml stage2)"),
    "reference": (False, bool, "publish the task's reference tool instead of searching"),
    "design_file": ("", str, "publish this Design JSON instead of searching"),
    "evaluator": ("", str, "test hook: MODULE:FUNCTION replacing hot_core.evaluate:evaluate"),
    "evaluator_options": ("{}", str, "JSON object of keyword arguments for the evaluator (quote it on the command "
                                     "line: -p evaluator_options:=\'{\"sleep_s\": 0.1}\')"),
    "grammar": ("{}", str, "JSON object of task-grammar overrides, e.g. {\"max_head_links\": 2}"),
    "timeout_s": (0.0, float, "wall seconds per evaluation before its worker is killed; 0: config/run.yaml"),
    "frame_id": ("world", str, "frame of the task world, for message headers"),
    "progress_history": (10, int, "statuses hot/progress keeps for a late subscriber (TRANSIENT_LOCAL depth): "
                                  "how the run started, not only where it is"),
}


def _json_object(name: str, text: str) -> dict:
    try:
        value = json.loads(text or "{}")
    except (ValueError, RecursionError) as exc:
        raise ParameterError(name, f"must be a JSON object, got {text!r} ({exc})") from None
    if not isinstance(value, dict):
        raise ParameterError(name, f"must be a JSON object, got {text!r}")
    return value


def check_parameters(p: dict) -> dict:
    """The designer's parameters checked before anything is created: ParameterError names the
    first that is wrong. Returns what the work needs: output_dir resolved, the JSON ones parsed."""
    import re
    from pathlib import Path

    from hot_core.run.backends import BACKENDS
    from hot_core.tasks import load_task
    from hot_core.run.store import store_path
    out = dict(p)
    if not re.fullmatch(r"[A-Za-z0-9_]+", p["task"]):
        raise ParameterError("task", f"must be a task name (letters, digits, _), got {p['task']!r}")
    try:
        load_task(p["task"])
    except ValueError as exc:
        raise ParameterError("task", str(exc)) from None
    for name, low in (("budget", 0), ("workers", 0), ("seed", 0), ("calibration", -1), ("progress_history", 1)):
        if p[name] < low:
            raise ParameterError(name, f"must be at least {low}, got {p[name]}"
                                 + (" (-1: config/run.yaml)" if name == "calibration" else ""))
    if not (math.isfinite(p["timeout_s"]) and p["timeout_s"] >= 0):
        raise ParameterError("timeout_s", f"must be 0 (config/run.yaml) or positive seconds, got {p['timeout_s']}")
    if p["backend"] not in BACKENDS:
        raise ParameterError("backend", f"must be one of {', '.join(BACKENDS)}, got {p['backend']!r}")
    out["evaluator_options"] = _json_object("evaluator_options", p["evaluator_options"])
    out["grammar"] = _json_object("grammar", p["grammar"])
    if p["evaluator"]:
        from hot_core.run.worker import load_evaluator
        try:
            load_evaluator(p["evaluator"])
        except ValueError as exc:
            raise ParameterError("evaluator", str(exc)) from None
    if p["design_file"]:
        if not Path(p["design_file"]).is_file():
            raise ParameterError("design_file", f"no such file: {p['design_file']}")
        return out
    if p["reference"]:
        return out
    out["output_dir"] = p["output_dir"] or f"runs/{p['task']}-s{p['seed']}"
    held = store_path(out["output_dir"]).exists()
    if p["resume"] and not held:
        from hot_core.run.store import find_run_dir
        try:
            held = store_path(find_run_dir(out["output_dir"])).exists()
        except ValueError as exc:
            raise ParameterError("output_dir", str(exc)) from None
        if not held:
            raise ParameterError("output_dir", f"{out['output_dir']} holds no design run to resume (resume:=true)")
    if not p["resume"] and held:
        raise ParameterError("resume", f"output_dir {out['output_dir']} already holds a design run: set "
                                       "resume:=true to continue it, or give another output_dir")
    return out


LATCHED = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL, reliability=ReliabilityPolicy.RELIABLE)


def _stamp_from(t: float):
    from builtin_interfaces.msg import Duration
    sec = int(math.floor(t))
    return Duration(sec=sec, nanosec=int(round((t - sec) * 1e9)) % 1_000_000_000)


STATUS_KEYS = ("task", "phase", "status", "evaluations", "budget", "eval_index", "milestones", "milestones_total",
               "milestones_reached", "progress", "success", "valid", "reason", "best_milestones", "best_progress",
               "successes", "first_success_index", "invalid", "wall_s", "elapsed_s", "terminals",
               "terminals_so_far", "layer", "layer_states_done", "layer_states")


def _names(names, n):
    return f" ({', '.join(names[:n])})" if names and n else ""


def progress_msg(ev: dict) -> DiagnosticStatus:
    """A DesignRun event (a finished evaluation, a status, the end) as a readable DiagnosticStatus."""
    st = DiagnosticStatus(name="hot designer", hardware_id=str(ev.get("task", "")))
    st.level = DiagnosticStatus.OK if ev.get("valid", True) else DiagnosticStatus.WARN
    if ev.get("status") == "failed":
        st.level = DiagnosticStatus.ERROR
    names = ev.get("milestone_names") or []
    if "eval_index" in ev or ev.get("status") in ("finished", "exhausted", "stopped", "interrupted"):
        total = ev.get("milestones_total") or ev.get("stages") or 0
        head = (f"evaluation {ev.get('eval_index')}/{ev.get('budget')} ({ev.get('phase')}): "
                f"{ev.get('milestones')}/{total} milestones{_names(names, ev.get('milestones') or 0)}"
                + (", success" if ev.get("success") else "") + "; " if "eval_index" in ev
                else f"{ev.get('status')} after {ev.get('evaluations')} evaluation"
                     f"{'' if ev.get('evaluations') == 1 else 's'}: ")
        best = (f"best {ev.get('best_milestones')}/{total}{_names(names, ev.get('best_milestones') or 0)}; "
                if total else "")
        st.message = head + best + f"{ev.get('successes')} successes, {ev.get('invalid')} invalid"
        if ev.get("first_success_index") is not None:
            st.message += f"; first success at evaluation {ev['first_success_index']}"
        if names:
            ev = dict(ev, milestones_reached=names[:ev.get("milestones") or 0])
    else:
        st.message = str(ev.get("message", ""))
    for key in STATUS_KEYS:
        if key in ev and ev[key] is not None or key in ("first_success_index",) and key in ev:
            st.values.append(KeyValue(key=key, value=json.dumps(ev[key]) if not isinstance(ev[key], str) else ev[key]))
    return st


def _world_pose(traj):
    """First handle pose of a trajectory (position, rotation matrix), or the identity."""
    from hot_core.rotations import quat_to_mat
    if not traj or not traj.get("t"):
        return np.zeros(3), np.eye(3), None
    return np.asarray(traj["position"][0], float), quat_to_mat(np.asarray(traj["quaternion"][0], float)), traj["quaternion"][0]


def markers_msg(design, frame_id: str, stamp) -> MarkerArray:
    """The tool at the trajectory's first pose: the handle and each head as a box, or a head
    stage 2 deformed as its convex hull (a triangle list), and a sphere per function marker."""
    from hot_core.cage import markers, solids
    tool = design.tool()
    geometry = design.geometry()
    p0, R0, q0 = _world_pose(design.trajectory)
    frame = frame_id if q0 is not None else "hot_tool"
    q = q0 if q0 is not None else [1.0, 0.0, 0.0, 0.0]
    arr = MarkerArray()
    arr.markers.append(Marker(action=Marker.DELETEALL, ns="hot_design"))
    parts = [(0, geometry.bodies[0].center, geometry.bodies[0].half_extents, None)]
    parts += [(p.body, p.center, p.half, None if p.is_box else p.vertices[p.faces.ravel()]) for p in solids(tool)]
    for i, center, half, triangles in parts:
        b = geometry.bodies[i]
        m = Marker(ns="hot_design", id=i, action=Marker.ADD,
                   type=Marker.CUBE if triangles is None else Marker.TRIANGLE_LIST)
        m.header.frame_id, m.header.stamp = frame, stamp
        m.pose.orientation.w, m.pose.orientation.x, m.pose.orientation.y, m.pose.orientation.z = (float(v) for v in q)
        if triangles is None:
            c = p0 + R0 @ np.asarray(center, float)
            m.pose.position.x, m.pose.position.y, m.pose.position.z = (float(v) for v in c)
            m.scale.x, m.scale.y, m.scale.z = (float(2 * h) for h in half)
        else:                          # vertices in the handle frame, the pose at the handle
            m.pose.position.x, m.pose.position.y, m.pose.position.z = (float(v) for v in p0)
            m.scale.x = m.scale.y = m.scale.z = 1.0
            m.points = [Point(x=float(v[0]), y=float(v[1]), z=float(v[2])) for v in triangles]
        grey = 0.55 if i == 0 else 0.85
        m.color.r, m.color.g, m.color.b, m.color.a = grey, grey, 0.9 if b.group is not None else grey, 1.0
        arr.markers.append(m)
    marks = markers(tool)
    for j, g in enumerate(geometry.groups):
        m = Marker(ns="hot_design_function", id=j, type=Marker.SPHERE, action=Marker.ADD)
        m.header.frame_id, m.header.stamp = frame, stamp
        c = p0 + R0 @ marks[g.label]
        m.pose.position.x, m.pose.position.y, m.pose.position.z = (float(v) for v in c)
        m.pose.orientation.w = 1.0
        m.scale.x = m.scale.y = m.scale.z = 0.004
        m.color.r, m.color.a = 1.0, 1.0
        arr.markers.append(m)
    return arr


def trajectory_msgs(traj: dict, frame_id: str, stamp):
    """Design['trajectory'] -> (MultiDOFJointTrajectory of the handle, nav_msgs/Path)."""
    mdof = MultiDOFJointTrajectory(joint_names=["handle"])
    mdof.header.frame_id, mdof.header.stamp = frame_id, stamp
    path = PathMsg()
    path.header.frame_id, path.header.stamp = frame_id, stamp
    for t, p, q in zip(traj["t"], traj["position"], traj["quaternion"]):
        tf = Transform()
        tf.translation.x, tf.translation.y, tf.translation.z = (float(v) for v in p)
        tf.rotation.w, tf.rotation.x, tf.rotation.y, tf.rotation.z = (float(v) for v in q)
        mdof.points.append(MultiDOFJointTrajectoryPoint(transforms=[tf], velocities=[Twist()], accelerations=[Twist()],
                                                        time_from_start=_stamp_from(float(t))))
        ps = PoseStamped()
        ps.header.frame_id, ps.header.stamp = frame_id, stamp
        ps.pose.position.x, ps.pose.position.y, ps.pose.position.z = tf.translation.x, tf.translation.y, tf.translation.z
        ps.pose.orientation = tf.rotation
        path.poses.append(ps)
    return mdof, path


class DesignerNode(Node):
    """A node whose parameters are refused has `error` set and no work started: main reports
    it (a failed status, an ERROR line naming the parameter) and exits nonzero."""

    def __init__(self):
        super().__init__("hot_designer")
        self.error = None
        self.p = {}
        try:
            self.p = check_parameters(declare(self, PARAMETERS))
        except ParameterError as exc:
            self.error = exc
        history = self.p.get("progress_history", PARAMETERS["progress_history"][0])
        self.pub_progress = self.create_publisher(DiagnosticStatus, "hot/progress", QoSProfile(
            depth=history, durability=DurabilityPolicy.TRANSIENT_LOCAL, reliability=ReliabilityPolicy.RELIABLE))
        self.pub_design = self.create_publisher(String, "hot/design", LATCHED)
        self.pub_markers = self.create_publisher(MarkerArray, "hot/design_markers", LATCHED)
        self.pub_traj = self.create_publisher(MultiDOFJointTrajectory, "hot/trajectory", LATCHED)
        self.pub_path = self.create_publisher(PathMsg, "hot/path", LATCHED)
        self.run = None
        self.summary = None
        self.closing = threading.Event()
        self.done = threading.Event()        # the work ended (finished, stopped or failed)
        self.worker = threading.Thread(target=self._work, daemon=True)
        if self.error is None:
            self.worker.start()

    def param(self, name):
        return self.p[name]

    def refuse(self):
        """Publish the refusal of the parameters as the run's failed status."""
        self.get_logger().error(f"not started: {self.error}")
        self.publish(self.pub_progress, progress_msg({
            "task": self.p.get("task", ""), "status": "failed", "phase": "failed",
            "message": f"failed: not started: {self.error}"}))

    def publish(self, pub, msg):
        """Publish unless the node is past shutdown (a late callback of the work thread)."""
        try:
            if self.context.ok():
                pub.publish(msg)
        except Exception:  # the context went away between the check and the call
            pass

    def close(self, timeout_s: float = 30.0) -> bool:
        """Stop a running design run (finished evaluations kept, running ones stopped); True if the work ended."""
        self.closing.set()
        if self.run is not None:
            self.run.stop()
        self.worker.join(timeout=timeout_s)
        return not self.worker.is_alive()

    # -- the work (a thread, so the node keeps spinning and serving its latched topics) --
    def _work(self):
        try:
            if self.param("reference") or self.param("design_file"):
                self._publish_one()
            else:
                self._design()
        except Exception as exc:  # a bad parameter must end in a clear status, not a silent thread
            self.get_logger().error(f"{type(exc).__name__}: {exc}")
            self.publish(self.pub_progress, progress_msg({"task": self.param("task"), "status": "failed", "phase": "failed",
                                                          "message": f"failed: {type(exc).__name__}: {exc}"}))
        finally:
            self.done.set()

    def _design(self):
        from hot_core.run import DesignRun
        task, seed = self.param("task"), int(self.param("seed"))
        out = self.param("output_dir")
        common = dict(budget=int(self.param("budget")) or None, workers=int(self.param("workers")),
                      backend=self.param("backend"), timeout_s=float(self.param("timeout_s")) or None,
                      progress=False, on_evaluation=self._on_evaluation, on_status=self._on_status,
                      on_refined=self._on_refined)
        if self.param("resume"):
            self.run = DesignRun.resume(out, **common)
        else:
            cal = int(self.param("calibration"))
            self.run = DesignRun.create(task, out, seed=seed, calibration=None if cal < 0 else cal,
                                        evaluator=self.param("evaluator") or None,
                                        evaluator_options=self.param("evaluator_options"),
                                        grammar=self.param("grammar"), refine=bool(self.param("refine")), **common)
        self.get_logger().info(f"design run for {task} in {out}: budget {self.run.budget}, "
                               f"{self.run.workers} {self.run.backend_name} worker(s)")
        if self.closing.is_set():
            return
        s = self.summary = self.run.run()
        # stopped during the space sweep, the run has no searcher and no state yet
        state = self.run.state() if hasattr(self.run, "searcher") else dict(s, best_milestones=0)
        final = dict(state, status=s["status"], phase=s["status"], milestones=s["best_milestones"],
                     milestones_total=s["stages"], valid=True)
        self.publish(self.pub_progress, progress_msg(final))
        self.get_logger().info(f"{s['status']}: {s['evaluations']} evaluations, {s['successes']} successes, "
                               f"first success {s['first_success_index']}, {s['invalid']} invalid, "
                               f"{s['wall_seconds']:.1f} s; best design {s['best_design']}")

    def _on_status(self, status: dict):
        self.publish(self.pub_progress, progress_msg(status))
        if status["phase"] != "space" or "terminals" in status:
            self.get_logger().info(status["message"])

    def _on_evaluation(self, event, design):
        self.publish(self.pub_progress, progress_msg(event))
        if design is not None:
            from hot_core.design import Design
            self._publish_design(Design.from_dict(design))
            self.get_logger().info(f"evaluation {event['eval_index']}: new best, {event['milestones']}/"
                                   f"{event['milestones_total']} milestones"
                                   + (" (success)" if event["success"] else ""))

    def _on_refined(self, design):
        from hot_core.design import Design
        self._publish_design(Design.from_dict(design))
        rep = design["evaluation"]["stage2"]
        self.get_logger().info(f"stage 2: published the refined tool: loss {rep['loss_before']:.4g} -> "
                               f"{rep['loss_after']:.4g}, DR {rep['dr_percent']:.2f} %, certified, kept by the arm")

    def _publish_one(self):
        from hot_core.design import Design
        from hot_core.tasks import load_task
        from hot_core.evaluate import evaluate
        task = self.param("task")
        design = Design.from_json(self.param("design_file")) if self.param("design_file") else load_task(task).reference_design()
        from hot_core.validate import check_tool
        _, refused = check_tool(load_task(design.task), design)
        if refused:  # an illegal tool is published as nothing but its reason
            self.get_logger().error(f"refused the {design.task} design: {refused}")
            st = progress_msg({"task": design.task, "phase": "design_file", "evaluations": 0, "success": False,
                               "valid": False, "reason": refused, "status": "refused"})
            st.level, st.message = DiagnosticStatus.ERROR, f"refused: {refused}"
            self.pub_progress.publish(st)
            return
        ev = None
        if design.trajectory is None:
            self.get_logger().info(f"stage 1 for the {'reference' if self.param('reference') else 'given'} "
                                   f"{design.task} tool (finds its trajectory)")
            ev = evaluate(design.task, design, seed=int(self.param("seed")))
            design.action, design.trajectory = ev.action, ev.trajectory
            design.evaluation = {k: v for k, v in ev.to_dict().items() if k not in ("action", "trajectory", "details")}
            if ev.success and ev.certified:
                # as a design run does: a certified success counts once the arm executed it in its
                # task scene (hot_core.design.verification, what the executor acts on)
                from hot_core.execution import arm_verification
                verdict = arm_verification(design.task, design.to_dict())
                design.evaluation["arm"] = verdict
                if not verdict["success"]:
                    design.evaluation["success"] = False
                    design.evaluation["reason"] = "stage-1 success lost under the arm: " + verdict["reason"]
                self.get_logger().info(f"arm verification in the task scene: "
                                       f"{'verified' if verdict['success'] else 'lost: ' + verdict['reason']} "
                                       f"({verdict['wall_s']:.1f} s)")
        e = design.evaluation or {}
        total = e.get("milestones_total") or 0
        from hot_core.run.design_run import milestone_names
        status = {"task": design.task, "phase": "reference" if self.param("reference") else "design_file",
                  "milestone_names": milestone_names(design.task),
                  "evaluations": 1 if ev else 0, "budget": 1, "milestones": e.get("milestones"),
                  "milestones_total": total, "success": e.get("success"), "valid": e.get("valid", True),
                  "best_milestones": e.get("milestones"), "successes": int(bool(e.get("success"))), "invalid": 0,
                  "status": "finished"}
        self._publish_design(design)
        self.publish(self.pub_progress, progress_msg(status))
        self.get_logger().info(f"published the {design.task} tool: {e.get('milestones')}/{total} milestones, "
                               f"success {e.get('success')}")

    def _publish_design(self, design):
        stamp = self.get_clock().now().to_msg()
        frame = self.param("frame_id")
        self.publish(self.pub_design, String(data=design.to_json(indent=None)))
        self.publish(self.pub_markers, markers_msg(design, frame, stamp))
        if design.trajectory and design.trajectory.get("t"):
            mdof, path = trajectory_msgs(design.trajectory, frame, stamp)
            self.publish(self.pub_traj, mdof)
            self.publish(self.pub_path, path)


def _after(seconds: float) -> threading.Event:
    done = threading.Event()
    timer = threading.Timer(seconds, done.set)
    timer.daemon = True
    timer.start()
    return done


def main(args=None):
    from rclpy.signals import SignalHandlerOptions
    from hot_core.stopping import stop_on_signals
    from rclpy.duration import Duration as RclDuration

    from hot_ros.spinning import spin_until_stopped
    # rclpy's own handlers would shut the context down under the work thread's feet
    # (tracebacks from a publish on an invalid context): ours only ask the work to stop.
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    stop = stop_on_signals()
    node = DesignerNode()
    if node.error is not None:
        # refused before anything was created: say why (latched, for a subscriber already
        # listening) and exit nonzero
        node.refuse()
        end = time.monotonic() + 2.0
        while time.monotonic() < end and not stop.is_set() and node.pub_progress.get_subscription_count() == 0:
            spin_until_stopped(node, stop, done=_after(0.1))
        if node.pub_progress.get_subscription_count():
            node.pub_progress.wait_for_all_acked(RclDuration(seconds=1.0))
        node.destroy_node()
        rclpy.try_shutdown()
        return 2
    try:
        ex = spin_until_stopped(node, stop)
        if not node.done.is_set():
            node.get_logger().info("stopping: keeping the finished evaluations, stopping the running ones "
                                   "(a resume runs them again), closing the run store")
        ended = node.close()
        ex.spin_once(timeout_sec=0.2)   # let the last (latched) status go out
        if not ended:
            node.get_logger().warning("the work did not stop within 30 s; exiting anyway")
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
