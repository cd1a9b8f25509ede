"""The thesis' multi-agent coverage planner (section 3.3.2): iterative A* with depth exit and early exit.

One agent moves per state transition, round robin (agent t mod n at transition t), with the nine moves
(four with ``num_directions`` 4). Costs per cell (thesis formulas): reaching an unvisited cell costs 1 straight
and 1.44 diagonally; a revisit multiplies the cell's cost by 5 (straight) or by 1.44 * 5 (diagonal, stay);
g is the sum of the cell costs, h the number of unvisited cells plus the smallest Euclidean distance (in cells)
from an agent to an unvisited cell. States are equal iff the agents' cells and the unvisited set are equal
(value equality: the state key is (cells, visited bitset)). A single agent uses f = g (Dijkstra) and its idle
steps are dropped.

Constraints on every generated state: the mover's target is a free viewpoint cell (its own cell for stay);
in every round at least one agent moves; no swap and no crossing with the moves made earlier in the same
round (so the lockstep paths, where the k-th moves of all agents happen together, have none); the mesh rule.

Each A* iteration stops at the depth exit (depth y = d x^c for visited fraction x, at least 2 and at most d),
at the goal, or after ``early_exit`` expansions without a better h (returning the best-h state found). The
search stops when every cell is visited or after ``retry_threshold`` iterations in a row that did not improve
h; the partial paths are concatenated and trailing states that visit nothing new are pruned. Retries after a
non-improving iteration use the reversed move order, then seeded shuffles of it (the original built these
orders and never used them). As safety stops for huge grids (not part of the thesis), the iterations end after
2 x ``time_limit_s`` and an iteration ends (as at an early exit) when its nodes would outgrow ``max_memory_mb``.
"""
import heapq
import random
import time

import numpy as np
from scipy.spatial.distance import cdist

from .model import STAY, move_codes

STRAIGHT_COST = 1.0
DIAGONAL_COST = 1.44
REVISIT_FACTOR = 5.0


class _Node(object):
    __slots__ = ('positions', 'visited', 'g', 'h', 'h_free', 'depth', 't', 'parent', 'cell', 'cost',
                 'round_moves', 'round_moved')

    def __init__(self, positions, visited, g, h, h_free, depth, t, parent, cell, cost, round_moves, round_moved):
        self.positions = positions
        self.visited = visited
        self.g = g
        self.h = h
        self.h_free = h_free
        self.depth = depth
        self.t = t
        self.parent = parent
        self.cell = cell
        self.cost = cost
        self.round_moves = round_moves
        self.round_moved = round_moved


