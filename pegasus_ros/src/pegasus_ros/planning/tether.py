"""Tethered sweeps for small fleets short of relays (a variant of the fleet planner, ``algorithm: fleet``).

When n - 1 drones cannot reach every reachable viewpoint (3 drones, mesh 75 m, on a 320 m square: 197 of the 351
reachable viewpoints are 3 hops from the station), one drone at a time can be at the front and the others are
its relay chain. Every index costs a pose per drone that moves again later, so a relay that hovers while the
front works is the waste to avoid. This planner follows the fleet planner's parking schedule
(:meth:`FleetPlanner.parking_schedule`: relays parked for good one after the other, the viewpoints that need
them elsewhere first) but decides each index jointly:

- one drone is the *front*: it flies to the nearest viewpoint of the current phase (in the sweep order);
- the others are its *chain*: for the front's goal at hop level h (from the station and the parked drones),
  the cells at level h - 1 linked to it, at level h - 2 linked to those, ... (the *support sets*); each relay is
  drawn to its support set and, inside it, to the nearest viewpoint not yet covered, so relays cover the
  viewpoints near the chain instead of hovering;
- once every relay is parked, the last drone follows a short tour (nearest neighbour, then 2-opt) over the
  viewpoints left;
- every joint move of the drones not parked (9^m of them, m <= MAX_AGENTS) is checked at once with numpy
  (distinct cells, swaps, crossings, the mesh rule at the new poses and on the way,
  :meth:`CoverageProblem.steps_ok`) and the best valid one by new viewpoints, the front's progress and the
  chain's distance to its support sets is taken.

Per index O(9^m (m^2 + V)) numpy work; O(V) indices. Used for n <= MAX_AGENTS drones short of relays.
"""
import itertools

import numpy as np

from .model import STAY

MAX_AGENTS = 3  # 9^3 = 729 joint moves per index; 9^4 would be 6,561
NEW = 10.0  # worth of a new viewpoint for the front in the score of a joint move
NEW_RELAY = 2.0  # ... for a relay (less than CHAIN: keeping the chain comes first)
FRONT = 4.0  # per cell of the front's distance to its goal
CHAIN = 3.0  # per cell of a relay's distance to its support set
PULL = 1.0  # per cell of a relay's distance to the nearest uncovered viewpoint of its support set
PARK = 6.0  # per cell of the parking drone's distance to its spot
STUCK = 6  # indices without progress before the front gives its goal up for a while
BAN = 40  # ... for this many indices
TOUR_PASSES = 4  # 2-opt passes over the tour of the last drone alone
STALL = 60  # indices without a new viewpoint before the run gives up (its plan then covers less)
# (name, weight of the sweep order in the front's choice of goal)
TETHER_VARIANTS = (('near', 0.0), ('sweep', 1.0))


