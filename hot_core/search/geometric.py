"""Geometric outcome oracles: milestones and success read off a terminal's actual boxes.

A terminal key names what the simulator would build: the rotation mode, every
head body as an axis-aligned box in the handle frame, and the leaf boxes of
each function group (the function markers sit on them). The oracles here read
only that geometry (`terminal_geometry`), never the DAG path or the order in
which the boxes were added, so two construction orders of one tool always get
the same outcome, and evidence about "a box here" is the only thing a searcher
can learn from.

What the geometry must show is the task's own: its rules module's
geometric_outcome(geometry, settings) -> (milestones, progress), with the
settings of its YAML's `oracle` section (hot_core.tasks.boxes has the box
tests; docs/tasks.md). Milestones are partial versions of the task's feature,
progress within the first unpassed stage is a continuous closeness to the next
one, and the rotation mode (oracle.mode) gates only the last stage.

Noise (config/oracles.yaml; per terminal, fixed by a hash of the oracle seed and the
terminal's stable id, so one terminal always returns one outcome): invalid evaluations,
infeasible ones, milestone drops and rises, and Gaussian progress noise. A success is never
hidden by noise, so the success count is exact (`census`: over every terminal of a swept
space; on a space too large to sweep, by a depth-first enumeration of the canonical DAG
pruned to the states that can still become a success, `dfs_census`, with the module's
geometric_viable(partial geometry, settings) as the test). Such a space has an estimated
terminal count (`terminal_count`, its YAML's search.terminal_estimate): the density and
random search's median carry its uncertainty, the success count does not.
"""
from __future__ import annotations

import hashlib
import inspect
import json
import time

import numpy as np

from hot_core.search.categories import Outcome
from hot_core.search.config import oracle_config
from hot_core.tasks import load_task
from hot_core.tasks.boxes import PartialGeometry, TerminalGeometry, clip01


def terminal_geometry(space, terminal) -> TerminalGeometry:
    """From the terminal's key: ("T", mode, head box ids, leaf box ids per group)."""
    g = space.grammar
    _, mode, heads, groups = terminal.key
    q = g.lib.quantum_m
    b = np.array([g.boxes[i] for i in heads], float).reshape(-1, 6) * q
    leaves = np.array([[h in set(grp) for h in heads] for grp in groups], bool).reshape(len(groups), len(heads))
    return TerminalGeometry(mode, b[:, :3], b[:, 3:], leaves)


def _task(space, task=None):
    return load_task(task if task is not None else (space.source or space.task))


def task_oracle(task):
    """(geometric_outcome, geometric_viable or None, oracle settings) of a loaded task; a
    ValueError saying what to add where the task declares no geometric oracle."""
    task = load_task(task)
    module = inspect.getmodule(task.rules)
    feature, viable = getattr(module, "geometric_outcome", None), getattr(module, "geometric_viable", None)
    settings = task.cfg.get("oracle")
    if feature is None or settings is None:
        raise ValueError(f"task {task.name!r} declares no geometric oracle: give {task.path.name} an `oracle:` "
                         f"section and its rules module ({module.__name__}) a function "
                         "geometric_outcome(geometry, settings) -> (milestones, progress) (docs/tasks.md)")
    return feature, viable, settings


# -- noise and the oracle ----------------------------------------------------------

def _units(seed: int, text: str, n: int = 4) -> list[float]:
    h = hashlib.sha256(f"{seed}:{text}".encode()).digest()
    return [int.from_bytes(h[8 * i: 8 * i + 8], "little") / 2.0 ** 64 for i in range(n)]



class GeometricOracle:
    """Outcome of a terminal from its geometry (see the module docstring)."""

    def __init__(self, space, seed: int, stages: int, task=None, config=None):
        self.space, self.seed, self.stages = space, int(seed), int(stages)
        t = _task(space, task)
        self.task = t.name
        self.feature, _, self.feature_cfg = task_oracle(t)
        self.noise = oracle_config(config)["noise"]
        if len(t.milestones) != self.stages:
            raise ValueError(f"{t.name}: the oracle has {len(t.milestones)} stages, the search {stages}")
        self.calls = 0
        self._census = None

    def census(self) -> dict:
        if self._census is None:
            self._census = census(self.space, self.task)
        return self._census

    @property
    def successes(self) -> int:
        return int(self.census()["successes"])

    @property
    def terminals(self) -> int:
        return int(self.census()["terminals"])

    def geometry_outcome(self, geom: TerminalGeometry):
        """(milestones, progress) without noise; milestones == stages is a success."""
        return self.feature(geom, self.feature_cfg)

    def __call__(self, terminal) -> Outcome:
        self.calls += 1
        ms, prog = self.geometry_outcome(terminal_geometry(self.space, terminal))
        if ms >= self.stages:
            return Outcome(self.stages, 1.0, True, True, True)
        nz = self.noise
        u_fail, u_ms, u_p1, u_p2 = _units(self.seed, self.space.stable_id(terminal))
        if u_fail < float(nz["invalid_rate"]):
            return Outcome(0, 0.0, False, False, True)
        if u_fail < float(nz["invalid_rate"]) + float(nz["infeasible_rate"]):
            return Outcome(0, 0.0, False, True, False)
        if u_ms < float(nz["milestone_drop_rate"]) and ms > 0:
            ms, prog = ms - 1, 0.999
        elif u_ms > 1.0 - float(nz["milestone_rise_rate"]) and ms < self.stages - 1:
            ms, prog = ms + 1, 0.0
        # Box-Muller from two hashed uniforms
        z = np.sqrt(-2.0 * np.log(max(u_p1, 1e-300))) * np.cos(2 * np.pi * u_p2)
        prog = clip01(prog + float(nz["progress_sigma"]) * z)
        return Outcome(int(ms), min(prog, 0.999), False, True, True)



