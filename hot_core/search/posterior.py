"""Milestone-hazard posteriors for the nodes of the canonical DAG.

Each node v holds, per level l < L, a Beta(alpha_l, beta_l) over its *stop*
hazard h_{v,l} = P(C = l | C >= l, v). Counts are stored per node; everything
derived from counts (mu, the predictive pi, the hypothetical means mu^(c),
the second moment) depends on the counts only, so it is cached per distinct
count vector ("signature"). Most materialized nodes have seen one to three
rollouts, so 100,000 nodes share a few thousand signatures, and the per
proposal work is a small table plus one gather over the nodes.
"""
from __future__ import annotations

import math

import numpy as np

NEG = -np.inf


def _derive_one(alpha: list, beta: list):
    """derive() for one row in plain floats: a new signature costs microseconds."""
    L = len(alpha)
    q = [b / (a + b) for a, b in zip(alpha, beta)]
    after = [1.0] * L
    for c in range(L - 2, -1, -1):
        after[c] = after[c + 1] * q[c + 1]
    pi, muc = [0.0] * L, [0.0] * L
    before = before_plus = m2 = 1.0
    for c in range(L):
        a, b = alpha[c], beta[c]
        t = a + b
        pi[c] = before * (1.0 - q[c])
        muc[c] = before_plus * (b / (t + 1.0)) * after[c]
        before *= q[c]
        before_plus *= (b + 1.0) / (t + 1.0)
        m2 *= b * (b + 1.0) / (t * (t + 1.0))
    return before, m2, pi, muc


def derive(alpha: np.ndarray, beta: np.ndarray):
    """Posterior summaries for rows of Beta parameters (shape (n, L)).

    Returns mu (n,), second moment m2 (n,), pi (n, L) for failure categories
    c < L, and muc (n, L): the success mean after hypothetically observing c.
    """
    alpha = np.atleast_2d(np.asarray(alpha, float))
    beta = np.atleast_2d(np.asarray(beta, float))
    n, L = alpha.shape
    tot = alpha + beta
    q = beta / tot
    ones = np.ones((n, 1))
    before = np.cumprod(np.hstack([ones, q[:, :-1]]), axis=1)        # prod_{l<c} q_l
    after = np.cumprod(np.hstack([ones, q[:, :0:-1]]), axis=1)[:, ::-1]  # prod_{l>c} q_l
    mu = before[:, -1] * q[:, -1]
    pi = before * (1.0 - q)
    qplus = (beta + 1.0) / (tot + 1.0)
    before_plus = np.cumprod(np.hstack([ones, qplus[:, :-1]]), axis=1)
    muc = before_plus * (beta / (tot + 1.0)) * after
    m2 = np.prod(beta * (beta + 1.0) / (tot * (tot + 1.0)), axis=1)
    return mu, m2, pi, muc


def concentration(mu: np.ndarray, m2: np.ndarray, floor: float, degenerate: float) -> np.ndarray:
    """Concentration of the Beta matched to the success probability's two moments."""
    mu = np.asarray(mu, float)
    var = np.asarray(m2, float) - mu * mu
    with np.errstate(divide="ignore", invalid="ignore"):
        c = mu * (1.0 - mu) / var - 1.0
    bad = ~np.isfinite(c) | (var <= 0.0)
    c = np.where(bad, degenerate, c)
    return np.maximum(c, floor)


def parallel_index(mu, conc, pending):
    """Success mean once each pending run is counted as a failure on the matched Beta."""
    return mu * conc / (conc + pending)


