"""The search problem shared by the planners: viewpoint cells, moves, and the mesh and motion constraints.

Cells are the viewpoints of a :class:`~pegasus_ros.planning.geometry.Grid`, numbered 0..V-1. Move codes are the
original's, as (di, dj) on the cell index (i along x, j along y): 0 (0,+1), 1 (0,-1), 2 (+1,0), 3 (-1,0),
4 (+1,+1), 5 (+1,-1), 6 (-1,-1), 7 (-1,+1), 8 (0,0) = stay. Codes 0-3 are straight, 4-7 diagonal.

Mesh rules (``mesh_constraint``), with d the mesh range:
- ``connected``: the graph of agents and station is connected; an edge joins two agents at most d apart and
  an agent and the station at most d apart (``station_distance`` 3d: drone at hover height, station on the
  ground; ground: horizontal distance);
- ``pairwise``: every two agents at most d apart and some agent at most d from the station;
- ``original``: some agent strictly closer than d to the station (the original code with several agents).

Altitude stagger (``altitude_step``, pegasus_controller's): agent i flies at agents_hover_height +
altitude_step * i. ``check_plan`` checks every agent at its own height. The planners' drone-drone link table is
per cell, not per pair of drones, so it uses a margin valid for any assignment of drones to cells: a link within
the horizontal range sqrt(d^2 - ((n - 1) step)^2) (the largest height difference between two of n drones).
Station links (``station_by_agent``, V x n) are either from the highest drone's height for every drone (the
margin, ``per_drone_station`` False) or from each drone's own height (True); ``station_ok``, the cell table the
planners' trees, hop levels and reachability read, is then the union (the lowest drone's), an optimistic
superset, and the checks of joint steps (``steps_ok``, ``mesh_ok``) take each drone's own column.
altitude_step 0: every drone at one height.

Between two lockstep indices the drones fly straight from their k-th to their (k+1)-th pose. Whether the rule
must also hold on the way (``transition_check``):
- ``poses``: only at the lockstep poses (the thesis and the original);
- ``any_timing``: whatever the speeds and the moments each drone starts and arrives. The distance between two
  points moving along straight segments is a convex function of their two progress parameters, so its largest
  value is at a combination of end points: a link holds on the way when all four end-point combinations are in
  range, a station link when both end points are; the rule is checked on these links;
- ``synchronous``: the drones start together (the controller's lockstep) and fly at one speed, so a straight
  move ends before a diagonal one. Between consecutive arrival times every drone moves along a straight line
  (or hovers), so a link that holds at both ends of such an interval holds throughout it; the rule is checked
  on the links holding at both ends of every interval (the planners use the links holding at all the arrival
  times, a stronger condition).
"""
import itertools
import math

import numpy as np

from .geometry import segments_conflict

MOVES = ((0, 1), (0, -1), (1, 0), (-1, 0), (1, 1), (1, -1), (-1, -1), (-1, 1), (0, 0))
LINK_BLOCK = 1000000  # cell pairs per block when the link matrix is computed
STAY = 8
EPS = 1e-9


def move_codes(num_directions, with_stay=True):
    """Move codes allowed: all nine, or the four straight moves (plus stay when ``with_stay``)."""
    if num_directions == 9:
        return list(range(9))
    return [0, 1, 2, 3] + ([STAY] if with_stay else [])


