"""The searchers: BASS (N = 1, 2), Thompson sampling, UCT with max-backup, and
uniform random, all behind one propose/observe interface with a shared
calibration phase and an optional SQLite store."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hot_core.search.categories import Calibration, Outcome, calibrate
from hot_core.search.config import bins_for, rollout_config, search_config, stages_for
from hot_core.search.dag import Dag, RolloutPolicy
from hot_core.search.posterior import PosteriorTable
from hot_core.search.store import SearchStore, key_digest


@dataclass(frozen=True)
class Proposal:
    """One terminal to evaluate. `id` is what observe() takes back."""
    id: int
    terminal: object
    phase: str  # "calibration" | "guided"


@dataclass
class _Record:
    proposal: Proposal
    update_ids: list  # node ids (keys for UCT) that receive the outcome; the root path for calibration


class Searcher:
    """Base class: calibration, bookkeeping, store and replay. See hot_core.search."""

    method = "base"

    def __init__(self, space, calibration_budget: int, seed: int, store=None, *, task=None,
                 stages=None, rollout=None, config=None, kappa=None, smoothing=None, bins_per_stage=None):
        if int(calibration_budget) != calibration_budget or calibration_budget < 0:
            raise ValueError(f"calibration_budget must be a non-negative integer, got {calibration_budget!r}")
        if int(seed) != seed:
            raise ValueError(f"seed must be an integer, got {seed!r}")
        cfg = search_config(config)
        self.cfg = cfg
        self.space = space
        # the loaded task (hot_core.tasks.Task): given, or the one the space's grammar came from
        source = task if task is not None and not isinstance(task, str) else getattr(space, "source", None)
        if isinstance(task, str) and (source is None or source.name != task):
            from hot_core.tasks import load_task
            source = load_task(task)
        self.task = source.name if source is not None else getattr(space, "task", None)
        self.stages = int(stages if stages is not None else stages_for(source, cfg))
        if self.stages < 1:
            raise ValueError("stages must be at least 1")
        self.calibration_budget = int(calibration_budget)
        self.seed = int(seed)
        prior = cfg["prior"]
        self.kappa = float(kappa if kappa is not None else prior["kappa"])
        self.smoothing = float(smoothing if smoothing is not None else prior["smoothing"])
        # None: the task's bins (config/search.yaml bins_per_stage); "auto": learned on every stage
        self.bins_per_stage = (None if bins_per_stage == "auto" else
                               bins_per_stage if bins_per_stage is not None else bins_for(source))
        if isinstance(rollout, RolloutPolicy):
            self.policy = rollout
        else:
            ro = rollout if isinstance(rollout, dict) else rollout_config(source)
            if isinstance(rollout, str):
                ro = dict(ro, policy=rollout)
            self.policy = RolloutPolicy.from_config(ro, cfg["rollout"]["default_policy"])
        self.sample_tries = int(cfg["calibration_sample_tries"])
        self.rng = np.random.default_rng(self.seed)
        self.dag = Dag(space)
        self.calibration: Calibration | None = None
        self._records: dict[int, _Record] = {}
        self.pending: dict[int, Proposal] = {}
        self._next_id = 0
        self._cal_proposed = 0
        self._cal_outcomes: list[tuple[int, Outcome]] = []
        self.evaluations = 0
        self.successes = 0
        self.first_success_index: int | None = None
        self.exhausted = False
        self.store = None
        if store is not None:
            self._open_store(store)

    # -- public ---------------------------------------------------------------
    def settings(self) -> dict:
        return {"method": self.method, "seed": self.seed, "calibration_budget": self.calibration_budget,
                "task": self.task, "stages": self.stages, "kappa": self.kappa, "smoothing": self.smoothing,
                "bins_per_stage": self.bins_per_stage, "rollout": self.policy.policy,
                "space_terminals": self.space.terminal_count()}  # None where the space is too large to sweep

    def propose(self, k: int = 1) -> list[Proposal]:
        """Up to k proposals; fewer only while the last calibration outcomes are
        outstanding or when the space is exhausted."""
        if int(k) != k or k < 1:
            raise ValueError(f"propose(k) needs a positive integer k, got {k!r}")
        props = self._propose(int(k))
        if self.store is not None:
            self.store.log_propose(int(k), props, [self._digest(p.terminal) for p in props])
        return props

    def observe(self, proposal_id: int, outcome: Outcome):
        """Record the outcome of a proposal (each proposal exactly once)."""
        if not isinstance(outcome, Outcome):
            raise TypeError("observe() takes an Outcome")
        if proposal_id not in self.pending:
            state = "already observed" if proposal_id in self._records else "unknown"
            raise ValueError(f"proposal {proposal_id} is {state}")
        outcome.check(self.stages)
        cat = self._observe(proposal_id, outcome)
        if self.store is not None:
            self.store.log_observe(proposal_id, outcome, cat, self.evaluations)

    def _digest(self, node) -> str:
        # the space's stable id survives a new process even where its keys hold interned ids
        f = getattr(self.space, "stable_id", None)
        return f(node) if f else key_digest(node.key)

    @property
    def phase(self) -> str:
        return "calibration" if self.calibration is None else "guided"

    # -- internals ------------------------------------------------------------
    def _propose(self, k: int) -> list[Proposal]:
        out = []
        for _ in range(k):
            if self._cal_proposed < self._calibration_target():
                t = self.dag.sample_unseen(self.rng, self.sample_tries)
                if t is None:
                    self.exhausted = True
                    break
                self._cal_proposed += 1
                # the representative path is read now, while the terminal is fresh from the
                # sampler, so nodes other code discovers later cannot change where it replays
                rec = _Record(Proposal(self._next_id, t, "calibration"), list(self.space.path_to(t)))
            else:
                if self.calibration is None:
                    if len(self._cal_outcomes) < self._calibration_target():
                        break  # guided proposals need the prior from every calibration outcome
                    self._finalize_calibration()
                got = self._propose_guided()
                if got is None:
                    self.exhausted = True
                    break
                t, ids = got
                rec = _Record(Proposal(self._next_id, t, "guided"), ids)
            self._next_id += 1
            self._records[rec.proposal.id] = rec
            self.pending[rec.proposal.id] = rec.proposal
            out.append(rec.proposal)
        return out

    def _observe(self, pid: int, outcome: Outcome):
        rec = self._records[pid]
        del self.pending[pid]
        self.evaluations += 1
        if outcome.valid and outcome.success:
            self.successes += 1
            if self.first_success_index is None:
                self.first_success_index = self.evaluations
        if rec.proposal.phase == "calibration":
            self._cal_outcomes.append((pid, outcome))
            self._calibration_observed(outcome)
            if len(self._cal_outcomes) == self._calibration_target():
                self._finalize_calibration()
            return None
        cat = self.calibration.category(outcome)
        self._record_outcome(rec, cat)
        return cat

    def _finalize_calibration(self):
        pr = self.cfg["prior"]
        self.calibration = calibrate([o for _, o in self._cal_outcomes], self.stages, self.kappa,
                                     self.smoothing, int(pr["max_bins"]), self.bins_per_stage,
                                     pr["threshold_samples"])
        self._start_guided()
        for pid, o in self._cal_outcomes:
            rec = self._records[pid]
            t, path = rec.proposal.terminal, rec.update_ids
            self.dag.reserve(t, path[:-1])
            cat = self.calibration.category(o)
            self._replay_calibration(path, cat)

    # hooks for subclasses
    def _calibration_target(self) -> int:
        """How many calibration draws this run makes (the budget, unless a subclass stops early)."""
        return self.calibration_budget

    def _calibration_observed(self, outcome):
        pass

    def _start_guided(self):
        pass

    def _replay_calibration(self, path, cat):
        pass

    def _propose_guided(self):
        raise NotImplementedError

    def _record_outcome(self, rec: _Record, cat):
        pass

    # -- store ------------------------------------------------------------------
    def _open_store(self, store):
        if not isinstance(store, SearchStore):
            store = SearchStore(store, float(self.cfg["store"]["busy_timeout_s"]))
        store.init_meta(self.settings())
        for seq, kind, ev in store.events():
            if kind == "propose":
                props = self._propose(int(ev["k"]))
                got = [self._digest(p.terminal) for p in props]
                if got != ev["digests"] or [p.id for p in props] != ev["ids"]:
                    raise RuntimeError(f"{store.path}: replay diverged at event {seq}; "
                                       "the space or the code changed since the search was stored")
            elif kind == "observe":
                self._observe(int(ev["id"]), Outcome(**ev["outcome"]))
            else:
                raise RuntimeError(f"{store.path}: unknown event kind {kind!r}")
        self.store = store


class _PosteriorSearcher(Searcher):
    """Searchers that keep milestone-hazard posteriors on the frontier."""

    def _start_guided(self):
        cal = self.calibration
        pend = self.cfg["pending"]
        self.table = PosteriorTable(cal.alpha0, cal.beta0, float(pend["concentration_floor"]),
                                    float(pend["concentration_degenerate"]))
        self.dag.on_new = lambda i: self.table.add_node(active=True)
        self.dag.on_disable = lambda i: self.table.set_active(i, False)
        self.dag.materialize(self.space.root)

    def _replay_calibration(self, path, cat):
        ids = [self.dag.materialize(u) for u in path[:-1]]
        if cat is not None:
            self.table.observe(ids, cat)

    def _select(self) -> int:
        raise NotImplementedError

    def _propose_guided(self):
        while True:
            v = self._select()
            if v < 0:
                return None
            path = self.dag.rollout(self.dag.nodes[v], self.policy, self.rng)
            if path is None:
                continue  # the chosen node was exhausted; it is now off the frontier
            ids = [self.dag.materialize(u) for u in path[:-1]]
            self.table.add_pending(ids, +1)
            return path[-1], ids

    def _record_outcome(self, rec, cat):
        self.table.add_pending(rec.update_ids, -1)
        if cat is not None:
            self.table.observe(rec.update_ids, cat)

    def frontier_size(self) -> int:
        t = getattr(self, "table", None)
        return 0 if t is None else int(t.active[: t.n].sum())


class BassSearcher(_PosteriorSearcher):
    """BASS: N = 2 lookahead (the paper's A_2) or N = 1 greedy on the parallel index."""

    def __init__(self, *a, lookahead: int = 2, **kw):
        if lookahead not in (1, 2):
            raise ValueError(f"BASS lookahead must be 1 or 2, got {lookahead!r}")
        self.lookahead = lookahead
        if type(self) is BassSearcher:     # subclasses keep their own name
            self.method = f"bass{lookahead}"
        super().__init__(*a, **kw)

    def _select(self):
        return self.table.select_lookahead() if self.lookahead == 2 else self.table.select_greedy()


class ThompsonSearcher(_PosteriorSearcher):
    """Thompson sampling: one draw per frontier node from the Beta matched to its
    success probability (pending runs counted as failures), then the argmax."""
    method = "thompson"

    def _select(self):
        t = self.table
        ids = np.flatnonzero(t.active[: t.n])
        if len(ids) == 0:
            return -1
        s = t.gather_sig[ids]
        mu, c = t.sig_mu[s], t.sig_conc[s]
        tiny = t.floor
        a = np.maximum(mu * c, tiny)
        b = np.maximum((1.0 - mu) * c + t.pending[ids], tiny)
        return int(ids[int(np.argmax(self.rng.beta(a, b)))])


class RandomSearcher(Searcher):
    """Uniform random terminals without replacement (calibration is the same draw)."""
    method = "random"

    def _propose_guided(self):
        t = self.dag.sample_unseen(self.rng, self.sample_tries)
        return None if t is None else (t, [])


class UCTSearcher(Searcher):
    """UCT over the canonical DAG: statistics per canonical node, rewards are
    category / L, backed up by max; one node is added to the tree per run, the
    rest of the path is a rollout with the task's policy. A proposal counts as
    a visit at once so parallel proposals spread out."""
    method = "uct"

    def _start_guided(self):
        self.N: dict = {}
        self.Q: dict = {}
        self.c_uct = float(self.cfg["uct"]["exploration"])

    def _backup_visit(self, keys):
        for k in keys:
            self.N[k] = self.N.get(k, 0) + 1

    def _backup_value(self, keys, cat):
        r = cat / self.calibration.levels
        for k in keys:
            if r > self.Q.get(k, -1.0):
                self.Q[k] = r

    def _replay_calibration(self, path, cat):
        keys = [u.key for u in path[:-1]]
        self._backup_visit(keys)
        if cat is not None:
            self._backup_value(keys, cat)

    def _propose_guided(self):
        dag, root = self.dag, self.space.root
        while True:
            if root.key in dag.disabled:
                return None
            tree = [root]
            u = root
            terminal = None
            while terminal is None:
                edges = dag.live_edges(u)
                if not edges:
                    dag.disable(u)
                    break  # stale exhausted node; start again from the root
                fresh = [e for e in edges if self.N.get(e.child.key, 0) == 0]
                if fresh:
                    child = self.policy.choose(u, fresh, self.rng).child
                    sub = dag.rollout(child, self.policy, self.rng)
                    if sub is None:
                        continue
                    tree.append(child)
                    terminal = sub[-1]
                    dag.reserve(terminal, tree[:-1])
                    break
                logn = math.log(max(self.N.get(u.key, 1), 1))
                best, best_v = None, -math.inf
                for e in edges:
                    k = e.child.key
                    v = self.Q.get(k, 0.0) + self.c_uct * math.sqrt(logn / self.N[k])
                    if v > best_v:
                        best, best_v = e.child, v
                tree.append(best)
                u = best
                if u.terminal:
                    terminal = u
                    dag.reserve(u, tree[:-1])
            if terminal is None:
                continue
            keys = [n.key for n in tree if not n.terminal]
            self._backup_visit(keys)
            return terminal, keys

    def _record_outcome(self, rec, cat):
        if cat is not None:
            self._backup_value(rec.update_ids, cat)