class PosteriorTable:
    """Counts per node plus a signature cache of derived values.

    Node ids are dense integers; inactive nodes (exhausted, or not frontier)
    point at signature 0, a sentinel whose mu and scores are -inf.
    """

    def __init__(self, alpha0, beta0, floor=1e-12, degenerate=1e15, capacity=1024):
        self.alpha0 = np.asarray(alpha0, float)
        self.beta0 = np.asarray(beta0, float)
        if self.alpha0.shape != self.beta0.shape or self.alpha0.ndim != 1:
            raise ValueError("alpha0 and beta0 must be 1-D arrays of equal length")
        if np.any(self.alpha0 <= 0) or np.any(self.beta0 <= 0):
            raise ValueError("prior Beta parameters must be positive")
        self.L = len(self.alpha0)
        self._a0, self._b0 = self.alpha0.tolist(), self.beta0.tolist()
        self.floor, self.degenerate = float(floor), float(degenerate)
        self.n = 0
        self.counts = np.zeros((capacity, 2 * self.L), np.int64)  # [stops | survivals]
        self.pending = np.zeros(capacity, np.int64)
        self.active = np.zeros(capacity, bool)
        self.sig_of = np.zeros(capacity, np.int64)      # current signature (even if inactive)
        self.gather_sig = np.zeros(capacity, np.int64)  # signature used by vector scans (0 if inactive)
        self.n_pending_nodes = 0
        # signature slots; slot 0 is the -inf sentinel, freed slots are reused
        self._sig_ids: dict[bytes, int] = {}
        self._sig_key: list[bytes | None] = [None]
        self._free: list[int] = []
        self._refs = np.zeros(64, np.int64)
        self._open = np.zeros(64, np.int64)   # active nodes without pending runs, per signature
        self.sig_mu = np.full(64, NEG)
        self.sig_m2 = np.zeros(64)
        self.sig_conc = np.ones(64)
        self.sig_pi = np.zeros((64, self.L))
        self.sig_muc = np.full((64, self.L), NEG)
        self.n_sig = 1

    # -- nodes --------------------------------------------------------------
    def add_node(self, active=True) -> int:
        if self.n == len(self.pending):
            self._grow()
        i = self.n
        self.n += 1
        sid = self._signature(self.counts[i])
        self._refs[sid] += 1
        self.sig_of[i] = sid
        self.set_active(i, active)
        return i

    def _grow(self):
        cap = 2 * len(self.pending)
        for name in ("counts", "pending", "active", "sig_of", "gather_sig"):
            old = getattr(self, name)
            new = np.zeros((cap,) + old.shape[1:], old.dtype)
            new[: len(old)] = old
            setattr(self, name, new)

    def _grow_sig(self):
        cap = 2 * len(self.sig_mu)
        for name, fill in (("_refs", 0), ("_open", 0), ("sig_mu", NEG), ("sig_m2", 0.0), ("sig_conc", 1.0),
                           ("sig_pi", 0.0), ("sig_muc", NEG)):
            old = getattr(self, name)
            new = np.full((cap,) + old.shape[1:], fill, old.dtype)
            new[: len(old)] = old
            setattr(self, name, new)

    def _is_open(self, i) -> bool:
        return bool(self.active[i]) and self.pending[i] == 0

    def set_active(self, i: int, flag: bool):
        was = self._is_open(i)
        self.active[i] = flag
        self.gather_sig[i] = self.sig_of[i] if flag else 0
        self._open[self.sig_of[i]] += int(self._is_open(i)) - int(was)

    def _signature(self, row: np.ndarray) -> int:
        k = row.tobytes()
        sid = self._sig_ids.get(k)
        if sid is not None:
            return sid
        if self._free:
            sid = self._free.pop()
        else:
            if self.n_sig == len(self.sig_mu):
                self._grow_sig()
            sid = self.n_sig
            self.n_sig += 1
            self._sig_key.append(None)
        self._sig_ids[k] = sid
        self._sig_key[sid] = k
        r = row.tolist()
        L = self.L
        mu, m2, pi, muc = _derive_one([x + y for x, y in zip(self._a0, r[:L])],
                                      [x + y for x, y in zip(self._b0, r[L:])])
        self.sig_mu[sid] = mu
        self.sig_m2[sid] = m2
        var = m2 - mu * mu
        c = mu * (1.0 - mu) / var - 1.0 if var > 0.0 else self.degenerate
        if not math.isfinite(c):
            c = self.degenerate
        self.sig_conc[sid] = max(c, self.floor)
        self.sig_pi[sid] = pi
        self.sig_muc[sid] = muc
        return sid

    def _release(self, sid: int):
        self._refs[sid] -= 1
        if self._refs[sid] == 0:
            del self._sig_ids[self._sig_key[sid]]
            self._sig_key[sid] = None
            self.sig_mu[sid] = NEG        # a freed slot never wins a scan
            self.sig_muc[sid] = NEG
            self.sig_pi[sid] = 0.0
            self._free.append(sid)

    # -- evidence -----------------------------------------------------------
    def observe(self, ids, category: int, sign: int = 1):
        """Add (sign=+1) or retract (sign=-1) one outcome of `category` at each node."""
        if not 0 <= category <= self.L:
            raise ValueError(f"category {category} outside 0..{self.L}")
        for i in ids:
            row = self.counts[i]
            row[self.L: self.L + category] += sign      # survived every level below c
            if category < self.L:
                row[category] += sign                    # stopped at c
            sid = self._signature(row)
            old = int(self.sig_of[i])
            self._refs[sid] += 1
            if self._is_open(i):
                self._open[old] -= 1
                self._open[sid] += 1
            self._release(old)
            self.sig_of[i] = sid
            if self.active[i]:
                self.gather_sig[i] = sid

    def add_pending(self, ids, delta: int):
        for i in ids:
            before = self.pending[i]
            was = self._is_open(i)
            self.pending[i] = before + delta
            self._open[self.sig_of[i]] += int(self._is_open(i)) - int(was)
            if before == 0 and delta > 0:
                self.n_pending_nodes += 1
            elif before > 0 and self.pending[i] == 0:
                self.n_pending_nodes -= 1
            if self.pending[i] < 0:
                raise RuntimeError("pending count went negative")

    # -- per-node views (small, for tests and diagnostics) -------------------
    def alpha_beta(self, i: int):
        row = self.counts[i]
        return self.alpha0 + row[: self.L], self.beta0 + row[self.L:]

    def mu(self, i: int) -> float:
        return float(self.sig_mu[self.sig_of[i]])

    def index(self, i: int) -> float:
        s = self.sig_of[i]
        return float(parallel_index(self.sig_mu[s], self.sig_conc[s], self.pending[i]))

    # -- vector scans ---------------------------------------------------------
    def _pending_ids(self):
        if self.n_pending_nodes == 0:
            return np.zeros(0, np.int64)
        return np.flatnonzero(self.pending[: self.n] > 0)

    def indices(self) -> np.ndarray:
        """Parallel index of every node; -inf where inactive."""
        ix = self.sig_mu[self.gather_sig[: self.n]]
        p = self._pending_ids()
        if len(p):
            s = self.gather_sig[p]
            ix[p] = parallel_index(self.sig_mu[s], self.sig_conc[s], self.pending[p])
        return ix

    def _top_two(self):
        """The two largest parallel indices as ((value, node), (value, node)).

        Nodes without pending runs are ranked per signature (all nodes of one
        signature share their index); pending nodes one by one. Ties go to
        the lower node id, as a scan over nodes would."""
        k = self.n_sig
        open_ = self._open[:k] > 0
        vals = np.where(open_, self.sig_mu[:k], NEG)
        cands = []
        s = int(np.argmax(vals))
        if vals[s] > NEG:
            members = self._open_members(s)
            for node in members[:2]:
                cands.append((float(vals[s]), -int(node)))
            if len(members) == 1:
                vals[s] = NEG
                s2 = int(np.argmax(vals))
                if vals[s2] > NEG:
                    # only the runner-up's value matters here, not which node holds it
                    cands.append((float(vals[s2]), -self.n))
        for i in self._pending_ids():
            if self.active[i]:
                cands.append((self.index(int(i)), -int(i)))
        cands.sort(reverse=True)
        top = [(v, -m) for v, m in cands[:2]]
        while len(top) < 2:
            top.append((NEG, -1))
        return top

    def _open_members(self, s: int) -> np.ndarray:
        n = self.n
        return np.flatnonzero((self.gather_sig[:n] == s) & (self.pending[:n] == 0))

    def _node_a2(self, i: int, bo: float) -> float:
        s = self.sig_of[i]
        val = self.sig_mu[s] + float(self.sig_pi[s] @ np.maximum(self.sig_muc[s], bo))
        if self.pending[i] > 0 and self.sig_mu[s] > 0:
            val *= self.index(i) / self.sig_mu[s]
        return val

    def select_lookahead(self) -> int:
        """argmax of A_2 without scoring every node: nodes of one signature share a
        score (except the top-index node, whose best other is the runner-up), so
        the scan runs over signatures plus the few pending nodes."""
        (b1, top), (b2, _) = self._top_two()
        if top < 0:
            return -1
        b2 = b2 if b2 > NEG else 0.0
        k = self.n_sig
        open_ = self._open[:k] > 0
        sc = self.sig_mu[:k] + np.einsum("ij,ij->i", self.sig_pi[:k], np.maximum(self.sig_muc[:k], b1))
        sc[~open_] = NEG
        cands = []
        top_sig = int(self.sig_of[top])
        if self.pending[top] == 0 and self._open[top_sig] == 1:
            sc[top_sig] = NEG                 # its only member is the top node, scored below
        for _ in range(2):
            s = int(np.argmax(sc))
            if sc[s] == NEG:
                break
            cands.append((float(sc[s]), -int(self._open_members(s)[0])))
            sc[s] = NEG
            if len(cands) == 2 and cands[1][0] < cands[0][0]:
                break
        cands.append((self._node_a2(top, b2), -top))
        for i in self._pending_ids():
            if self.active[i] and i != top:
                cands.append((self._node_a2(int(i), b1), -int(i)))
        best = max(cands)
        return -best[1] if best[0] > NEG else -1

    def select_greedy(self) -> int:
        (b1, top), _ = self._top_two()
        return top if b1 > NEG else -1

    def best_greedy(self) -> int:
        """N = 1: the active node with the largest parallel index (lowest id on ties); -1 if none."""
        if self.n == 0:
            return -1
        ix = self.indices()
        i = int(np.argmax(ix))
        return i if ix[i] > NEG else -1

    def lookahead_scores(self) -> np.ndarray:
        """A_2 for every node (-inf where inactive), the paper's last equation.

        A_2(v) = mu_v + sum_{c<L} pi_{v,c} max(mu_v^(c), best other parallel index),
        scaled by index/mu where v has pending runs.
        """
        n = self.n
        ix = self.indices()
        top = int(np.argmax(ix))
        b1 = ix[top]
        if b1 == NEG:
            return np.full(n, NEG)
        ix[top] = NEG
        second = int(np.argmax(ix)) if n > 1 else top
        b2 = ix[second] if n > 1 and ix[second] > NEG else 0.0
        k = self.n_sig
        sig_score = self.sig_mu[:k] + np.einsum("ij,ij->i", self.sig_pi[:k], np.maximum(self.sig_muc[:k], b1))
        sig_score[0] = NEG
        scores = sig_score[self.gather_sig[:n]]
        special = set(self._pending_ids().tolist())
        special.add(top)
        for i in special:
            if not self.active[i]:
                continue
            s = self.sig_of[i]
            bo = b2 if i == top else b1
            val = self.sig_mu[s] + float(self.sig_pi[s] @ np.maximum(self.sig_muc[s], bo))
            if self.pending[i] > 0 and self.sig_mu[s] > 0:
                val *= self.index(i) / self.sig_mu[s]
            scores[i] = val
        return scores

    def best_lookahead(self) -> int:
        if self.n == 0:
            return -1
        sc = self.lookahead_scores()
        i = int(np.argmax(sc))
        return i if sc[i] > NEG else -1
