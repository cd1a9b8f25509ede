"""The fleet planner (``algorithm: fleet``): per-drone decisions at every lockstep index, scaling to fleets.

The lockstep planner enumerates the joint moves of all drones (10^n per state); this one decides them drone by
drone, which is linear in the fleet:

1. *Goals* (coordinated frontier assignment, as in Burgard et al., "Coordinated multi-robot exploration",
   IEEE T-RO 2005): at each index the unvisited viewpoints are handed out one per drone, nearest first, each
   assigned goal lowering the utility of the cells around it for the other drones. The cost of a cell for a
   drone adds a sweep order (the fleet covers the region column by column along a sweep axis, as a team
   boustrophedon does: Rekleitis et al., "Efficient boustrophedon multi-robot coverage", AMAI 2008), a lane
   term (each drone keeps to its own band across the sweep, so that the team advances as a connected front)
   and a support term (a cell out of range of the station and of every other drone needs the chain to move
   first).
2. *Joint step* (operator decomposition, Standley, "Finding optimal solutions to cooperative pathfinding
   problems", AAAI 2010): starting from "every drone hovers", each drone in turn takes its best move towards
   its goal that keeps the whole step valid (no shared cell, swap or crossing, the mesh rule at the new poses
   and on the way there); two passes, in two orders, the better kept. A drone that the mesh holds back simply
   hovers; one whose path ends hovers for free, as a relay (the fleet "rolls out" its relays as it moves away
   from the station, like the beacons of Jensen and Gini's rolling dispersion, IJCAI 2013).
3. *Relays*: when the fleet stalls, a held-back drone's goal gets a chain of relays along a shortest hop path
   from the station (:meth:`FleetPlanner._chain_to`); a fleet short of relays also tries a parking schedule
   (:meth:`FleetPlanner.parking_schedule`): relays parked for good one after the other where the drones left
   free reach the most, the viewpoints that need them elsewhere first; with at most MAX_TETHERED drones the
   schedule is also flown as tethered sweeps (:mod:`.tether`: each index decided jointly, the relays covering
   viewpoints near the chain), tried first; with 3 drones and rule connected the chain sweeps (:mod:`.chain`:
   the front's route in radial lanes, its relays by dynamic programming, parked for good) before them.
4. *Improvement*: waits and revisits are deleted (a drone's later poses move one index earlier) whenever the
   whole plan stays valid, checked with numpy over all indices at once.

Several sweep axes and weightings are tried and the plan covering most with the fewest poses is kept (the two
best improved). Nothing depends on the machine's speed unless ``time_limit_s`` is reached (then no further
variant is tried and the improvement stops). Memory: the grid distances (V x V int16) and links (V x V bytes)
plus O(n V) per index; see :func:`estimate_memory`. doc/planner-scaling.md has the figures.
"""
import math
import time

import numpy as np
from scipy.optimize import linear_sum_assignment
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import shortest_path

from .model import EPS, move_codes

FAR = 30000  # "unreachable" in the int16 distance table
DISTANCE_BLOCK = 2000000  # cells of the float64 shortest-path block converted at once
# (name, sweep weight, spread weight, spread radius in cells, lane weight, support penalty, weight of the waits
# a hovering drone's path gains if it moves again)
WEIGHTINGS = (
    ('lanes', 3.0, 2.0, 3, 2.0, 20.0, 1.0),
    ('mid', 2.0, 2.0, 4, 1.0, 20.0, 0.0),
    ('soft', 2.0, 3.0, 3, 1.0, 20.0, 0.0),
    ('wide', 3.0, 3.0, 4, 2.0, 20.0, 1.0),
)
FRESH_BONUS = 1.2  # a move onto an unvisited cell is worth this much progress towards the goal
STALL_LIMIT = 30  # indices in a row without any move before a variant gives up
BLOCKED_LIMIT = 4  # indices a drone is held back from one goal before it gives that goal up for a while
BAN = 30  # ... for this many indices
CHAIN_AFTER = 3  # indices without a new viewpoint before a held-back drone's goal gets a relay chain
IMPROVE_PASSES = 3  # passes of the improvement over the whole plan at most
SCHEDULE_VIEWPOINTS = 2000  # the parking schedule is tried up to this many reachable viewpoints
MAX_TETHERED = 3  # the tethered sweeps (joint moves of all drones: 9^n per index) up to this many drones