class TetherPlanner(object):
    """One tethered run over the fleet planner's tables (``planner``: a :class:`FleetPlanner` with its
    distances computed)."""

    def __init__(self, planner):
        self.fp = planner
        self.problem = planner.problem
        self.n = planner.n
        self.codes = list(planner.codes) + [STAY]
        self.combos = np.array(list(itertools.product(range(len(self.codes)), repeat=self.n)), dtype=np.int64)
        self.code_of = np.array(self.codes, dtype=np.int64)
        # crossing diagonals: the other diagonal's cells per (cell, move code), as the plan checker keeps them
        V = planner.V
        self.other1 = np.full((V, 9), -2, dtype=np.int64)
        self.other2 = np.full((V, 9), -2, dtype=np.int64)
        for (c, q), (x, y) in planner.cross.items():
            code = int(np.nonzero(planner.nb[c] == q)[0][0])
            self.other1[c, code], self.other2[c, code] = x, y

    # -- candidates --------------------------------------------------------------------------------------
    def valid_steps(self, P, parked):
        """(K, n) array of the joint steps from P that keep every constraint; parked drones stay."""
        fp = self.fp
        n = self.n
        P = np.asarray(P, dtype=np.int64)
        codes = self.code_of[self.combos]  # (K, n) move codes
        if parked:
            keep = (codes[:, sorted(parked)] == STAY).all(axis=1)
            codes = codes[keep]
        codes = codes[(codes != STAY).any(axis=1)]  # someone moves
        Q = fp.nb[P[None, :], codes]
        ok = (Q >= 0).all(axis=1)
        Q, codes = Q[ok], codes[ok]
        srt = np.sort(Q, axis=1)
        ok = ~(srt[:, 1:] == srt[:, :-1]).any(axis=1)
        moved = Q != P[None, :]
        swap = (Q[:, :, None] == P[None, None, :]) & (Q[:, None, :] == P[None, :, None]) & moved[:, :, None]
        ok &= ~swap.any(axis=(1, 2))
        diag = (codes >= 4) & (codes <= 7)
        if diag.any():
            o1, o2 = self.other1[P[None, :], codes], self.other2[P[None, :], codes]
            Pb = np.broadcast_to(P[None, None, :], (len(Q), n, n))
            Qb = Q[:, None, :]
            cross = (((o1[:, :, None] == Pb) & (o2[:, :, None] == Qb)) |
                     ((o2[:, :, None] == Pb) & (o1[:, :, None] == Qb)))
            ok &= ~(cross & diag[:, :, None] & diag[:, None, :]).any(axis=(1, 2))
        Q = Q[ok]
        if len(Q) == 0:
            return Q
        return Q[self.problem.steps_ok(np.broadcast_to(P[None, :], Q.shape), Q)]

    # -- chain targets -----------------------------------------------------------------------------------
    def support_sets(self, goal, level):
        """The support sets of ``goal`` (level h): [cells at level h - 1 linked to it, level h - 2 linked to
        those, ...] as boolean arrays, nearest to the goal first."""
        link = self.fp.link
        sets = []
        current = np.zeros(self.fp.V, dtype=bool)
        current[goal] = True
        for h in range(int(level[goal]) - 1, 0, -1):
            current = link[current].any(axis=0) & (level == h)
            if not current.any():
                break
            sets.append(current)
        return sets

    def chain_cost(self, Q, relays, sets, todo):
        """Per row of Q: the best assignment of the relays to the support sets (distance to the set, plus the
        distance to its nearest uncovered cell)."""
        dist = self.fp.dist
        K = len(Q)
        if not sets or not relays:
            return np.zeros(K)
        to_set = [dist[:, s].min(axis=1) for s in sets]
        to_todo = []
        for s in sets:
            t = s & todo
            to_todo.append(dist[:, t].min(axis=1) if t.any() else np.zeros(self.fp.V))
        best = np.full(K, np.inf)
        k = min(len(sets), len(relays))
        for chosen in itertools.permutations(relays, k):
            total = np.zeros(K)
            for a, s in zip(chosen, range(k)):
                total += CHAIN * to_set[s][Q[:, a]] + PULL * np.minimum(to_todo[s][Q[:, a]], 10.0)
            best = np.minimum(best, total)
        return best

    def tour(self, start, cells):
        """``cells`` in the order of a short open tour from ``start`` over the grid distances."""
        seq = [int(start)] + [int(c) for c in cells]
        order = short_tour(self.fp.dist[np.ix_(seq, seq)])
        return [seq[i] for i in order]

    # -- one run -----------------------------------------------------------------------------------------
    def simulate(self, start, reachable, phases, sweep, order_weight, bound=None):
        """Cell paths (one per drone, each ending at its last move) of one tethered run over ``phases``."""
        fp = self.fp
        n, V = self.n, fp.V
        dist = fp.dist
        phi = sweep.phi
        todo = reachable.copy()
        P = list(start)
        todo[P] = False
        frames = [list(P)]
        parked, anchors = set(), []
        phase, parker = 0, None
        level, _parent = fp.hop_tree(reachable)
        banned = {}
        front, goal, best_seen, since = None, None, None, 0
        tour = None
        last = [0] * n
        fresh_at = 0
        for step in range(4 * V + 50):
            if step - fresh_at > STALL:
                break
            if not todo.any():
                break
            # the phase's viewpoints done: the drone nearest to its spot parks there
            while phase < len(phases) - 1 and parker is None and not (todo & phases[phase][0]).any():
                spot = phases[phase][1]
                free = [a for a in range(n) if a not in parked]
                parker = min(free, key=lambda a: (dist[P[a], spot], a))
                level, _parent = fp.hop_tree(reachable, anchors + [spot])
            if parker is not None and P[parker] == phases[phase][1]:
                parked.add(parker)
                anchors.append(P[parker])
                parker, phase = None, phase + 1
                front = goal = None
            free = [a for a in range(n) if a not in parked and a != parker]
            mine = todo & phases[phase][0]
            if not mine.any():
                mine = todo
            for c, until in list(banned.items()):
                if until < step:
                    del banned[c]
            pool = mine.copy()
            if banned:
                pool[list(banned)] = False
                if not pool.any():
                    pool = mine
            # the front and its goal: the nearest (free drone, viewpoint of the phase) pair in sweep order
            if len(free) == 1 and parker is None:
                # the last drone alone: its goals in the order of a short tour over what is left
                if tour is None:
                    tour = self.tour(P[free[0]], np.nonzero(todo)[0])
                if goal is None or not todo[goal]:
                    left = [c for c in tour if pool[c]] or [c for c in tour if todo[c]]
                    front, goal = free[0], int(left[0])
                    best_seen, since = None, 0
            elif goal is None or not todo[goal] or front not in free:
                F = np.nonzero(pool)[0]
                cost = dist[np.ix_([P[a] for a in free], F)].astype(np.float64) + order_weight * phi[F][None, :]
                k = np.unravel_index(np.argmin(cost), cost.shape)
                front, goal = free[k[0]], int(F[k[1]])
                best_seen, since = None, 0
            relays = [a for a in free if a != front]
            Q = self.valid_steps(P, parked)
            if len(Q) == 0:
                break
            fresh = todo[Q]
            score = ((NEW - NEW_RELAY) * fresh[:, front] + NEW_RELAY * fresh.sum(axis=1)
                     - FRONT * dist[Q[:, front], goal])
            score = score - self.chain_cost(Q, relays, self.support_sets(goal, level), todo)
            if parker is not None:
                score = score - PARK * dist[Q[:, parker], phases[phase][1]]
            row = [int(c) for c in Q[int(np.argmax(score))]]
            new = todo[row].any()
            if new:
                fresh_at = step
            todo[row] = False
            for a in range(n):
                if row[a] != P[a]:
                    last[a] = len(frames)
            P = row
            frames.append(list(P))
            d = int(dist[P[front], goal])
            if new or best_seen is None or d < best_seen:
                best_seen, since = d, 0
            else:
                since += 1
                if since >= STUCK:
                    banned[goal] = step + BAN
                    goal = None
            if bound is not None and sum(last) + n + int(todo.sum()) >= bound:
                break
        paths = []
        for a in range(n):
            seq = [f[a] for f in frames]
            paths.append(seq[:last[a] + 1])
        return paths