class MeshRule(object):
    """The mesh constraint on positions in metres (no grid needed): used by the checker and the planners."""

    def __init__(self, config):
        self.mode = config.mesh_constraint
        self.range = float(config.mesh_distance)
        self.height = float(config.agents_hover_height)
        self.station = tuple(config.control_station_position)
        self.ground = config.station_distance == 'ground'
        self.altitude_step = float(getattr(config, 'altitude_step', 0.0))
        self.agents = list(getattr(config, 'agents', []))

    def flight_height(self, index, z=None):
        """The height agent ``index`` flies a pose of height ``z`` (default: the hover height) at."""
        return (self.height if z is None else z) + self.altitude_step * index

    def top_height(self, n):
        """The highest of ``n`` staggered drones' heights (what the planners' station links assume)."""
        return self.flight_height(max(0, n - 1))

    def planning_range(self, n):
        """Horizontal range within which any two of ``n`` staggered drones are in range (the planners')."""
        rise = self.altitude_step * max(0, n - 1)
        return math.sqrt(max(0.0, self.range * self.range - rise * rise))

    def station_distance(self, x, y, z=None):
        dx, dy = x - self.station[0], y - self.station[1]
        if self.ground:
            return math.hypot(dx, dy)
        z = self.height if z is None else z
        return math.sqrt(dx * dx + dy * dy + z * z)

    def station_link(self, x, y, z=None):
        d = self.station_distance(x, y, z)
        if self.mode == 'original':
            return d < self.range
        return d <= self.range + EPS

    def agent_link(self, a, b):
        return math.dist(a[:2], b[:2]) <= self.range + EPS if len(a) < 3 or len(b) < 3 else \
            math.dist(a[:3], b[:3]) <= self.range + EPS

    def _station_links(self, points):
        return [self.station_link(p[0], p[1], p[2] if len(p) > 2 else None) for p in points]

    def _agent_links(self, points):
        n = len(points)
        return [[a != b and self.agent_link(points[a], points[b]) for b in range(n)] for a in range(n)]

    def violation(self, points):
        """None if the agent positions ((x, y) or (x, y, z)) satisfy the rule, else the reason."""
        return self.rule_violation(self._station_links(points), self._agent_links(points), points)

    def rule_violation(self, station, links, points=None):
        """The rule on given station links (per agent) and agent links (matrix): None or the reason."""
        n = len(station)
        if self.mode == 'original':
            return None if any(station) else 'no agent strictly within %.1f m of the station' % self.range
        if self.mode == 'pairwise':
            for a, b in itertools.combinations(range(n), 2):
                if not links[a][b]:
                    if points is not None:
                        return 'agents %d and %d are %.1f m apart (range %.1f m)' % (
                            a, b, math.dist(points[a][:2], points[b][:2]), self.range)
                    return 'agents %d and %d out of range (%.1f m)' % (a, b, self.range)
            return None if any(station) else 'no agent within %.1f m of the station' % self.range
        reached = list(station)
        changed = True
        while changed:
            changed = False
            for a in range(n):
                if not reached[a] and any(reached[b] and links[a][b] for b in range(n)):
                    reached[a] = changed = True
        if all(reached):
            return None
        return 'agents %s are not connected to the station (range %.1f m)' % (
            [a for a in range(n) if not reached[a]], self.range)

    def transition_violation(self, before, after, model):
        """None if the rule holds while the agents fly straight from ``before`` to ``after`` (lists of
        (x, y, z)) under ``model`` (``any_timing`` or ``synchronous``), else the reason."""
        n = len(before)
        if model == 'any_timing':
            station = [s and t for s, t in zip(self._station_links(before), self._station_links(after))]
            links = [[a != b and all(self.agent_link(p, q) for p in (before[a], after[a])
                                     for q in (before[b], after[b])) for b in range(n)] for a in range(n)]
            reason = self.rule_violation(station, links)
            return None if reason is None else 'for any timing of the moves, %s' % reason
        if model != 'synchronous':
            return None
        lengths = [math.dist(p, q) for p, q in zip(before, after)]
        times = sorted(set([0.0] + [t for t in lengths if t > EPS]))

        def at(t):
            return [tuple(p[i] + (min(1.0, t / d) if d > EPS else 0.0) * (q[i] - p[i]) for i in range(3))
                    for p, q, d in zip(before, after, lengths)]

        for t0, t1 in zip(times, times[1:]):
            a0, a1 = at(t0), at(t1)
            station = [s and u for s, u in zip(self._station_links(a0), self._station_links(a1))]
            l0, l1 = self._agent_links(a0), self._agent_links(a1)
            links = [[l0[a][b] and l1[a][b] for b in range(n)] for a in range(n)]
            reason = self.rule_violation(station, links)
            if reason:
                return 'flying together at one speed, between %.0f %% and %.0f %% of the longest move, %s' % (
                    100.0 * t0 / times[-1], 100.0 * t1 / times[-1], reason)
        return None


