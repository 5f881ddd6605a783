"""The schema of a task file: every key, its type, its unit and what it means, in one place.

`validate(raw, path)` refuses a malformed task file at load (hot_core.tasks.load_task),
naming the file and the dotted key; `markdown()` is the key table of docs/tasks.md
(tests/test_task_schema.py checks that the page carries exactly this table).

The physics sections (sim, scene, mount, drive, action, thresholds, loss, optimizer) are
required of a task with rules; a grammar-only task (a test fixture) has name, grammar and
milestones only.

Units are SI (metres, kilograms, seconds, radians) unless a key's name ends in _deg.
Lengths converted from the paper's reference implementation (model unit 1 cm) are
scaled by 0.01 where they are written.
"""
from __future__ import annotations

from dataclasses import dataclass, field

from hot_core.errors import ConfigError


@dataclass
class Key:
    """One key. kind: str, int, number, bool, numbers (a list of numbers; `length` if fixed),
    names (a list of strings), mapping (its `keys`, or any key with values of `values`),
    list (of mappings with `keys`), enum (one of `choices`), any."""
    kind: str
    doc: str
    required: bool = False
    unit: str = ""
    length: int | tuple | None = None
    choices: tuple = ()
    keys: dict = field(default_factory=dict)
    values: "Key | None" = None


def _geom_keys() -> dict:
    return {
        "name": Key("str", "the geom's name (contact sensors and credit rules refer to it)"),
        "type": Key("enum", "MuJoCo geom type", choices=("box", "sphere", "cylinder", "plane", "capsule")),
        "size": Key("numbers", "MuJoCo size (half-extents for a box, radius for a sphere)", required=True,
                    unit="m", length=(1, 3)),
        "pos": Key("numbers", "position in its body", unit="m", length=3),
        "quat": Key("numbers", "orientation in its body (w, x, y, z)", length=4),
        "rgba": Key("numbers", "colour", length=4),
        "contype": Key("int", "MuJoCo collision type bits"),
        "conaffinity": Key("int", "MuJoCo collision affinity bits (bit 2: the tool can touch it)"),
        "friction": Key("numbers", "sliding, torsional, rolling friction", length=3),
        "mass": Key("number", "mass (instead of density)", unit="kg"),
        "density": Key("number", "density", unit="kg/m^3"),
        "priority": Key("int", "contact priority: the higher geom's friction is used"),
        "condim": Key("int", "contact dimensionality"),
    }


_JOINT = {
    "name": Key("str", "the joint's name (tasks read its position by it; default: the body's name)"),
    "type": Key("enum", "joint type", choices=("hinge", "slide", "free")),
    "axis": Key("numbers", "axis in the body frame", length=3),
    "damping": Key("number", "viscous damping", unit="N s/m or N m s/rad"),
    "armature": Key("number", "reflected inertia added to the joint", unit="kg or kg m^2"),
    "frictionloss": Key("number", "dry (Coulomb) friction of the joint: a threshold at rest and a constant "
                                  "force against the motion while it moves (sim.dry_friction)", unit="N or N m"),
    "range": Key("numbers", "joint limits", unit="m or rad", length=2),
    "solref_limit": Key("numbers", "MuJoCo solref of the limit", length=2),
    "stiffness": Key("number", "spring stiffness", unit="N/m or N m/rad"),
    "springref": Key("number", "spring rest position", unit="m or rad"),
}

_BODY = {
    "name": Key("str", "the body's name", required=True),
    "pos": Key("numbers", "position in the world", unit="m", length=3),
    "quat": Key("numbers", "orientation (w, x, y, z)", length=4),
    "joint": Key("mapping", "the body's one joint (none: welded to the world)", keys=_JOINT),
    "geoms": Key("list", "its geoms", keys=_geom_keys()),
    "sites": Key("list", "its sites", keys={"name": Key("str", "site name", required=True),
                                            "pos": Key("numbers", "position in the body", unit="m", length=3)}),
}

_DRIVE_AXIS = {
    "armature": Key("number", "the held tool's reflected inertia along the drive", required=True, unit="kg or kg m^2"),
    "kp": Key("number", "position gain", required=True, unit="N/m or N m/rad"),
    "kv": Key("number", "velocity gain", required=True, unit="N s/m or N m s/rad"),
    "force_limit": Key("number", "most the drive pushes with (per axis)", unit="N or N m"),
}

_NUMBER_OR_NUMBERS = Key("any", "a number, or a list of numbers")