def estimate_memory(V, n):
    """Bytes the fleet planner allocates for V viewpoints and n drones (the largest arrays, with their
    temporaries): distances (int16) and link rows (bytes) V x V, a V x V boolean block for the hop trees and
    reach sets, a shortest-path block, the per-index goal costs n x V, the improvement pass' checks over
    (indices x n x n) with their temporaries; with the tethered sweeps (n <= MAX_TETHERED) a V x V int16 block
    of distances to the support sets, and with the chain sweeps (3 drones, :mod:`.chain`) their feasible sets
    (at most MAX_TABLE_BYTES), the clean-up's shortest paths (float64 distances and int32 predecessors per
    stop and viewpoint) and the beam (two sets of viewpoints left per partial plan, about 100 bytes per
    candidate move, 12 bytes of history per partial plan and index)."""
    steps = 4 * V + 50
    tethered = 2 * V * V if n <= MAX_TETHERED else 0
    if n == 3:
        from .chain import BEAM_WIDTH, MAX_TABLE_BYTES
        tethered += min(MAX_TABLE_BYTES, 3 * steps * (V + 1) ** 2) + 12 * V * V
        tethered += BEAM_WIDTH * (2 * V + 100 * 81 + 12 * steps)
    return 4 * V * V + 8 * DISTANCE_BLOCK + 16 * n * V + 96 * steps * n * n + tethered


class Sweep(object):
    """A sweep order: ``phi`` (position along the sweep axis, in cells) and ``lam`` (across it)."""

    def __init__(self, name, phi, lam):
        self.name = name
        self.phi = np.asarray(phi, dtype=np.float64)
        self.lam = np.asarray(lam, dtype=np.float64)