def short_tour(D):
    """Indices 1..len(D)-1 in the order of a short open tour from index 0 over the distances ``D``: nearest
    neighbour, then 2-opt (reversing a stretch when that shortens the tour) for a few passes."""
    D = np.asarray(D, dtype=np.int64)
    left = list(range(1, len(D)))
    order, cur = [], 0
    while left:
        k = int(np.argmin(D[cur, left]))
        cur = left.pop(k)
        order.append(cur)
    idx = np.array([0] + order, dtype=np.int64)
    for _ in range(TOUR_PASSES):
        better = False
        for i in range(1, len(idx) - 1):
            a, b = idx[i - 1], idx[i]
            c, d = idx[i:], np.append(idx[i + 1:], -1)
            # reversing idx[i..j]: edges (a, b) + (c_j, d_j) become (a, c_j) + (b, d_j); the open end costs 0
            old = D[a, b] + np.where(d >= 0, D[c, np.maximum(d, 0)], 0)
            new = D[a, c] + np.where(d >= 0, D[b, np.maximum(d, 0)], 0)
            j = int(np.argmin(new - old))
            if new[j] < old[j]:
                idx[i:i + j + 1] = idx[i:i + j + 1][::-1].copy()
                better = True
        if not better:
            break
    return [int(i) for i in idx[1:]]