SCHEMA = Key("mapping", "a task file", keys={
    "name": Key("str", "the task's name: the file's stem (config/tasks/NAME.yaml)", required=True),
    "module": Key("str", "where the task's rules live: MODULE:CLASS, or FILE.py[:CLASS] beside this file; "
                         "default: NAME.py beside this file, else hot_core.tasks.NAME"),
    "grammar": Key("mapping", "the constructive grammar of its tools", required=True, keys={
        "assets": Key("names", "head primitives of config/assets.yaml the tool may use", required=True),
        "max_head_links": Key("int", "most head primitives a tool has", required=True),
        "functions": Key("names", "function group labels, in order: group k carries label k", required=True),
        "leaf_depth_delta": Key("int", "most the depths of one group's leaves may differ", required=True),
        "rotation_modes": Key("names", "rotation modes the search offers (roll, pitch, yaw)"),
        "one_piece": Key("bool", "End accepts only tools whose parts join by faces into one piece "
                                 "(default true; false gives the reference enumeration, seam joints included)"),
        "rollout": Key("mapping", "how BASS completes a partial tool to a terminal", keys={
            "policy": Key("enum", "rollout policy", choices=("uniform", "depth_biased", "factorized")),
            "addlink_prob": Key("numbers", "depth_biased: probability of AddLink at each cursor depth"),
            "reuse_penalty": Key("numbers", "depth_biased: weight of an AddLink on an already used face"),
        }),
    }),
    "sim": Key("mapping", "MuJoCo options", keys={
        "timestep": Key("number", "the optimization step", required=True, unit="s"),
        "certify_timesteps": Key("numbers", "steps a stage-1 success is re-simulated at from scratch; it counts "
                                            "only if it holds at every one", unit="s"),
        "integrator": Key("enum", "MuJoCo integrator", choices=("euler", "implicitfast", "implicit", "rk4")),
        "gravity": Key("numbers", "gravity", unit="m/s^2", length=3),
        "cone": Key("enum", "friction cone", choices=("pyramidal", "elliptic")),
        "impratio": Key("number", "MuJoCo impratio"),
        "noslip_iterations": Key("int", "MuJoCo noslip iterations: friction without creep"),
        "contact_solref": Key("numbers", "MuJoCo solref of every contact", required=True, length=2),
        "contact_solimp": Key("numbers", "MuJoCo solimp of every contact", required=True, length=5),
        "dry_friction": Key("bool", "joint friction as dry friction in motion too: its constraint's time constant "
                                    "at the stiffest MuJoCo allows (2 steps) at every step size (default true)"),
        "tool_friction": Key("numbers", "friction of the tool's geoms", required=True, length=3),
        "tool_priority": Key("int", "contact priority of the tool's geoms"),
        "max_speed": Key("number", "a joint faster than this: the run diverged", unit="m/s or rad/s"),
        "density": Key("number", "MuJoCo medium density", unit="kg/m^3"),
        "viscosity": Key("number", "MuJoCo medium viscosity", unit="Pa s"),
        "disable_refsafe": Key("bool", "let solref time constants go below 2 steps"),
    }),
    "water": Key("mapping", "a pool: buoyancy and drag below a surface (hot_core/sim/passive.py)", keys={
        "level_z": Key("number", "the surface's height", required=True, unit="m"),
        "density": Key("number", "water density", required=True, unit="kg/m^3"),
        "drag_coefficient": Key("number", "sphere drag coefficient", required=True),
        "rot_damping": Key("number", "rotational damping at full submersion", required=True, unit="N m s/rad"),
        "region": Key("any", "the pool's inside [[x, y, z], [x, y, z]], for drawing", required=True, unit="m"),
        "bodies": Key("names", "bodies the water acts on (spheres)", required=True),
    }),
    "scene": Key("mapping", "what the tool works on", keys={
        "ground_z": Key("number", "height of the ground plane", required=True, unit="m"),
        "ground_friction": Key("numbers", "the ground's friction", length=3),
        "static_geoms": Key("list", "geoms welded to the world", keys=_geom_keys()),
        "bodies": Key("list", "scene bodies, each with at most one joint", keys=_BODY),
    }),
    "contact_force_geoms": Key("names", "scene geoms whose net contact force with each tool part is sensed"),
    "mount": Key("mapping", "where the tool is held", keys={
        "root_pos": Key("numbers", "the drive's root in the world", required=True, unit="m", length=3),
        "root_quat": Key("numbers", "the drive's root frame (w, x, y, z)", length=4),
        "handle_quat": Key("numbers", "the handle in the root frame (w, x, y, z)", required=True, length=4),
        "gripper_housing": Key("any", "keep the arm's gripper out of the scene in stage 1: true or 'tool' (it "
                                      "collides on the tool), 'setpoint' (measured at the drive's set-point)"),
    }),
    "drive": Key("mapping", "the held tool's drive: three slides and one hinge, position servos",
                 keys={"slide": Key("mapping", "each slide", required=True, keys=_DRIVE_AXIS),
                       "hinge": Key("mapping", "the hinge", required=True, keys=_DRIVE_AXIS),
                       "force_cap": Key("number", "most the three slides push with together (a magnitude)",
                                        unit="N")}),
    "action": Key("mapping", "the action's parameterization", keys={
        "horizon_s": Key("number", "length of the motion", required=True, unit="s"),
        "knots": Key("int", "piecewise-linear set-points after the start", required=True),
        "bounds": Key("numbers", "most each set-point moves from the start (x, y, z, rotation)", required=True,
                      unit="m, m, m, rad", length=4),
        "envelope": Key("mapping", "the drive's motion envelope (hot_core/sim/envelope.py)", keys={
            "speed": Key("numbers", "speed limit per axis", unit="m/s, rad/s", length=4),
            "accel": Key("numbers", "acceleration limit per axis", unit="m/s^2, rad/s^2", length=4),
            "jerk": Key("numbers", "jerk limit per axis", unit="m/s^3, rad/s^3", length=4),
            "smoothing_s": Key("number", "set-point smoothing time constant", unit="s"),
        }),
    }),
    "arm": Key("mapping", "how the arm reproduces the drive (config/arm.yaml)", keys={
        "follow": Key("enum", "what the arm moves the wrist along",
                      choices=("tool_path", "clipped_setpoints", "drive_force", "filtered_setpoints", "setpoints")),
        "wrist_limits": Key("enum", "frame of the wrist's force limits", choices=("wrist", "task_frame")),
        "bench_trajectory": Key("str", "the synthetic motion (hot_core.arm.synthetic) `hot bench arm` plans with "
                                       "this task's reference tool"),
    }),
    "milestones": Key("list", "the task's milestones in order (their count is the search's stage count)",
                      required=True, keys={
                          "name": Key("str", "the milestone's name", required=True),
                          "end_knot": Key("int", "the knot its gate is checked at (required of a task with rules)"),
                          "credit": Key("str", "the function group whose contact must do this milestone's work "
                                               "(the rules' credit_bodies says what it moves)"),
                      }),
    "thresholds": Key("mapping", "the gates' numbers (the rules module lists the ones it needs)",
                      values=_NUMBER_OR_NUMBERS),
    "loss": Key("mapping", "the loss's weights and scales (the rules module lists the ones it needs)",
                values=_NUMBER_OR_NUMBERS),
    "optimizer": Key("mapping", "stage 1 (hot_core/optimize)", keys={
        "default": Key("enum", "stage-1 optimizer", choices=("cma", "trust_region")),
        "start": Key("enum", "where each stage starts", choices=("kinematic", "zero")),
        "ramp_from": Key("enum", "where a stage's first guess ramps from", choices=("setpoint", "tool")),
        "stage_budget_steps": Key("numbers", "simulation steps each stage may spend (counts, never time)",
                                  required=True),
        "gate_margin": Key("mapping", "threshold -> offset the optimizer's gates add", values=Key("number", "")),
        "gate_hold_s": Key("mapping", "milestone -> seconds its optimizer gate must already hold",
                           values=Key("number", "", unit="s")),
        "cma": Key("mapping", "CMA-ES settings", keys={
            "popsize": Key("int", "population"), "sigma": _NUMBER_OR_NUMBERS,
            "max_generations": Key("numbers", "generations per stage"),
            "patience": _NUMBER_OR_NUMBERS, "restarts": _NUMBER_OR_NUMBERS}),
        "trust_region": Key("mapping", "trust-region settings", keys={
            "radius": Key("number", "initial radius"), "radius_max": Key("number", "largest radius"),
            "radius_min": Key("number", "smallest radius"), "fd_step": Key("number", "finite-difference step"),
            "max_iterations": Key("numbers", "iterations per stage"), "accept_ratio": Key("number", "accept ratio"),
            "growth_ratio": Key("number", "growth ratio")}),
    }),
    "search": Key("mapping", "BASS settings of this task", keys={
        "bins_per_stage": Key("numbers", "progress bins per stage (default: learned from the calibration)"),
        "terminal_estimate": Key("mapping", "the design space's terminal count where it is too large to sweep",
                                 keys={"terminals": Key("int", "estimated terminals", required=True),
                                       "stderr": Key("int", "its standard error"),
                                       "source": Key("str", "the command that measured it")}),
    }),
    "shape": Key("mapping", "stage 2 settings of this task", keys={
        "ground_check": Key("bool", "stage 2 keeps the deformed tool off the ground at its start (default true)")}),
    "oracle": Key("mapping", "the geometric outcome oracle of `hot bench search --oracle geometric`: the rules "
                             "module's geometric_outcome(geometry, settings) reads these settings",
                  values=Key("any", "")),
    "render": Key("mapping", "hot render's camera", keys={
        "lookat": Key("numbers", "point looked at", unit="m", length=3),
        "distance": Key("number", "camera distance", unit="m"),
        "azimuth": Key("number", "azimuth", unit="deg"), "elevation": Key("number", "elevation", unit="deg")}),
    "reference_tool": Key("mapping", "the paper's tool for the task, in the Design structure format", keys={
        "rotation_mode": Key("enum", "rotation mode", required=True, choices=("roll", "pitch", "yaw")),
        "links": Key("any", "the links (hot_core/design.py)", required=True),
        "groups": Key("any", "the function groups", required=True)}),
})