# -- census: the exact success count -------------------------------------------------------

def terminal_count(space, task=None) -> dict:
    """The space's terminal count (all rotation modes), from one place: exact for a swept space,
    else the task YAML's search.terminal_estimate (only for the task's own grammar).
    {terminals, stderr, exact, source}."""
    from hot_core.space import space_fingerprint
    if space.sweepable:
        return {"terminals": int(space.terminal_count()), "stderr": 0, "exact": True,
                "source": "exact sweep (hot space)"}
    t = _task(space, task)
    est = (t.cfg.get("search") or {}).get("terminal_estimate")
    if est is None:
        raise ValueError(f"{t.name}: the space is too large to sweep and {t.path.name} has no "
                         "search.terminal_estimate (hot space --estimate measures one)")
    if space_fingerprint(space.grammar) != space_fingerprint(t.grammar()):
        raise ValueError(f"{t.name}: search.terminal_estimate holds the task grammar's count, not this space's")
    return {"terminals": int(est["terminals"]), "stderr": int(est.get("stderr", 0)), "exact": False,
            "source": str(est.get("source", f"{t.path.name} search.terminal_estimate"))}


def census(space, task=None) -> dict:
    """The exact success count of the noiseless feature over the space's terminals, cached per
    space and oracle settings (hot_core.space.cache_dir). A swept space: every terminal through
    the feature (with the share of terminals at each milestone count); a larger one: the pruned
    depth-first enumeration (dfs_census), which finds every success without visiting every
    terminal (no histogram). `terminals` comes from terminal_count (an estimate for a space
    that cannot be swept; the success count stays exact)."""
    from hot_core.space import cache_dir, space_fingerprint
    t = _task(space, task)
    task, (_, _, cfg) = t.name, task_oracle(t)
    tag = hashlib.sha256(json.dumps([space_fingerprint(space.grammar), task, cfg, t.digest], sort_keys=True).encode())
    path = cache_dir() / f"oracle-census-{tag.hexdigest()[:16]}.json"
    if path.is_file():
        out = json.loads(path.read_text())
    elif space.sweepable:
        out = _sweep_census(space, t)
    else:
        out = dfs_census(space, t, prune=True)
        out["per_mode_successes"] = {m: (out["successes"] if m == out["mode"] else 0) for m in space.grammar.tg.rotation_modes}
    if not path.is_file():
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(out))
    if "milestone_histogram" not in out or not space.sweepable:
        tc = terminal_count(space, t)
        out = dict(out, terminals=tc["terminals"], terminals_stderr=tc["stderr"], terminals_exact=tc["exact"],
                   terminals_source=tc["source"], density=out["successes"] / tc["terminals"])
    return out



def _sweep_census(space, task) -> dict:
    """Every terminal of a swept space through the noiseless feature: the exact success count
    and the share of terminals at each milestone count. The rotation mode only gates the last
    stage, so one mode's geometry is read once and scored for each mode."""
    from hot_core.space import decode_action
    c, g = space.count(), space.grammar
    feature, _, cfg = task_oracle(task)
    stages = len(task.milestones)
    mode_node = space.children(space.root)[0].child
    q = g.lib.quantum_m
    hist = {m: [0] * (stages + 1) for m in g.tg.rotation_modes}
    for i in range(c.per_mode["terminals"]):
        s = mode_node.state
        actions = [decode_action(code) for code in c.terminal_path(i)]
        for action in actions:
            s = g.apply(s, action)
        _, _, heads, groups = s
        b = np.array([g.boxes[h] for h in heads], float) * q
        leaves = np.array([[h in set(grp) for h in heads] for grp in groups], bool)
        real = None     # a success counts only where a real construction builds it (the space hands out no other)
        for m in hist:
            ms, _ = feature(TerminalGeometry(m, b[:, :3], b[:, 3:], leaves), cfg)
            if ms >= stages:
                if real is None:
                    real = _realizable(g, s, actions)
                if not real:
                    ms = stages - 1
            hist[m][ms] += 1
    total = [sum(h[k] for h in hist.values()) for k in range(stages + 1)]
    return {"task": task.name, "terminals": int(c.terminals), "successes": int(total[stages]),
            "density": total[stages] / c.terminals, "milestone_histogram": total,
            "per_mode_successes": {m: h[stages] for m, h in hist.items()}, "method": "sweep"}