class FleetPlanner(object):
    def __init__(self, problem, config):
        self.problem = problem
        self.config = config
        self.n = problem.n_agents
        self.V = problem.V
        self.codes = move_codes(config.num_directions, with_stay=False)
        self.nb = problem.neighbour_array
        self.rule = problem.rule
        self.transition = problem.transition
        self.dist = None  # grid distances over the reachable viewpoints, computed by plan()
        self.link = problem.link
        self.link_rows = [row.tobytes() for row in problem.link.view(np.uint8)]
        self.station = problem.station_ok  # any drone's (the trees' and hop levels' table)
        self.station_rows = [problem.station_by_agent[:, a].tobytes() for a in range(problem.station_by_agent.shape[1])]
        index = problem.grid.index_of
        self.cross = {}
        for c, (i, j) in enumerate(problem.cells):
            for code, (di, dj) in ((4, (1, 1)), (5, (1, -1)), (6, (-1, -1)), (7, (-1, 1))):
                q = self.nb[c, code]
                a, b = index.get((i + di, j)), index.get((i, j + dj))
                if q >= 0 and a is not None and b is not None:
                    self.cross[(c, int(q))] = (a, b)
        self.xy = problem.xy
        self.ij = problem.ij
        self.range2 = (problem.agent_range + EPS) ** 2  # drone-drone, horizontal (altitude stagger margin)
        self.station_range2 = (self.rule.range + EPS) ** 2
        self.work = {'variants': 0, 'steps_simulated': 0, 'improved_poses': 0}
        self.stopped_on_time = False

    def _distances(self, reachable):
        """Grid move counts between the reachable viewpoints, moving over reachable viewpoints only (int16, FAR
        otherwise and for the other viewpoints), computed by blocks of rows."""
        V, nb = self.V, self.nb
        cells = np.nonzero(reachable)[0]
        compact = np.full(V, -1, dtype=np.int64)
        compact[cells] = np.arange(len(cells))
        rows, cols = [], []
        for c in cells:
            for code in self.codes:
                q = nb[c, code]
                if q >= 0 and reachable[q]:
                    rows.append(compact[c])
                    cols.append(compact[q])
        R = len(cells)
        graph = csr_matrix((np.ones(len(rows)), (rows, cols)), shape=(R, R))
        dist = np.full((V, V), FAR, dtype=np.int16)
        block = max(1, DISTANCE_BLOCK // max(1, R))
        for s in range(0, R, block):
            part = shortest_path(graph, method='D', unweighted=True, directed=False,
                                 indices=np.arange(s, min(R, s + block)))
            part[~np.isfinite(part)] = FAR
            dist[np.ix_(cells[s:s + block], cells)] = np.minimum(part, FAR).astype(np.int16)
        return dist

    # -- the mesh rule on one joint step, as bit masks of links (python: small fleets, many candidates) ------
    def joint_ok(self, P, Q):
        """Does the joint step P -> Q obey the mesh rule at Q and, with the transition check, on the way?"""
        rows = [self._row(a, Q[a], P, Q) for a in range(len(Q))]
        return self._holds([r[0] for r in rows], [r[1] for r in rows])

    def _station_point(self, m, a):
        """Station link of drone a at the point m."""
        sx, sy = self.rule.station
        d2 = (m[0] - sx) ** 2 + (m[1] - sy) ** 2
        if not self.rule.ground:
            d2 += self.problem.station_heights[a] ** 2
        if self.rule.mode == 'original':
            return d2 < self.rule.range ** 2
        return d2 <= self.station_range2

    def _mid(self, p, q):
        """Where a drone moving p -> q is when the straight moves end (synchronous model)."""
        if p != q:
            di, dj = abs(self.ij[q][0] - self.ij[p][0]), abs(self.ij[q][1] - self.ij[p][1])
            if di == 1 and dj == 1:
                f = 1.0 / math.sqrt(2.0)
                return (self.xy[p][0] + f * (self.xy[q][0] - self.xy[p][0]),
                        self.xy[p][1] + f * (self.xy[q][1] - self.xy[p][1])), True
        return self.xy[q], False

    def _row(self, a, qa, P, Q):
        """(bit mask of the drones linked to drone a during its move P[a] -> qa, the others moving P -> Q,
        station link of a)."""
        L = self.link_rows
        st = self.station_rows[a]
        model = self.transition
        pa = P[a]
        La, Lp = L[qa], L[pa]
        mask = 0
        if model == 'poses':
            for b in range(len(Q)):
                if b != a and La[Q[b]]:
                    mask |= 1 << b
            return mask, bool(st[qa])
        if model == 'any_timing':
            for b in range(len(Q)):
                qb, pb = Q[b], P[b]
                if b != a and La[qb] and Lp[pb] and (Lp[qb] or pa == qb) and (La[pb] or qa == pb):
                    mask |= 1 << b
            return mask, bool(st[qa] and st[pa])
        ma, diag_a = self._mid(pa, qa)
        for b in range(len(Q)):
            qb, pb = Q[b], P[b]
            if b == a or not (La[qb] and Lp[pb]):
                continue
            mb, diag_b = self._mid(pb, qb)
            if (diag_a or diag_b) and (ma[0] - mb[0]) ** 2 + (ma[1] - mb[1]) ** 2 > self.range2:
                continue
            mask |= 1 << b
        station = bool(st[qa] and st[pa]) and (not diag_a or self._station_point(ma, a))
        return mask, station

    def _holds(self, masks, station):
        """The mesh rule on bit-mask links."""
        n = len(masks)
        mode = self.rule.mode
        if mode == 'original':
            return any(station)
        if mode == 'pairwise':
            full = (1 << n) - 1
            return any(station) and all((masks[a] | (1 << a)) == full for a in range(n))
        reached = 0
        for a in range(n):
            if station[a]:
                reached |= 1 << a
        frontier = reached
        while frontier:
            grown = 0
            while frontier:
                low = frontier & -frontier
                grown |= masks[low.bit_length() - 1]
                frontier ^= low
            frontier = grown & ~reached
            reached |= frontier
        return reached == (1 << n) - 1

    # -- planning -------------------------------------------------------------------------------------------
    def plan(self, start, reachable, deadline=None):
        """Cell paths (one list per drone) covering ``reachable`` as far as the variants manage."""
        self.dist = self._distances(reachable)
        self.base_tree = self.hop_tree(reachable)
        total = int(reachable.sum())
        schedule = self.parking_schedule(reachable)
        best = runner_up = None
        for name, run in self.variants(start, reachable, schedule):
            if best is not None and deadline is not None and time.monotonic() > deadline:
                self.stopped_on_time = True
                break
            bound = best[0][1] if best is not None and best[0][0] == -total else None
            # the first variant always runs to its end: the time limit only saves the others
            paths = run(deadline if best else None, bound)
            self.work['variants'] += 1
            if paths is None:
                continue
            covered = len(set(c for p in paths for c in p if reachable[c]))
            score = (-covered, sum(len(p) for p in paths))
            if best is None or score < best[0]:
                runner_up, best = best, (score, paths, name)
            elif runner_up is None or score < runner_up[0]:
                runner_up = (score, paths, name)
        # the improvement pass may change the order of the two best plans: improve both
        final = None
        for candidate in (best, runner_up):
            if candidate is None or candidate[0][0] != best[0][0]:
                continue
            if final is not None and deadline is not None and time.monotonic() > deadline:
                break
            paths = improve(self, candidate[1], deadline)
            poses = sum(len(p) for p in paths)
            if final is None or poses < final[0]:
                final = (poses, paths, candidate[2], candidate[0][1] - poses)
        self.work['variant'] = final[2]
        self.work['improved_poses'] = final[3]
        if deadline is not None and time.monotonic() > deadline:
            self.stopped_on_time = True
        return final[1]

    def variants(self, start, reachable, schedule):
        """(name, run(deadline, bound) -> cell paths or None) of every variant tried, in order: the chain sweeps
        (:mod:`.chain`, 3 drones, rule connected) and the tethered sweeps (:mod:`.tether`) for small fleets short
        of relays (first: their plans bound the others early), then the greedy with each sweep and weighting, with
        the parking schedule too when there is one."""
        out = []
        if schedule and self.n == 3 and self.rule.mode == 'connected':
            from .chain import CHAIN_VARIANTS, ChainPlanner
            chain = ChainPlanner(self)
            checker = PlanChecker(self)
            level = self.base_tree[0]

            def chained(deadline, bound, c1, c2, park_ratio, slack, search):
                paths = chain.simulate(start, reachable, level, c1, c2, park_ratio, slack, search)
                return paths if paths is not None and checker.valid(*checker.pack(paths)) else None

            for c1, c2 in chain.candidates(level):
                for label, park_ratio, slack, search in CHAIN_VARIANTS:
                    out.append(('tether-chain-%s' % label,
                                lambda deadline, bound, a=c1, b=c2, r=park_ratio, s=slack, f=search:
                                chained(deadline, bound, a, b, r, s, f)))
        if schedule and self.n <= MAX_TETHERED:
            from .tether import TETHER_VARIANTS, TetherPlanner
            tether = TetherPlanner(self)
            checker = PlanChecker(self)

            def tethered(deadline, bound, sweep, order_weight):
                paths = tether.simulate(start, reachable, schedule, sweep, order_weight, bound)
                return paths if checker.valid(*checker.pack(paths)) else None  # kept only when valid

            for sweep in self.sweeps(reachable):
                for label, order_weight in TETHER_VARIANTS:
                    out.append(('%s/tether-%s' % (sweep.name, label),
                                lambda deadline, bound, s=sweep, w=order_weight: tethered(deadline, bound, s, w)))
        for phases in ([None, schedule] if schedule else [None]):
            for sweep in self.sweeps(reachable):
                for weighting in WEIGHTINGS:
                    name = '%s/%s%s' % (sweep.name, weighting[0], '/parked' if phases else '')
                    out.append((name, lambda deadline, bound, s=sweep, w=weighting, p=phases: self.simulate(
                        start, reachable, s, w, deadline, bound, p)))
        return out

    def sweeps(self, reachable):
        """Sweep axes that start on the station's side: along x and along y, lanes ordered from the station."""
        i = self.ij[:, 0].astype(np.float64)
        j = self.ij[:, 1].astype(np.float64)
        cells = np.nonzero(reachable)[0]
        if len(cells) == 0:
            return [Sweep('x', i, j)]
        sx, sy = self.rule.station
        size = self.problem.grid.cell_size
        ox, oy = self.problem.grid.origin
        si, sj = (sx - ox) / size - 0.5, (sy - oy) / size - 0.5
        out = []
        for name, along, across, s_along, s_across in (('x', i, j, si, sj), ('y', j, i, sj, si)):
            lo, hi = along[cells].min(), along[cells].max()
            forward = abs(s_along - lo) <= abs(s_along - hi)
            phi = along - lo if forward else hi - along
            lo2, hi2 = across[cells].min(), across[cells].max()
            upward = abs(s_across - lo2) <= abs(s_across - hi2)
            lam = across if upward else -across
            out.append(Sweep(name if forward else '-' + name, phi, lam))
        return out

    def simulate(self, start, reachable, sweep, weighting, deadline=None, bound=None, phases=None):
        """One greedy run; returns the cell paths (each ends at its drone's last move). With ``bound``, the run
        stops once its poses reach it (it cannot beat the plan that set the bound). With ``phases`` (see
        :meth:`parking_schedule`) the viewpoints of the current phase come first, and at its end the drone
        nearest to the phase's spot flies there and stays for good."""
        _name, beta, gamma, rho, lane, support, activation = weighting
        self.hop_level, self.hop_parent = self.base_tree
        n = self.n
        dist = self.dist
        phi, lam = sweep.phi, sweep.lam
        cells = np.nonzero(reachable)[0]
        lo, hi = lam[cells].min(), lam[cells].max()
        width = (hi - lo + 1.0) / n
        ranks = sorted(range(n), key=lambda a: (lam[start[a]], phi[start[a]]))
        centre = np.zeros(n)
        for k, a in enumerate(ranks):
            centre[a] = lo + (k + 0.5) * width
        todo = reachable.copy()
        P = list(start)
        todo[P] = False
        frames = [list(P)]
        banned = {}
        blocked_on = [None] * n
        blocked_for = [0] * n
        stall = 0
        chain = None
        progress = 0
        last = [0] * n
        parked = set()
        phase, parker = 0, None
        for step in range(4 * self.V + 50):
            if not todo.any():
                break
            if phases is not None:
                while phase < len(phases) - 1 and parker is None and not (todo & phases[phase][0]).any():
                    spot = phases[phase][1]
                    free = [a for a in range(n) if a not in parked]
                    parker = min(free, key=lambda a: (dist[P[a], spot], a))
                if parker is not None and P[parker] == phases[phase][1]:
                    parked.add(parker)
                    parker, phase = None, phase + 1
                    chain = None
                    self._anchored_tree(reachable, [P[a] for a in parked])
            if deadline is not None and step % 16 == 0 and time.monotonic() > deadline:
                break
            F = np.nonzero(todo)[0]
            cost = dist[np.ix_(P, F)].astype(np.float64)
            cost += beta * (phi[F] - phi[F].min())[None, :]
            if lane:
                cost += (lane / width) * np.abs(lam[F][None, :] - centre[:, None])
            if support:
                linked = self.link[np.ix_(P, F)]
                others_linked = linked.sum(axis=0)[None, :] - linked > 0
                cost[~(self.station[F][None, :] | others_linked)] += support
            if activation:
                # a drone that has hovered for w indices adds w poses to its path if it moves again
                idle = np.array([len(frames) - 1 - last[a] for a in range(n)], dtype=np.float64)
                cost += activation * idle[:, None]
            for (a, c), until in list(banned.items()):
                if until < step:
                    del banned[(a, c)]
                elif todo[c]:
                    cost[a, np.searchsorted(F, c)] += 1000.0
            if phases is not None:
                cost[:, ~phases[phase][0][F]] += 500.0  # the current phase's viewpoints first
                cost[list(parked)] = np.inf
            if chain is not None and (not todo[chain[0]] or step > chain[2]):
                chain = None
            fixed = dict(chain[1]) if chain is not None else {}
            if parker is not None:
                fixed = {a: c for a, c in fixed.items() if a != parker and c != phases[phase][1]}
                fixed[parker] = int(phases[phase][1])
            goals = self._assign(cost, F, gamma, rho, fixed, skip=parked)
            cands, current = self._candidates(P, goals, todo)
            Q, rejected = self._joint_step(P, cands, current)
            for a in range(n):
                wanted = bool(cands[a]) and cands[a][0][0] < current[a]
                if wanted and Q[a] == P[a] and rejected[a]:
                    blocked_for[a] = blocked_for[a] + 1 if blocked_on[a] == goals[a] else 1
                    blocked_on[a] = goals[a]
                    if chain is None and blocked_for[a] >= 2 and step - progress >= CHAIN_AFTER:
                        chain = self._chain_to(goals[a], a, P, step, parked)
                    elif blocked_for[a] >= BLOCKED_LIMIT:
                        banned[(a, goals[a])] = step + BAN
                        blocked_for[a] = 0
                else:
                    blocked_for[a] = 0
            if Q == P:
                stall += 1
                if stall > STALL_LIMIT:
                    break
                continue
            stall = 0
            if todo[Q].any():
                progress = step
            todo[Q] = False
            for a in range(n):
                if Q[a] != P[a]:
                    last[a] = len(frames)
            P = Q
            frames.append(list(P))
            if bound is not None and sum(last) + n + int(todo.sum()) >= bound:
                break  # cannot beat the best plan so far: each viewpoint left needs a pose more
        self.work['steps_simulated'] += len(frames)
        return paths_from_frames(frames)

    def _chain_to(self, goal, tip, P, step, skip=()):
        """A chain for a goal a drone is held back from: the cells of a shortest hop path from the station to the
        goal, given to the drones that reach them soonest. (goal, {drone: cell}, last index it is tried)."""
        slots = []
        c = self.hop_parent[goal]
        while c >= 0:
            slots.append(int(c))
            c = self.hop_parent[c]
        free = [a for a in range(self.n) if a not in skip]
        if not slots or len(slots) >= len(free):
            return None
        targets = [int(goal)] + slots
        cost = self.dist[np.ix_([P[a] for a in free], targets)].astype(np.float64)
        rows, cols = linear_sum_assignment(cost)
        fixed = {free[r]: targets[k] for r, k in zip(rows, cols)}
        return (int(goal), fixed, step + 3 * int(cost[rows, cols].max()) + 10)

    def reach_with(self, anchors, m):
        """Cells a drone can occupy when m drones are free and drones stay for good at ``anchors``."""
        cur = self.station.copy()
        if len(anchors):
            cur |= self.link[list(anchors)].any(axis=0)
        reach = cur.copy()
        for _ in range(m - 1):
            cur = self.link[cur].any(axis=0) & ~reach
            if not cur.any():
                break
            reach |= cur
        return reach

    def parking_schedule(self, reachable):
        """Phases for a fleet short of relays: [(viewpoints of the phase, spot where a drone stays at its end)];
        spot k is the one (of up to 120 candidates evenly spread, 40 beyond 500 reachable viewpoints) from which
        the n - k drones still free reach the most, the viewpoints that only more drones reach go first. None
        when n - 1 drones reach every viewpoint (relays are not short) or beyond SCHEDULE_VIEWPOINTS reachable
        viewpoints (too slow to choose)."""
        n = self.n
        candidates = 120 if reachable.sum() <= 500 else 40
        if n < 2 or reachable.sum() > SCHEDULE_VIEWPOINTS or not (reachable & ~self.reach_with([], n - 1)).any():
            return None
        anchors, phases = [], []
        before = reachable.copy()
        for k in range(1, n):
            base = self.station | (self.link[anchors].any(axis=0) if anchors else False)
            cand = np.nonzero(base & reachable)[0]
            cand = [int(c) for c in cand if c not in anchors]
            if not cand:
                break
            if len(cand) > candidates:
                cand = cand[::int(math.ceil(len(cand) / float(candidates)))]
            best = None
            for c in cand:
                r = self.reach_with(anchors + [c], n - k) & reachable
                if best is None or r.sum() > best[0]:
                    best = (int(r.sum()), c, r)
            phases.append((before & ~best[2], best[1]))
            anchors.append(best[1])
            before = best[2]
        phases.append((before, None))
        return phases

    def _anchored_tree(self, reachable, anchors):
        """Hop tree for the relay chains, from the station and the parked drones."""
        self.hop_level, self.hop_parent = self.hop_tree(reachable, anchors)

    def hop_tree(self, reachable, anchors=()):
        """Hop level of each cell from the station over the links, and a parent one hop nearer (-1 at hop 1):
        the linked cell of the level below nearest to the station."""
        level = np.zeros(self.V, dtype=np.int64)
        parent = np.full(self.V, -1, dtype=np.int64)
        cur = self.station.copy()
        if len(anchors):
            cur |= self.link[list(anchors)].any(axis=0)
        cur &= reachable
        level[cur] = 1
        seen = cur.copy()
        h = 1
        sx, sy = self.rule.station
        ds = np.hypot(self.xy[:, 0] - sx, self.xy[:, 1] - sy)
        while cur.any():
            h += 1
            below = np.nonzero(cur)[0]
            nxt = self.link[cur].any(axis=0) & reachable & ~seen
            for c in np.nonzero(nxt)[0]:
                cand = below[self.link[c, below]]
                parent[c] = cand[np.argmin(ds[cand])]
            level[nxt] = h
            seen |= nxt
            cur = nxt
        return level, parent

    def _assign(self, cost, F, gamma, rho, fixed=None, skip=()):
        """One goal per drone, cheapest pair first; each goal makes the cells around it dearer for the rest.
        Drones in ``skip`` (parked for good) get none."""
        n = cost.shape[0]
        goals = [None] * n
        spread = np.zeros(cost.shape[1])
        left = [a for a in range(n) if a not in skip]
        for a, g in (fixed or {}).items():
            if a in skip:
                continue
            goals[a] = g
            left.remove(a)
            spread += gamma * np.maximum(0, rho - self.dist[g, F])
        while left:
            sub = cost[left] + spread[None, :]
            k = np.unravel_index(np.argmin(sub), sub.shape)
            a = left[k[0]]
            g = int(F[k[1]])
            goals[a] = g
            spread += gamma * np.maximum(0, rho - self.dist[g, F])
            left.remove(a)
        return goals

    def _candidates(self, P, goals, todo):
        cands, current = [], []
        dist = self.dist
        for a in range(len(P)):
            p, g = P[a], goals[a]
            options = []
            if g is None:
                cands.append(options)
                current.append(0.0)
                continue
            for code in self.codes:
                q = int(self.nb[p, code])
                if q >= 0:
                    options.append((float(dist[q, g]) - (FRESH_BONUS if todo[q] else 0.0), q))
            options.sort()
            cands.append(options)
            current.append(float(dist[p, g]) - 0.1)
        return cands, current

    def _joint_step(self, P, cands, current):
        """The better of the two orders (the second only when the first left some drone short of its best)."""
        Q, gain, rejected, short = self._ascent(P, cands, current, False)
        if short:
            other = self._ascent(P, cands, current, True)
            if other[1] > gain:
                Q, gain, rejected, short = other
        return Q, rejected

    def _ascent(self, P, cands, current, reverse):
        """From "all hover", each drone in turn takes its best improving move that keeps the step valid; a
        second pass gives the drones held back another chance after the others' moves."""
        n = len(P)
        Q = list(P)
        cur = list(current)
        rejected = [False] * n
        order = list(range(n))[::-1] if reverse else list(range(n))
        gain = 0.0
        pending = order
        rows = [self._row(a, P[a], P, Q) for a in range(n)]
        masks = [r[0] for r in rows]
        station = [r[1] for r in rows]
        start_of = {c: a for a, c in enumerate(P)}
        target_of = dict(start_of)
        for _pass in range(2):
            again = []
            for a in pending:
                for score, q in cands[a]:
                    if score >= cur[a]:
                        break
                    # no shared cell, swap or crossing with the others' moves so far (O(1) look-ups)
                    b = target_of.get(q)
                    if b is not None and b != a:
                        continue
                    b = start_of.get(q)
                    if b is not None and b != a and Q[b] == P[a]:
                        continue
                    pair = self.cross.get((P[a], q))
                    if pair is not None:
                        b = start_of.get(pair[0])
                        if b is not None and Q[b] == pair[1]:
                            continue
                        b = start_of.get(pair[1])
                        if b is not None and Q[b] == pair[0]:
                            continue
                    mask, st = self._row(a, q, P, Q)
                    trial = list(masks)
                    bit = 1 << a
                    for b in range(n):
                        if b != a:
                            trial[b] = (trial[b] | bit) if mask >> b & 1 else (trial[b] & ~bit)
                    trial[a] = mask
                    st_trial = list(station)
                    st_trial[a] = st
                    if self._holds(trial, st_trial):
                        del target_of[Q[a]]
                        Q[a] = q
                        target_of[q] = a
                        masks, station = trial, st_trial
                        gain += cur[a] - score
                        cur[a] = score
                        break
                    rejected[a] = True
                if cands[a] and cur[a] > cands[a][0][0]:
                    again.append(a)
            if not again or len(again) == len(pending) and _pass == 0 and gain == 0.0:
                pending = again
                break
            pending = again
        return Q, gain, rejected, bool(pending)


def paths_from_frames(frames):
    """Per drone, its cells at every index up to its last move (it hovers there for free afterwards)."""
    n = len(frames[0])
    paths = []
    for a in range(n):
        seq = [f[a] for f in frames]
        last = 0
        for k in range(1, len(seq)):
            if seq[k] != seq[k - 1]:
                last = k
        paths.append(seq[:last + 1])
    return paths


class PlanChecker(object):
    """Every constraint of a whole plan at once (numpy over indices x drones x drones). Paths are held as an
    (n, T) array, each row padded with its last cell, and their lengths."""

    def __init__(self, planner):
        self.problem = planner.problem
        nb = planner.nb
        V = planner.V
        self.ij = planner.ij
        allowed = np.zeros(9, dtype=bool)
        allowed[list(planner.codes)] = True
        allowed[8] = True
        self.allowed = allowed
        # move code from (di + 1, dj + 1)
        self.code_table = np.full((3, 3), -1, dtype=np.int64)
        for code, (di, dj) in enumerate(((0, 1), (0, -1), (1, 0), (-1, 0), (1, 1), (1, -1), (-1, -1), (-1, 1),
                                          (0, 0))):
            self.code_table[di + 1, dj + 1] = code
        self.nb = np.concatenate([nb, np.full((1, 9), -1, dtype=nb.dtype)])
        self.other1 = np.full((V, 9), -2, dtype=np.int64)
        self.other2 = np.full((V, 9), -2, dtype=np.int64)
        for (c, q), (x, y) in planner.cross.items():
            code = int(np.nonzero(nb[c] == q)[0][0])
            self.other1[c, code], self.other2[c, code] = x, y

    @staticmethod
    def pack(paths):
        T = max(len(p) for p in paths)
        pad = np.array([list(p) + [p[-1]] * (T - len(p)) for p in paths], dtype=np.int64)
        return pad, np.array([len(p) for p in paths], dtype=np.int64)

    def adjacent(self, c, d):
        di, dj = self.ij[d] - self.ij[c]
        if abs(di) > 1 or abs(dj) > 1:
            return False
        code = self.code_table[di + 1, dj + 1]
        return bool(self.allowed[code] and self.nb[c, code] == d)

    def valid(self, pad, lengths, start=1, stop=None):
        """Are the indices from ``start`` (to ``stop``) valid (the earlier ones are taken as checked)?"""
        T = int(lengths.max())
        start = max(1, start)
        stop = T if stop is None else min(T, stop)
        if stop <= start:
            return True
        F = pad[:, start - 1:stop].T
        Q, P = F[1:], F[:-1]
        srt = np.sort(Q, axis=1)
        if (srt[:, 1:] == srt[:, :-1]).any():
            return False
        moved = P != Q
        active = lengths[None, :] > np.arange(start, stop)[:, None]
        if (~(moved & active).any(axis=1) & active.any(axis=1)).any():
            return False
        d = self.ij[Q] - self.ij[P]
        if (np.abs(d) > 1).any():
            return False
        codes = self.code_table[d[..., 0] + 1, d[..., 1] + 1]
        if not self.allowed[codes].all() or (self.nb[P, codes] != Q).any():
            return False
        if ((Q[:, :, None] == P[:, None, :]) & (Q[:, None, :] == P[:, :, None]) & moved[:, :, None]).any():
            return False
        diag = (codes >= 4) & (codes <= 7)
        if diag.any():
            o1, o2 = self.other1[P, codes], self.other2[P, codes]
            cross = (((o1[:, :, None] == P[:, None, :]) & (o2[:, :, None] == Q[:, None, :])) |
                     ((o2[:, :, None] == P[:, None, :]) & (o1[:, :, None] == Q[:, None, :])))
            if (cross & diag[:, :, None] & diag[:, None, :]).any():
                return False
        return bool(self.problem.steps_ok(P, Q).all())


def _step_ok(planner, pad, lengths, k):
    """Index k of the padded plan (from index k - 1): distinct cells, moves, swaps, crossings, the mesh rule."""
    T = int(lengths.max())
    if k >= T:
        return True
    P = [int(x) for x in pad[:, k - 1]]
    Q = [int(x) for x in pad[:, k]]
    if len(set(Q)) < len(Q):
        return False
    n = len(Q)
    if not any(P[a] != Q[a] for a in range(n) if lengths[a] > k) and any(lengths[a] > k for a in range(n)):
        return False
    if swaps_or_crosses(planner.cross, P, Q):
        return False
    return planner.joint_ok(P, Q)


def swaps_or_crosses(cross, P, Q):
    """Whether two of the moves P[a] -> Q[a] (P distinct cells) swap cells or cross diagonally (``cross``: the
    planner's {diagonal move: the move crossing it})."""
    start_of = {c: a for a, c in enumerate(P)}
    for a in range(len(P)):
        p, q = P[a], Q[a]
        if p == q:
            continue
        b = start_of.get(q)
        if b is not None and Q[b] == p:
            return True
        pair = cross.get((p, q))
        if pair is not None:
            for x, y in (pair, pair[::-1]):
                b = start_of.get(x)
                if b is not None and Q[b] == y:
                    return True
    return False


def improve(planner, paths, deadline=None):
    """Delete waits and revisits (the drone's later poses move one index earlier) while the plan stays valid
    and covers as much; until nothing changes or ``deadline``."""
    checker = PlanChecker(planner)
    pad, lengths = checker.pack(paths)
    if not checker.valid(pad, lengths):
        return [list(p) for p in paths]
    n = len(paths)
    counts = np.zeros(planner.V, dtype=np.int64)
    for a in range(n):
        np.add.at(counts, pad[a, :lengths[a]], 1)
    changed = True
    passes = 0
    while changed and passes < IMPROVE_PASSES:
        changed = False
        passes += 1
        for a in range(n):
            k = 1
            while k < lengths[a]:
                if deadline is not None and time.monotonic() > deadline:
                    return [pad[b, :lengths[b]].tolist() for b in range(n)]
                row = pad[a]
                cell = row[k]
                last = k + 1 >= lengths[a]
                joins = last or row[k + 1] == row[k - 1] or checker.adjacent(row[k - 1], row[k + 1])
                if counts[cell] > 1 and joins:
                    saved = row[k:].copy()
                    row[k:-1] = saved[1:]
                    lengths[a] -= 1
                    row[lengths[a] - 1:] = row[lengths[a] - 1]  # the new end, hovered at from then on
                    # the index of the deletion first, in python, then the rest with numpy
                    if _step_ok(planner, pad, lengths, k) and checker.valid(pad, lengths, k + 1):
                        counts[cell] -= 1
                        changed = True
                        continue
                    row[k:] = saved
                    lengths[a] += 1
                    if row[k] == row[k - 1]:  # the rest of this hover would fail alike: skip it
                        while k + 1 < lengths[a] and row[k + 1] == row[k]:
                            k += 1
                k += 1
    return [pad[b, :lengths[b]].tolist() for b in range(n)]