def _type_ok(key: Key, v) -> str:
    """'' if v fits key's kind, else what it should have been."""
    num = lambda x: isinstance(x, (int, float)) and not isinstance(x, bool)
    k = key.kind
    if k == "str":
        return "" if isinstance(v, str) else "a string"
    if k == "int":
        return "" if isinstance(v, int) and not isinstance(v, bool) else "an integer"
    if k == "number":
        return "" if num(v) else "a number"
    if k == "bool":
        return "" if isinstance(v, bool) else "true or false"
    if k == "enum":
        return "" if v in key.choices else f"one of {', '.join(map(str, key.choices))}"
    if k == "names":
        return "" if isinstance(v, list) and all(isinstance(x, str) for x in v) else "a list of names"
    if k == "numbers":
        if not (isinstance(v, list) and all(num(x) for x in v)):
            return "a list of numbers"
        n = key.length
        if isinstance(n, int) and len(v) != n:
            return f"a list of {n} numbers"
        if isinstance(n, tuple) and not n[0] <= len(v) <= n[1]:
            return f"a list of {n[0]} to {n[1]} numbers"
        return ""
    if k in ("mapping",):
        return "" if isinstance(v, dict) else "a mapping"
    if k == "list":
        return "" if isinstance(v, list) and all(isinstance(x, dict) for x in v) else "a list of mappings"
    return ""


