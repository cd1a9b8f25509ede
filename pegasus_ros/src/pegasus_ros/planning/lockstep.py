"""This port's coverage planner (``algorithm: lockstep``): beam search over joint lockstep steps.

The search works directly in the space the drones fly in: at step k every active agent makes its k-th move at
once (one of the nine moves, or four straight moves and stay with ``num_directions`` 4), or *finishes*: its
path ends and it hovers at its last pose from then on (a relay that costs no more poses). Every joint step is
checked as the plans are checked: distinct cells, no swaps, no crossing diagonals, at least one agent moving,
and the mesh rule on the new configuration (finished agents included) and, with ``transition_check``
any_timing or synchronous, on the way there.

The beam keeps the ``beam_width`` most promising states of each step, ranked by an estimate of the total
number of poses: poses so far + unvisited reachable viewpoints + the moves the nearest agent needs to reach an
unvisited viewpoint + isolated unvisited viewpoints (each costs a detour) + optionally the relays still needed
for the viewpoints left (cells that only a chain of h agents reaches count h - 1: covering them while the chain is
out saves bringing it back). Agents may finish only where the viewpoints left stay reachable for the others.
Viewpoints that no configuration can reach are left out of the goal. Several rankings are tried, the others
within twice the work (expansions) of the first, and the plan with the fewest poses kept; the results do not
depend on the machine's speed unless the safety net ``time_limit_s`` is reached (then the beam narrows to 1
and no further ranking starts). An improvement pass then deletes waiting and revisiting poses and cuts path
ends whenever every constraint still holds at every lockstep index and no viewpoint is lost.
"""
import itertools
import time

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import shortest_path

from .model import STAY, move_codes

FINISH = -1
FAR = 10 ** 6
EXTRA_RUNS = 2  # the other rankings may use this many times the work of the first run


def rankings(w):
    """(beam width, weight of travel, of isolated cells, of cells needing relays) of the runs, in turn."""
    return [(w, 1.0, 1.0, 0.3), (w, 1.0, 1.0, 0.0), (w, 1.0, 0.5, 0.0), (w, 0.5, 1.5, 0.1), (w, 1.0, 1.0, 1.0),
            (2 * w, 1.0, 1.0, 0.3), (w, 2.0, 1.0, 0.0), (4 * w, 1.0, 1.0, 0.0)]


class _State(object):
    __slots__ = ('positions', 'finished', 'unvisited', 'left', 'poses', 'parent', 'estimate', 'key')

    def __init__(self, positions, finished, unvisited, left, poses, parent):
        self.positions = positions
        self.finished = finished
        self.unvisited = unvisited
        self.left = left
        self.poses = poses
        self.parent = parent
        self.estimate = 0.0
        self.key = None