class ThesisPlanner(object):
    """Iterative A* of the thesis on a :class:`~pegasus_ros.planning.model.CoverageProblem`."""

    def __init__(self, problem, config):
        self.problem = problem
        self.config = config
        self.n = problem.n_agents
        self.V = problem.V
        self.single = self.n == 1
        self.codes = move_codes(config.num_directions, with_stay=config.num_directions == 9)
        self.ij = problem.ij.astype(float)
        self.neighbour = problem.neighbour
        # the other diagonal of the unit square of a diagonal move: its two cells, for the crossing check
        self.cross_pair = {}
        for c, (i, j) in enumerate(problem.cells):
            for code in (4, 5, 6, 7):
                q = problem.neighbour[c][code]
                if q < 0:
                    continue
                di, dj = problem.grid.viewpoint_cells[q][0] - i, problem.grid.viewpoint_cells[q][1] - j
                a = problem.grid.index_of.get((i + di, j))
                b = problem.grid.index_of.get((i, j + dj))
                if a is not None and b is not None:
                    self.cross_pair[(c, q)] = (a, b)
        self.mesh_cache = {}
        self.expansions = 0
        self.iterations = 0
        self.time_limit = 2.0 * float(config.time_limit_s)
        self.stopped_on_time = False
        # a safety stop like the time limit (not part of the thesis): the nodes one A* iteration may create,
        # from what max_memory_mb leaves after the tables (budget.py)
        from .budget import MB, problem_bytes, thesis_bytes
        left = float(getattr(config, 'max_memory_mb', 1024.0)) * MB - problem_bytes(self.V) - thesis_bytes(self.V)
        self.max_nodes = max(1000, int(left / (self.V / 4.0 + 800.0)))
        self.stopped_on_memory = False

    # -- constraint checks -------------------------------------------------------------------------------
    def _mesh_ok(self, positions):
        key = positions
        ok = self.mesh_cache.get(key)
        if ok is None:
            ok = self.problem.mesh_ok(positions)
            if len(self.mesh_cache) > 200000:
                self.mesh_cache.clear()
            self.mesh_cache[key] = ok
        return ok

    def _conflicts(self, p, q, round_moves):
        for (pb, qb) in round_moves:
            if q == pb and qb == p and p != q:
                return True  # swap
            pair = self.cross_pair.get((p, q))
            if pair is not None and (pb, qb) in (pair, pair[::-1]):
                return True  # the two diagonals of one unit square cross
        return False

    # -- heuristic -------------------------------------------------------------------------------------
    def _nearest(self, cell, visited):
        """(d1, c1, d2): distance to the nearest unvisited cell c1 and to the second nearest, from ``cell``."""
        key = (cell, visited)
        value = self._nearest_cache.get(key)
        if value is None:
            unvisited = self._unvisited_indices(visited)
            if unvisited.size == 0:
                value = (0.0, -1, 0.0)
            else:
                d = self.sq_dist[cell, unvisited]
                k = int(np.argmin(d))
                d1 = float(d[k])
                if unvisited.size > 1:
                    d[k] = np.inf  # d is a copy (fancy indexing)
                    d2 = float(d.min())
                else:
                    d2 = 0.0
                value = (d1 ** 0.5, int(unvisited[k]), d2 ** 0.5)
            if len(self._nearest_cache) > 200000:
                self._nearest_cache.clear()
            self._nearest_cache[key] = value
        return value

    def _h_dist(self, positions, parent_visited, new_cell):
        """Smallest Euclidean distance (cells) from an agent to an unvisited cell after a move that visited
        ``new_cell`` for the first time (-1: none)."""
        best = None
        for p in positions:
            d1, c1, d2 = self._nearest(p, parent_visited)
            d = d2 if c1 == new_cell and new_cell >= 0 else d1
            if best is None or d < best:
                best = d
        if new_cell >= 0 and self.full & ~(parent_visited | (1 << new_cell)) == 0:
            return 0.0
        return best

    def _unvisited_indices(self, visited):
        cached = self._unvisited_cache.get(visited)
        if cached is None:
            bits = self.full & ~visited
            raw = bits.to_bytes((self.V + 7) // 8 or 1, 'little')
            arr = np.unpackbits(np.frombuffer(raw, dtype=np.uint8), bitorder='little')[:self.V]
            cached = np.nonzero(arr)[0]
            if len(self._unvisited_cache) > 2000:  # each entry is up to V indices: keep memory bounded
                self._unvisited_cache.clear()
            self._unvisited_cache[visited] = cached
        return cached

    def _cell_cost(self, node, cell):
        while node is not None:
            if node.cell == cell:
                return node.cost
            node = node.parent
        return self.root_costs.get(cell, 0.0)

    # -- search --------------------------------------------------------------------------------------------
    def plan(self, start, started=None):
        """Sequence of sequential states (tuples of cells), starting with ``start``; the time limit counts from
        ``started`` (time.monotonic(); default: now)."""
        self.full = (1 << self.V) - 1
        self._unvisited_cache = {}
        self._nearest_cache = {}
        self.sq_dist = cdist(self.ij, self.ij, 'sqeuclidean')
        visited = 0
        for c in start:
            visited |= 1 << c
        self.root_costs = {c: STRAIGHT_COST for c in start}
        g = float(len(start))
        h_free = self.V - bin(visited).count('1')
        h = h_free + (self._h_dist(tuple(start), visited, -1) if h_free else 0.0)
        root = _Node(tuple(start), visited, g, h, h_free, 0, 0, None, -1, 0.0, (), False)
        states = [root]
        best_h = root.h
        stale = 0
        order = list(self.codes)
        rng = random.Random(0)
        d, c_power = self.config.depth_exit, self.config.c_power
        started = time.monotonic() if started is None else started
        while root.h_free > 0 and stale < self.config.retry_threshold:
            if time.monotonic() - started > self.time_limit:
                self.stopped_on_time = True  # a safety stop for huge grids, not part of the thesis' algorithm
                break
            fraction = (self.V - root.h_free) / float(self.V)
            depth = int(round(d * fraction ** c_power)) if fraction > 0 else 0
            depth = max(2, min(d, depth))
            path = self._astar(root, depth, order)
            self.iterations += 1
            if not path:
                stale += 1
            else:
                states.extend(path)
                root = self._rebase(path[-1])
            if root.h < best_h - 1e-12:
                best_h = root.h
                stale = 0
                order = list(self.codes)
            else:
                stale += 1
                order = list(reversed(self.codes)) if stale == 1 else rng.sample(self.codes, len(self.codes))
        # prune trailing states that visit nothing new
        last = len(states) - 1
        while last > 0 and states[last].h_free == states[last - 1].h_free:
            last -= 1
        return [s.positions for s in states[:last + 1]]

    def _rebase(self, node):
        """Make ``node`` the root of the next iteration: fold its path's cell costs into the root costs."""
        chain = []
        walker = node
        while walker is not None and walker.parent is not None:
            chain.append(walker)
            walker = walker.parent
        for step in reversed(chain):
            self.root_costs[step.cell] = step.cost
        return _Node(node.positions, node.visited, node.g, node.h, node.h_free, 0, node.t, None, -1, 0.0,
                     node.round_moves, node.round_moved)

    def _astar(self, root, depth_limit, order):
        n, single = self.n, self.single
        neighbour = self.neighbour
        early_exit = self.config.early_exit
        counter = 0
        heap = [(root.g if single else root.g + root.h, 0, root)]
        best_g = {(root.positions, root.visited): root.g}
        closed = set()
        best = root
        since_best = 0
        while heap:
            _, _, node = heapq.heappop(heap)
            key = (node.positions, node.visited)
            if key in closed:
                continue
            closed.add(key)
            if node.h_free == 0 or node.depth >= depth_limit:
                return self._path(node)
            self.expansions += 1
            if node.h < best.h - 1e-12:
                best, since_best = node, 0
            else:
                since_best += 1
                if since_best >= early_exit:
                    break
            mover = node.t % n
            last_of_round = mover == n - 1
            positions = node.positions
            p = positions[mover]
            round_moves = node.round_moves if mover > 0 else ()
            round_moved = node.round_moved if mover > 0 else False
            candidates = []
            for code in order:
                q = neighbour[p][code]
                if q < 0:
                    continue
                if code == STAY:
                    if last_of_round and not round_moved:
                        continue  # at least one agent moves in every round
                elif q in positions:
                    continue
                if round_moves and self._conflicts(p, q, round_moves):
                    continue
                new_positions = positions[:mover] + (q,) + positions[mover + 1:]
                if not self._mesh_ok(new_positions):
                    continue
                bit = 1 << q
                if node.visited & bit:
                    old = self._cell_cost(node, q)
                    cost = old * REVISIT_FACTOR * (STRAIGHT_COST if code < 4 else DIAGONAL_COST)
                    g = node.g - old + cost
                    visited, h_free = node.visited, node.h_free
                else:
                    cost = STRAIGHT_COST if code < 4 else DIAGONAL_COST
                    g = node.g + cost
                    visited, h_free = node.visited | bit, node.h_free - 1
                new_key = (new_positions, visited)
                if new_key in closed:
                    continue
                known = best_g.get(new_key)
                if known is not None and known <= g:
                    continue
                best_g[new_key] = g
                candidates.append((new_positions, visited, g, h_free, q, cost, code))
            for new_positions, visited, g, h_free, q, cost, code in candidates:
                h = h_free + self._h_dist(new_positions, node.visited, q if visited != node.visited else -1)
                child = _Node(new_positions, visited, g, h, h_free, node.depth + 1, node.t + 1, node, q, cost,
                              round_moves + ((p, q),), round_moved or code != STAY)
                counter += 1
                heapq.heappush(heap, (g if single else g + h, counter, child))
            if counter > self.max_nodes:
                self.stopped_on_memory = True
                break
        return self._path(best)

    @staticmethod
    def _path(node):
        out = []
        while node.parent is not None:
            out.append(node)
            node = node.parent
        out.reverse()
        return out


def sequential_to_paths(states, n):
    """Per-agent cell lists from the sequential states: agent a's k-th pose is its cell after its k-th move."""
    paths = [[states[0][a]] for a in range(n)]
    for t in range(1, len(states)):
        mover = (t - 1) % n
        paths[mover].append(states[t][mover])
    return paths