def _check(key: Key, v, where: str, path):
    why = _type_ok(key, v)
    if why:
        raise ConfigError(path, where, f"must be {why}, got {v!r}"[:300])
    if key.kind == "mapping":
        if key.keys:
            for name, sub in key.keys.items():
                if sub.required and name not in v:
                    raise ConfigError(path, f"{where}.{name}" if where else name, "missing")
            for name, val in v.items():
                sub = key.keys.get(name)
                at = f"{where}.{name}" if where else str(name)
                if sub is None:
                    raise ConfigError(path, at, f"unknown key (known: {', '.join(key.keys)})")
                _check(sub, val, at, path)
        elif key.values is not None:
            for name, val in v.items():
                _check(key.values, val, f"{where}.{name}", path)
    elif key.kind == "list" and key.keys:
        item = Key("mapping", key.doc, keys=key.keys)
        for i, val in enumerate(v):
            _check(item, val, f"{where}[{i}]", path)


def validate(raw, path) -> dict:
    """raw, once it holds the schema; ConfigError naming the file and the first bad key."""
    if not isinstance(raw, dict):
        raise ConfigError(path, "(file)", "must be a mapping")
    _check(SCHEMA, raw, "", path)
    return raw


def _rows(key: Key, prefix: str):
    for name, sub in key.keys.items():
        at = f"{prefix}.{name}" if prefix else name
        kind = {"numbers": "numbers" + (f" ({sub.length})" if isinstance(sub.length, int) else ""),
                "enum": " / ".join(map(str, sub.choices))}.get(sub.kind, sub.kind)
        yield at, kind, sub.unit, "yes" if sub.required else "", sub.doc
        if sub.keys:
            yield from _rows(sub, at + ("[]" if sub.kind == "list" else ""))


def markdown() -> str:
    """The key table of docs/tasks.md."""
    lines = ["| key | type | unit | required | meaning |", "|---|---|---|---|---|"]
    for at, kind, unit, req, doc in _rows(SCHEMA, ""):
        lines.append(f"| `{at}` | {kind} | {unit} | {req} | {doc} |")
    return "\n".join(lines) + "\n"