class LockstepPlanner(object):
    def __init__(self, problem, config):
        self.problem = problem
        self.config = config
        self.n = problem.n_agents
        self.V = problem.V
        self.codes = move_codes(config.num_directions, with_stay=True)
        nb = problem.neighbour_array
        self.neighbour = nb
        # all-pairs move distances on the viewpoint cells
        rows, cols = [], []
        for c in range(self.V):
            for code in self.codes:
                q = nb[c, code]
                if q >= 0 and q != c:
                    rows.append(c)
                    cols.append(q)
        graph = csr_matrix((np.ones(len(rows)), (rows, cols)), shape=(self.V, self.V))
        dist = shortest_path(graph, method='D', unweighted=True, directed=False)
        dist[~np.isfinite(dist)] = FAR
        self.dist = dist.astype(np.int32)
        valid = nb >= 0
        self.neighbour_valid = valid
        self.neighbour_safe = np.where(valid, nb, 0)
        # cells forming the other diagonal of the unit square of each diagonal move (for crossings)
        self.other1 = np.full((self.V, 9), -2, dtype=np.int64)
        self.other2 = np.full((self.V, 9), -2, dtype=np.int64)
        index = problem.grid.index_of
        for c, (i, j) in enumerate(problem.cells):
            for code, (di, dj) in ((4, (1, 1)), (5, (1, -1)), (6, (-1, -1)), (7, (-1, 1))):
                a, b = index.get((i + di, j)), index.get((i, j + dj))
                if a is not None and b is not None:
                    self.other1[c, code], self.other2[c, code] = a, b
        self.station_ok = problem.station_ok
        self.link = problem.link
        self.work = {'expansions': 0, 'beam_runs': 0}
        self.hops = self._hop_levels()
        self._combo_cache = {}
        self.children_factor = 0.5  # children kept per state, times the beam width
        self._finish_code = np.array([FINISH])
        self._option_codes, self._option_targets = [], []
        for c in range(self.V):
            codes = [code for code in self.codes if nb[c, code] >= 0]
            self._option_codes.append(np.array(codes + [FINISH]))
            self._option_targets.append(np.array([nb[c, code] for code in codes] + [c]))
        self._reach_cache = {}

    def _hop_levels(self):
        """How many agents a cell needs at least: the station-link hop count (connected), 1 or 2 otherwise."""
        station = self.station_ok
        hops = np.where(station, 1, 2).astype(np.int32)
        if self.problem.rule.mode == 'connected':
            hops = np.full(self.V, self.n + 1, dtype=np.int32)
            level, reached = station.copy(), station.copy()
            hops[station] = 1
            for h in range(2, self.n + 1):
                level = self.link[level].any(axis=0) & ~reached
                reached |= level
                hops[level] = h
        return np.minimum(hops, self.n)

    # -- constraint checks on many joint steps at once -------------------------------------------------------
    def _mesh_ok(self, targets, by_drone=True):
        """The mesh rule on the (K, n) cell array ``targets``: column a is drone a's cell (``by_drone``), else the
        columns are cells without drones (any drone's station links: optimistic)."""
        s = self.problem.agent_station(targets) if by_drone else self.station_ok[targets]
        mode = self.problem.rule.mode
        if mode == 'original':
            return s.any(axis=1)
        n = targets.shape[1]
        links = self.link[targets[:, :, None], targets[:, None, :]]
        if mode == 'pairwise':
            iu = np.triu_indices(n, 1)
            return s.any(axis=1) & links[:, iu[0], iu[1]].all(axis=1)
        reached = s.copy()
        for _ in range(n - 1):
            reached = reached | (links & reached[:, None, :]).any(axis=2)
        return reached.all(axis=1)

    def _valid_steps(self, positions, targets, codes, finishing):
        """Mask of joint steps (rows) that obey every constraint from ``positions``."""
        n = targets.shape[1]
        pos = np.asarray(positions)
        moving = (codes != STAY) & (codes != FINISH) & ~finishing
        ok = moving.any(axis=1)
        for a, b in itertools.combinations(range(n), 2):
            ta, tb = targets[:, a], targets[:, b]
            ok &= ta != tb
            ok &= ~((ta == pos[b]) & (tb == pos[a]))
            ca, cb = np.where(codes[:, a] >= 0, codes[:, a], STAY), np.where(codes[:, b] >= 0, codes[:, b], STAY)
            o1, o2 = self.other1[pos[a], ca], self.other2[pos[a], ca]
            cross = ((o1 == pos[b]) & (o2 == tb)) | ((o2 == pos[b]) & (o1 == tb))
            ok &= ~(cross & (cb >= 4) & (cb <= 7))
        if ok.any():
            idx = np.nonzero(ok)[0]
            if self.problem.transition == 'poses':
                ok[idx] = self._mesh_ok(targets[idx])
            else:  # the rule on the way too (model.py: transition_check)
                ok[idx] = self.problem.steps_ok(np.broadcast_to(pos, targets[idx].shape), targets[idx])
        return ok

    # -- beam search --------------------------------------------------------------------------------------------
    def plan(self, start, reachable, started=None):
        """Cell paths (one list per drone); ``time_limit_s`` counts from ``started`` (time.monotonic(); default:
        now), so that the plans plan_coverage makes one after the other share it."""
        started = time.monotonic() if started is None else started
        limit = float(self.config.time_limit_s)
        width = self.config.beam_width or self._auto_width()
        settings = rankings(width)
        if self.hops[reachable].max(initial=1) < 3:
            settings[0], settings[1] = settings[1], settings[0]  # no long relay chains: plain ranking first
        best = None
        budget = None
        deadline = started + limit
        for k, (beam_width, w_travel, w_isolated, w_hop) in enumerate(settings):
            if k > 0 and (self.work['expansions'] >= budget or time.monotonic() > started + limit / 2.0):
                break
            paths = self._beam(start, reachable, beam_width, w_travel, w_isolated, w_hop, deadline)
            self.work['beam_runs'] += 1
            if budget is None:
                budget = EXTRA_RUNS * self.work['expansions']  # later runs: a fixed amount of work, not of time
            paths = self.improve(paths, deadline)
            score = self._score(paths)
            if best is None or score < best[0]:
                best = (score, paths)
            if -best[0][0] == int(reachable.sum()) and best[0][1] == -best[0][0]:
                break  # every reachable viewpoint covered with one pose each: nothing left to gain
        self.work['time_limit_hit'] = time.monotonic() > deadline
        return best[1]

    def _auto_width(self):
        return int(max(4, min(32, 3200 // max(1, self.V))))

    def _score(self, paths):
        covered = set(c for p in paths for c in p)
        return (-len(covered), sum(len(p) for p in paths), max(len(p) for p in paths))

    def _beam(self, start, reachable, width, w_travel, w_isolated, w_hop, deadline):
        n = self.n
        unvisited = reachable.copy()
        unvisited[list(start)] = False
        root = _State(tuple(start), (False,) * n, unvisited, int(unvisited.sum()), n, None)
        if root.left == 0:
            return [[c] for c in start]
        beam = [root]
        best_done = None
        best_partial = root
        max_steps = 4 * self.V + 20
        table = {}
        last_progress = 0
        stall_steps = 3 * (max(self.problem.grid.shape) + 10)
        for step in range(max_steps):
            if time.monotonic() > deadline:
                width = 1
            children = []
            for state in beam:
                children.extend(self._expand(state, width, w_travel, w_isolated, w_hop))
            if not children:
                break
            unique = {}
            for child in children:
                known = unique.get(child.key)
                if known is None or child.estimate < known.estimate:
                    unique[child.key] = child
            # states already expanded with as few poses lead nowhere new (this cuts cycles); if that is all
            # there is, keep them rather than stop
            fresh = [c for c in unique.values() if table.get(c.key, FAR) > c.poses]
            ranked = sorted(fresh or unique.values(), key=lambda s: (s.estimate, s.left, s.poses))
            for child in ranked:
                if child.left == 0 and (best_done is None or child.poses < best_done.poses):
                    best_done = child
                if (child.left, child.poses) < (best_partial.left, best_partial.poses):
                    best_partial = child
                    last_progress = step
            beam = [s for s in ranked if s.left > 0][:width]
            for state in beam:
                table[state.key] = min(state.poses, table.get(state.key, FAR))
            if step - last_progress > stall_steps:
                break
            if best_done is not None and (not beam or beam[0].estimate >= best_done.poses):
                break
        final = best_done or best_partial
        return self._paths(final)

    def _combos(self, sizes):
        combos = self._combo_cache.get(sizes)
        if combos is None:
            grids = np.meshgrid(*[np.arange(k) for k in sizes], indexing='ij')
            combos = np.stack([g.reshape(-1) for g in grids], axis=1)
            self._combo_cache[sizes] = combos
        return combos

    def _finish_reach(self, fixed, active):
        """Cells that ``active`` free agents could still occupy with agents hovering at ``fixed`` for good
        (optimistic: an upper bound, so a step that loses a viewpoint by it really loses it)."""
        key = (tuple(sorted(fixed)), active)
        reach = self._reach_cache.get(key)
        if reach is not None:
            return reach
        mode, V = self.problem.rule.mode, self.V
        fixed = list(fixed)
        station = self.station_ok
        if active == 0:
            reach = np.zeros(V, dtype=bool)
        elif active == 1 and mode != 'connected':
            # the one free agent at each cell, the others where they hover (any drone's station links)
            configs = np.empty((V, len(fixed) + 1), dtype=np.int64)
            configs[:, :len(fixed)] = fixed
            configs[:, len(fixed)] = np.arange(V)
            reach = self._mesh_ok(configs, by_drone=False)
        elif mode == 'original':
            reach = np.ones(V, dtype=bool) if (active >= 2 or station[fixed].any()) else station.copy()
        elif mode == 'pairwise':
            reach = self.link[fixed].all(axis=0) if fixed else np.ones(V, dtype=bool)
            if not station[fixed].any() and active == 1:
                reach &= station
        else:
            # agents that stop for good must stay connected to the station among themselves
            linked = station[fixed].copy()
            for _ in range(len(fixed)):
                linked |= (self.link[np.ix_(fixed, fixed)] & linked[None, :]).any(axis=1)
            if not linked.all():
                reach = np.zeros(V, dtype=bool)
                self._reach_cache[key] = reach
                return reach
            level = station | self.link[fixed].any(axis=0)
            reach = level.copy()
            for _ in range(active - 1):
                level = self.link[level].any(axis=0) & ~reach
                reach |= level
        reach = reach.copy()
        reach[fixed] = False
        self._reach_cache[key] = reach
        return reach

    def _expand(self, state, width, w_travel, w_isolated, w_hop):
        n = self.n
        opt_codes, opt_targets = [], []
        for a in range(n):
            p = state.positions[a]
            if state.finished[a]:
                opt_codes.append(self._finish_code)
                opt_targets.append(np.array([p]))
            else:
                opt_codes.append(self._option_codes[p])
                opt_targets.append(self._option_targets[p])
        combos = self._combos(tuple(len(c) for c in opt_codes))
        codes = np.stack([opt_codes[a][combos[:, a]] for a in range(n)], axis=1)
        targets = np.stack([opt_targets[a][combos[:, a]] for a in range(n)], axis=1)
        finishing = codes == FINISH
        ok = self._valid_steps(state.positions, targets, codes, finishing)
        self.work['expansions'] += 1
        if not ok.any():
            return []
        codes, targets, finishing = codes[ok], targets[ok], finishing[ok]
        U = state.unvisited
        new = U[targets] & ~finishing
        new_count = new.sum(axis=1)
        poses_added = (~finishing).sum(axis=1)
        # agents finishing now: the viewpoints left must stay reachable for the others
        was_finished = np.array(state.finished)
        newly = finishing & ~was_finished[None, :]
        if newly.any():
            keep_rows = np.ones(len(codes), dtype=bool)
            weights = 1 << np.arange(n)
            pattern = (finishing * weights).sum(axis=1)
            for value in np.unique(pattern[newly.any(axis=1)]):
                rows = np.nonzero(pattern == value)[0]
                fixed = tuple(int(state.positions[a]) for a in range(n) if value >> a & 1)
                reach = self._finish_reach(fixed, n - len(fixed))
                lost = U & ~reach
                lost_count = int(lost.sum())
                if lost_count:
                    sub_t, sub_f = targets[rows], finishing[rows]
                    covered_lost = (lost[sub_t] & ~sub_f).sum(axis=1)
                    keep_rows[rows[covered_lost < lost_count]] = False
            codes, targets, finishing = codes[keep_rows], targets[keep_rows], finishing[keep_rows]
            new, new_count, poses_added = new[keep_rows], new_count[keep_rows], poses_added[keep_rows]
            if not len(codes):
                return []
        # cheap first ranking: poses + what is left, then how close the agents stay to unvisited cells
        cells, inverse = np.unique(targets, return_inverse=True)
        inverse = inverse.reshape(targets.shape)
        if state.left > 0:
            du = self.dist[np.ix_(cells, np.nonzero(U)[0])].min(axis=1)[inverse]
        else:
            du = np.zeros(targets.shape, dtype=np.int32)
        has_next = (U[self.neighbour_safe[cells]] & self.neighbour_valid[cells]).any(axis=1)[inverse]
        d_after = np.where(new, np.where(has_next, 1, 2), du)
        d_after = np.where(finishing, FAR, d_after)
        first = state.poses + poses_added + (state.left - new_count)
        order = np.lexsort((d_after.sum(axis=1), d_after.min(axis=1), first))
        keep = order[:max(8, int(self.children_factor * width))]
        targets, finishing, new_count, poses_added = targets[keep], finishing[keep], new_count[keep], poses_added[keep]
        K = len(keep)
        child_u = np.repeat(U[None, :], K, axis=0)
        rows = np.repeat(np.arange(K), n)
        flat_t, flat_f = targets.reshape(-1), finishing.reshape(-1)
        child_u[rows[~flat_f], flat_t[~flat_f]] = False
        left = state.left - new_count
        poses = state.poses + poses_added
        estimates = self._estimates(child_u, targets, finishing, left, poses, w_travel, w_isolated, w_hop)
        children = []
        for tgt, fin, u, lf, ps, est in zip(targets.tolist(), finishing.tolist(), child_u, left.tolist(),
                                            poses.tolist(), estimates.tolist()):
            tgt, fin = tuple(tgt), tuple(fin)
            child = _State(tgt, fin, u, lf, ps, state)
            child.estimate = est
            child.key = (tgt, fin, u.tobytes())
            children.append(child)
        return children

    def _estimates(self, child_u, targets, finishing, left, poses, w_travel, w_isolated, w_hop):
        """poses + left + w_travel (moves of the nearest agent to an unvisited cell - 1) + w_isolated (isolated
        unvisited cells no agent is next to), for K children at once."""
        K, n = targets.shape
        d = np.where(child_u[:, None, :], self.dist[targets], FAR).min(axis=2)  # (K, n)
        d = np.where(finishing, FAR, d)
        travel = np.maximum(0, d.min(axis=1) - 1)
        travel = np.where(left > 0, travel, 0)
        nbu = (child_u[:, self.neighbour_safe] & self.neighbour_valid[None]).any(axis=2)  # (K, V)
        isolated = child_u & ~nbu
        near = np.zeros_like(child_u)
        cells = self.neighbour_safe[targets]  # (K, n, 9)
        valid = self.neighbour_valid[targets] & ~finishing[:, :, None]
        rows = np.broadcast_to(np.arange(K)[:, None, None], cells.shape)
        near[rows[valid], cells[valid]] = True
        isolated_count = (isolated & ~near).sum(axis=1)
        est = poses + left + w_travel * travel + w_isolated * isolated_count
        if w_hop:
            est = est + w_hop * (child_u * (self.hops - 1)[None, :]).sum(axis=1)
        dead = (left > 0) & finishing.all(axis=1)
        return np.where(dead, FAR, est)

    def _paths(self, state):
        chain = []
        while state is not None:
            chain.append(state)
            state = state.parent
        chain.reverse()
        paths = [[] for _ in range(self.n)]
        for s in chain:
            for a in range(self.n):
                if not s.finished[a]:
                    paths[a].append(s.positions[a])
        return paths

    # -- improvement pass -------------------------------------------------------------------------------------
    def valid(self, paths):
        """Every constraint at every lockstep index of cell paths (the planner's own fast check)."""
        n = self.n
        length = max(len(p) for p in paths)
        frames = [[p[min(k, len(p) - 1)] for p in paths] for k in range(length)]
        nb = self.neighbour
        for k in range(length):
            cur = frames[k]
            if len(set(cur)) < n or not self.problem.mesh_ok(tuple(cur)):
                return False
            if k == 0:
                continue
            prev = frames[k - 1]
            if self.problem.transition != 'poses' and not self.problem.steps_ok([prev], [cur])[0]:
                return False
            active = [a for a in range(n) if len(paths[a]) > k]
            if active and all(prev[a] == cur[a] for a in active):
                return False
            codes = []
            for a in range(n):
                if prev[a] == cur[a]:
                    codes.append(STAY)
                    continue
                row = nb[prev[a]]
                hits = [c for c in self.codes if row[c] == cur[a]]
                if not hits:
                    return False
                codes.append(hits[0])
            for a, b in itertools.combinations(range(n), 2):
                if cur[a] == prev[b] and cur[b] == prev[a]:
                    return False
                if 4 <= codes[a] <= 7 and 4 <= codes[b] <= 7:
                    o1, o2 = self.other1[prev[a], codes[a]], self.other2[prev[a], codes[a]]
                    if (o1 == prev[b] and o2 == cur[b]) or (o2 == prev[b] and o1 == cur[b]):
                        return False
        return True

    def improve(self, paths, deadline=None):
        """Delete waiting/revisiting poses and cut path ends while the plan stays valid and covers as much
        (until ``deadline``, a time.monotonic() value)."""
        paths = [list(p) for p in paths]
        target = set(c for p in paths for c in p)

        def covered(candidate):
            return set(c for p in candidate for c in p) >= target

        def late():
            return deadline is not None and time.monotonic() > deadline

        changed = True
        while changed and not late():
            changed = False
            # cut trailing poses that add nothing
            for a in range(self.n):
                while len(paths[a]) > 1:
                    candidate = [list(p) for p in paths]
                    candidate[a].pop()
                    if covered(candidate) and self.valid(candidate):
                        paths = candidate
                        changed = True
                    else:
                        break
            # delete interior poses that add nothing (later poses of that agent move one index earlier)
            for a in range(self.n):
                k = 1
                while k < len(paths[a]) and not late():
                    cell = paths[a][k]
                    seen_elsewhere = cell in paths[a][:k] or any(cell in paths[b] for b in range(self.n) if b != a)
                    if seen_elsewhere:
                        candidate = [list(p) for p in paths]
                        del candidate[a][k]
                        if covered(candidate) and self.valid(candidate):
                            paths = candidate
                            changed = True
                            continue
                    k += 1
        return paths