class CoverageProblem(object):
    """Viewpoint cells of a grid with the move table and the mesh links precomputed."""

    def __init__(self, grid, config, per_drone_station=False):
        self.grid = grid
        self.config = config
        self.n_agents = len(config.agents)
        self.cells = list(grid.viewpoint_cells)
        self.V = len(self.cells)
        self.xy = np.array(grid.viewpoints, dtype=float).reshape(-1, 2)
        self.ij = np.array(self.cells, dtype=int).reshape(-1, 2)
        self.rule = MeshRule(config)
        index = grid.index_of
        # neighbour[c][code]: the cell reached from c with a move code, or -1
        self.neighbour = [[index.get((i + di, j + dj), -1) for di, dj in MOVES] for i, j in self.cells]
        self.neighbour_array = np.array(self.neighbour, dtype=np.int64).reshape(-1, 9)
        # the altitude stagger (module docstring): drone-drone links for any two drones on any cells, station
        # links from the highest drone's height or from each drone's own
        n = max(1, self.n_agents)
        self.agent_range = self.rule.planning_range(self.n_agents)
        if per_drone_station and self.rule.altitude_step > 0 and n > 1:
            self.station_heights = np.array([self.rule.flight_height(a) for a in range(n)], dtype=float)
        else:
            self.station_heights = np.full(n, self.rule.top_height(self.n_agents), dtype=float)
        columns = {}
        for h in self.station_heights:
            if h not in columns:
                columns[h] = np.array([self.rule.station_link(x, y, h) for x, y in self.xy], dtype=bool)
        self.station_by_agent = np.stack([columns[h] for h in self.station_heights], axis=1).reshape(self.V, n)
        self.station_ok = self.station_by_agent.any(axis=1)
        # V x V booleans, computed in row blocks so that no V x V float array is ever allocated
        self.link = np.zeros((self.V, self.V), dtype=bool)
        block = max(1, LINK_BLOCK // max(1, self.V))
        limit = (self.agent_range + EPS) ** 2
        for start in range(0, self.V, block):
            part = self.xy[start:start + block, None, :] - self.xy[None, :, :]
            self.link[start:start + block] = (part * part).sum(axis=2) <= limit
        np.fill_diagonal(self.link, False)
        self.transition = getattr(config, 'transition_check', 'poses')
        self.diagonal_fraction = 1.0 / math.sqrt(2.0)

    # -- the mesh rule on joint steps of many candidates at once ----------------------------------------------
    def steps_ok(self, P, Q):
        """Boolean per row of the (K, n) cell arrays: does the joint step P -> Q obey the mesh rule at Q and,
        with ``transition_check`` any_timing or synchronous, on the way (the planners' check)?"""
        P = np.asarray(P, dtype=np.int64)
        Q = np.asarray(Q, dtype=np.int64)
        link = self.link
        A = link[Q[:, :, None], Q[:, None, :]]
        s = self.agent_station(Q)
        model = self.transition
        if model in ('any_timing', 'synchronous'):
            A = A & link[P[:, :, None], P[:, None, :]]
            s = s & self.agent_station(P)
        if model == 'any_timing':
            # a drone may move into the cell another one leaves: distance 0 there is in range
            PQ = link[P[:, :, None], Q[:, None, :]] | (P[:, :, None] == Q[:, None, :])
            A = A & PQ & PQ.transpose(0, 2, 1)
        elif model == 'synchronous':
            d = np.abs(self.ij[Q] - self.ij[P])
            diagonal = (d[:, :, 0] == 1) & (d[:, :, 1] == 1)
            if diagonal.any():
                f = np.where(diagonal, self.diagonal_fraction, 1.0)[:, :, None]
                M = self.xy[P] + f * (self.xy[Q] - self.xy[P])
                gap = M[:, :, None, :] - M[:, None, :, :]
                A = A & ((gap * gap).sum(axis=3) <= (self.agent_range + EPS) ** 2)
                s = s & self._station_array(M)
        return self._rule_array(s, A)

    def agent_station(self, Q):
        """Station links of the (K, n) cell array ``Q`` whose column a is drone a's cell."""
        Q = np.asarray(Q, dtype=np.int64)
        return self.station_by_agent[Q, np.arange(Q.shape[-1])]

    def _station_array(self, M):
        """Station links of the (K, n, 2) points ``M``, drone a (column a) at its station height."""
        sx, sy = self.rule.station
        d2 = (M[..., 0] - sx) ** 2 + (M[..., 1] - sy) ** 2
        if not self.rule.ground:
            d2 = d2 + self.station_heights[:M.shape[-2]] ** 2
        if self.rule.mode == 'original':
            return d2 < self.rule.range ** 2
        return d2 <= (self.rule.range + EPS) ** 2

    def _rule_array(self, s, A):
        mode = self.rule.mode
        if mode == 'original':
            return s.any(axis=1)
        n = s.shape[1]
        if mode == 'pairwise':
            iu = np.triu_indices(n, 1)
            return s.any(axis=1) & A[:, iu[0], iu[1]].all(axis=1)
        reach = s.copy()
        for _ in range(n - 1):
            grown = reach | (A & reach[:, None, :]).any(axis=2)
            if (grown == reach).all():
                break
            reach = grown
        return reach.all(axis=1)

    # -- the mesh rule on cell indices -------------------------------------------------------------------
    def mesh_ok(self, positions):
        """The mesh rule with drone a (its place in ``positions``) on cell positions[a]."""
        mode = self.rule.mode
        linked = [bool(self.station_by_agent[p, a]) for a, p in enumerate(positions)]
        if mode == 'original':
            return any(linked)
        link = self.link
        if mode == 'pairwise':
            if not any(linked):
                return False
            n = len(positions)
            for a in range(n):
                for b in range(a + 1, n):
                    if not link[positions[a], positions[b]]:
                        return False
            return True
        reached = [p for p, ok in zip(positions, linked) if ok]
        if not reached:
            return False
        pending = [p for p, ok in zip(positions, linked) if not ok]
        while pending:
            grown = [p for p in pending if any(link[p, q] for q in reached)]
            if not grown:
                return False
            reached.extend(grown)
            pending = [p for p in pending if p not in grown]
        return True

    # -- which viewpoints a plan can reach at all ----------------------------------------------------------
    def reachable_cells(self):
        """Boolean array: cells some configuration of the agents on distinct cells, obeying the mesh rule, can
        occupy. A cell outside it can never be visited (an upper bound on what any plan covers)."""
        n, V = self.n_agents, self.V
        if V == 0:
            return np.zeros(0, dtype=bool)
        mode = self.rule.mode
        if n > V:
            return np.zeros(V, dtype=bool)
        if mode == 'original':
            if n == 1:
                return self.station_ok.copy()
            return np.ones(V, dtype=bool) if self.station_ok.any() else np.zeros(V, dtype=bool)
        if mode == 'connected':
            # hop count from the station over the link graph; a cell at hop h needs h agents in a chain, and the
            # other agents can hover next to the chain (the cells on a shortest chain are distinct)
            level = self.station_ok.copy()
            reached = level.copy()
            for _ in range(n - 1):
                level = self.link[level].any(axis=0) & ~reached
                reached |= level
            return reached
        # pairwise: a clique of n cells containing c with one station-linked member
        station, link = self.station_ok, self.link
        out = np.zeros(V, dtype=bool)
        if n == 1:
            return station.copy()
        for c in range(V):
            if station[c]:
                out[c] = self._has_clique(np.nonzero(link[c])[0], n - 1)
                continue
            seeds = np.nonzero(link[c] & station)[0]
            if seeds.size == 0:
                continue
            common = link[c][None, :] & link[seeds]  # cells linked to c and to a station-linked seed
            out[c] = any(self._has_clique(np.nonzero(row)[0], n - 2) for row in common)
        return out

    def _has_clique(self, pool, k, budget=None):
        """Is there a clique of k cells among ``pool``? Exact, with a budget of steps for k >= 3 past which the
        answer is yes (so reachability stays an upper bound of what plans can reach)."""
        if k <= 0:
            return True
        if k == 1:
            return len(pool) > 0
        if len(pool) < k:
            return False
        if k == 2:
            return bool(self.link[np.ix_(pool, pool)].any())
        budget = budget if budget is not None else [2000]
        for index, q in enumerate(pool):
            budget[0] -= 1
            if budget[0] < 0:
                return True
            rest = pool[index + 1:]
            rest = rest[self.link[q, rest]]
            if self._has_clique(rest, k - 1, budget):
                return True
        return False


def lockstep_positions(paths):
    """Per lockstep index k, each agent's k-th pose (a finished path stays at its last pose)."""
    agents = list(paths)
    length = max((len(paths[a]) for a in agents), default=0)
    return [[paths[a][min(k, len(paths[a]) - 1)] for a in agents] for k in range(length)]


def check_plan(paths, config, grid_size=None, viewpoints=None):
    """Every constraint at every lockstep index of ``paths`` (agent -> list of (x, y[, z, yaw])).

    Index k puts every agent at its k-th pose; an agent whose path has ended stays at its last pose. Agent i (its
    place in ``config.agents``, else in ``paths``) flies at the pose's height + ``altitude_step`` * i, as the
    controller flies it; the mesh links are checked at these heights. Checked:
    no two agents on one point, the mesh rule of ``config`` at every index and, with its ``transition_check``
    any_timing or synchronous, during every move from index k-1 to k (see the module docstring), no swaps and no
    crossing of two agents' moves between consecutive indices, at least one agent moving at each index, and with
    ``grid_size`` that every step is one allowed grid move (with ``viewpoints`` also that every pose is a
    viewpoint). Returns the list of violations found (empty: the plan is valid).
    """
    rule = MeshRule(config)
    agents = list(paths)
    problems = []
    if any(len(paths[a]) == 0 for a in agents):
        return ['agent %s has an empty path' % a for a in agents if len(paths[a]) == 0]
    frames = lockstep_positions(paths)
    order = [rule.agents.index(a) if a in rule.agents else i for i, a in enumerate(agents)]
    points_of = [[(float(p[0]), float(p[1]), rule.flight_height(order[a], float(p[2]) if len(p) > 2 else None))
                  for a, p in enumerate(frame)] for frame in frames]
    vp = None
    if viewpoints is not None:
        vp = np.asarray(viewpoints, dtype=float).reshape(-1, 2)
    for k, points in enumerate(points_of):
        for a, b in itertools.combinations(range(len(agents)), 2):
            if math.dist(points[a][:2], points[b][:2]) <= EPS:
                problems.append('index %d: %s and %s on the same point %s' % (k, agents[a], agents[b], points[a][:2]))
        reason = rule.violation(points)
        if reason:
            problems.append('index %d: mesh (%s): %s' % (k, rule.mode, reason))
        if vp is not None and len(vp):
            for a, p in enumerate(points):
                if np.min(np.hypot(vp[:, 0] - p[0], vp[:, 1] - p[1])) > 1e-6:
                    problems.append('index %d: %s at %s is not a viewpoint' % (k, agents[a], p[:2]))
        if k == 0:
            continue
        prev = points_of[k - 1]
        transition = getattr(config, 'transition_check', 'poses')
        if transition in ('any_timing', 'synchronous') and not reason:
            during = rule.transition_violation(prev, points, transition)
            if during:
                problems.append('index %d: mesh (%s) during the move from index %d: %s'
                                % (k, rule.mode, k - 1, during))
        active = [a for a in range(len(agents)) if len(paths[agents[a]]) > k]
        if active and all(math.dist(prev[a][:2], points[a][:2]) <= EPS for a in active):
            problems.append('index %d: no agent moves' % k)
        for a in range(len(agents)):
            step = (points[a][0] - prev[a][0], points[a][1] - prev[a][1])
            if grid_size is not None:
                limit = grid_size + 1e-6
                if abs(step[0]) > limit or abs(step[1]) > limit:
                    problems.append('index %d: %s jumps %.1f, %.1f m' % (k, agents[a], step[0], step[1]))
                elif config.num_directions == 4 and abs(step[0]) > 1e-6 and abs(step[1]) > 1e-6:
                    problems.append('index %d: %s moves diagonally with num_directions 4' % (k, agents[a]))
        for a, b in itertools.combinations(range(len(agents)), 2):
            pa, qa, pb, qb = prev[a][:2], points[a][:2], prev[b][:2], points[b][:2]
            if math.dist(qa, pb) <= EPS and math.dist(qb, pa) <= EPS and math.dist(pa, qa) > EPS:
                problems.append('index %d: %s and %s swap' % (k, agents[a], agents[b]))
            elif segments_conflict(pa, qa, pb, qb):
                problems.append('index %d: moves of %s and %s cross' % (k, agents[a], agents[b]))
    return problems