# -- census of a space too large to sweep: a pruned depth-first enumeration -------------------
# A success of a task whose feature needs every head box the grammar allows in a role (a
# scoop's four walls, a hammer and a claw) has its boxes fixed by that role, so a construction state with a box that can play no role (or more
# boxes of a kind than the feature has places for) cannot become a success: bodies are never
# removed, a body's group never changes and a group's leaf count never falls. The census walks
# the canonical DAG (Grammar.transitions) depth-first from the task mode's node, enters only
# states that pass the task's geometric_viable test, scores every distinct terminal it reaches and counts
# the successes. Each test is a necessary condition of the feature's success, derived from it
# (tests/test_search_geometric.py checks that the pruned and the full enumeration find the same
# successes where both run).

def _realizable(g, terminal, actions=()) -> bool:
    try:
        g.realize(terminal, prefer=actions)
        return True
    except ValueError:
        return False


def _state_boxes(g, state) -> PartialGeometry:
    """A partial state's head bodies (metres, handle frame), groups, leaf flags and group roots."""
    bodies = state[2]
    q = g.lib.quantum_m
    b = np.array([g.boxes[r >> 4] for r in bodies], float).reshape(-1, 6) * q
    grp = np.array([((r >> 1) & 7) - 1 for r in bodies], int)
    leaf = np.array([r & 1 for r in bodies], bool)
    roots = []
    for entry in state[4]:
        box = np.asarray(g.boxes[entry[0]], float) * q
        roots.append((box[:3], box[3:]))
    return PartialGeometry(b[:, :3], b[:, 3:], grp, leaf, roots)




def dfs_census(space, task=None, prune: bool = True, progress=None,
               collect: list | None = None, start=None) -> dict:
    """Successes among the terminals of the task mode's DAG, by a depth-first walk over
    distinct canonical states; with `prune`, only states its geometric_viable test passes are
    entered (without it: every state, for spaces small enough). The rotation mode changes no
    geometry, so the walk runs in the task's mode (the only one where the last stage can
    succeed). Returns successes, the terminals scored, the states entered and pruned, and the
    milestone histogram of the terminals scored (all terminals of the mode only without prune).
    `collect`: a list that receives the TerminalGeometry of every success; `start`: a partial
    state whose sub-DAG alone is walked (tests)."""
    t = _task(space, task)
    feature, viable, cfg = task_oracle(t)
    task, g, stages = t.name, space.grammar, len(t.milestones)
    if prune and viable is None:
        raise ValueError(f"{task}: its rules module has no geometric_viable test; use prune=False on a small space")
    viable = viable if prune else None
    mode = cfg["mode"] if cfg["mode"] in g.tg.rotation_modes else g.tg.rotation_modes[0]
    q = g.lib.quantum_m
    t0 = time.perf_counter()
    seen, terms = set(), set()
    stack = [g.initial_state(mode) if start is None else start]
    hist = [0] * (stages + 1)
    pruned = 0
    final_memo: dict = {}

    def _final_ok(state) -> bool:
        """A state with every head the grammar allows has its final boxes, groups and leaves
        (only End remains): it can become a success only if those already are one."""
        if state[1] < g.max_links:
            return True
        got = final_memo.get(state[2])
        if got is None:
            p = _state_boxes(g, state)
            leaves = np.array([(p.group == k) & p.leaf for k in range(len(state[4]))], bool).reshape(len(state[4]), len(p.lo))
            got = final_memo[state[2]] = feature(TerminalGeometry(mode, p.lo, p.hi, leaves), cfg)[0] >= stages
        return got

    while stack:
        state = stack.pop()
        for _, child in g.transitions(state):
            if child[0] == "T":
                if child in terms:
                    continue
                terms.add(child)
                _, m, heads, groups = child
                b = np.array([g.boxes[i] for i in heads], float).reshape(-1, 6) * q
                leaves = np.array([[i in set(grp) for i in heads] for grp in groups], bool).reshape(len(groups), len(heads))
                geom = TerminalGeometry(m, b[:, :3], b[:, 3:], leaves)
                ms, _ = feature(geom, cfg)
                if ms >= stages and not _realizable(g, child):
                    ms = stages - 1
                hist[ms] += 1
                if collect is not None and ms >= stages:
                    collect.append(geom)
            elif child not in seen:
                seen.add(child)
                if viable is not None and not (viable(_state_boxes(g, child), cfg) and _final_ok(child)):
                    pruned += 1
                    continue
                stack.append(child)
                if progress and len(seen) % 100000 == 0:
                    progress(len(seen), len(terms), hist[stages])
    return {"task": task, "mode": mode, "method": "pruned-dfs" if prune else "full-dfs",
            "successes": hist[stages], "terminals_scored": len(terms), "states_entered": len(seen) - pruned,
            "states_pruned": pruned, "milestone_histogram_scored": hist,
            "seconds": round(time.perf_counter() - t0, 1)}
