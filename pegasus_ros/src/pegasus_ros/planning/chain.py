"""Chain sweeps for three drones short of relays: the front's route first, then its two relays by dynamic
programming (a variant of the fleet planner, ``algorithm: fleet``; the ``tether-chain`` variants).

With rule ``connected`` and 3 drones whose far viewpoints (hop level 3 from the station) need the two others as
a chain, every index costs a pose per drone that moves again later. The lower bound (:mod:`.bounds`) says where
the poses go: the relays must park for good early, one after the other, and the front then covers what the
parked chain supports. This planner builds a plan in that order:

1. **Parking cells.** c2 (hop 2) links the most far cells, c1 (hop 1, linked to c2) reaches the most far cells
   within two links (:meth:`ChainPlanner.candidates`).
2. **The front's route** over the far cells in three groups: those c1 cannot support, then those it supports
   (through some hop-2 cell) but c2 does not, then those linked to c2; each group in radial lanes (out and back
   along rays from the station, the angle advancing one cell at a time, so that the relays' support moves
   slowly), walked along shortest grid paths inside the region the parked relays support, preferring cells
   not yet seen, then cells near the station (again without the latter if that leaves viewpoints uncovered).
3. **The relays** (B at hop <= 2, C at hop 1, the chain station - C - B - front; C a drone with every station
   link the hop levels assume, :meth:`ChainPlanner.roles`) by dynamic programming over
   (B's cell, C's cell): a forward pass inserts waits of the front where no relay positions reachable so far
   support its next move, or, where waiting frees nothing (the relays pinned, as along the ring's outer edge),
   a detour of up to MAX_DETOUR cells, nearer the station first; a backward pass computes per index and mode
   (0 both move, 1 C parked for good, 2 both parked) the states from which the rest of the route can be
   supported (links at the poses and, for any timing of the moves, between both ends of every move), first to
   find the earliest indices from which C, then B, could park, then again with those (plus a slack) as
   deadlines. A forward pass then picks the relays' moves inside those sets (``search``): ``beam`` keeps the
   BEAM_WIDTH best partial plans by new viewpoints against poses, each with its own viewpoints left, and parks
   when that pays; where it finds nothing, ``greedy`` takes, at every index, the feasible joint move with the
   most new viewpoints for the relays, a relay parking once the indices left exceed ``park_ratio`` x the
   viewpoints left at its levels (B not while viewpoints the front could not reach with both relays parked
   remain).
4. **Clean-up**: what is left is toured by the front with both relays parked (a short tour over moves that
   keep it linked, at both ends, to the station or a parked relay). Viewpoints it cannot reach so join the
   front's route for a second sweep.

The plan is kept only if the fleet planner's plan checker finds it valid. Work: O(T 81 |B| |C|) booleans per
pass (T the route's indices, |B| the cells of hop <= 2, |C| those of hop 1); the feasible sets, 3 T |B| |C|
booleans, are refused beyond MAX_TABLE_BYTES (the variant is then skipped); the rest is O(T V).
"""
import collections
import math

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import shortest_path

from .fleet import paths_from_frames, swaps_or_crosses
from .model import MOVES, STAY
from .tether import short_tour

MAX_TABLE_BYTES = 128 * 1024 * 1024  # the backward pass' feasible sets (3 modes x T x |B| x |C| booleans)
MAX_WAITS = 6  # waits of the front inserted before one of its moves at most (a quarter of the route in all)
DENSE_SHARE = 32  # a step of the repair goes over the whole (B x C) table beyond 1 / DENSE_SHARE of it in states
MAX_DETOUR = 6  # cells of a detour the front flies instead when waiting does not help
DETOUR_BREADTH = 50  # partial detours followed per length (the cells nearer the station first)
CANDIDATES = 2  # (c1, c2) pairs tried (the second, often the mirror image: keyhole 456 -> 435; a third: no gain)
NEW = 10.0  # worth of a relay's new viewpoint
WASTE = 3.0  # a relay that hovers or revisits before it parks
PULL = 0.3  # per cell of a moving relay's distance to the nearest viewpoint left at its levels
PARKING = 1000.0  # a relay parks when it should (see park_ratio), and not before unless nothing else is valid
BEAM_WIDTH = 200  # partial plans the beam keeps per index (3 x 1,000 square: 100-200 plan 478-480, 300 484, 1,000 487)
BEAM_PER_STATE = 4  # of them at most this many with the relays on the same cells in the same mode
CLEAN_UP_WORTH = 1.1  # poses a relay's new viewpoint saves: the front's clean-up tour takes about 1.1 a viewpoint
# a viewpoint the front cannot reach once both relays are parked is left to a second sweep unless a relay images
# it: the beam counts it MUST_WORTH more when a relay does (5: 484 poses on the 3 x 1,000 square and 456 on the
# keyhole, 491 and 463 without, measured with a beam of 300 and one parking pair), and BEYOND_REACH against B's
# parking for each one left (without it no entry survived: none imaged them all)
MUST_WORTH = 5.0
BEYOND_REACH = 20.0
# (name, park_ratio: with the greedy, a relay parks once the indices left exceed this many times the viewpoints
# left at its levels, they are then the front's clean-up; slack: indices after the earliest a relay could park
# for good by which it must; search: the forward pass, 'beam' (the greedy where it finds nothing) or 'greedy').
# The greedy alone planned no better than the beam in any of 14 regions (2026-12-25), so it is only the fallback.
CHAIN_VARIANTS = (('late', 2.0, 10, 'beam'), ('lean', 2.0, 4, 'beam'))
# per hop-level table: B's and C's cells, their move tables as positions in those sets, the B-C links and C's moves
# as a matrix (in this order, the arguments of RelayReach after the link table)
RelayTables = collections.namedtuple('RelayTables', 'B C moveB moveC LBC nearC')


class ChainPlanner(object):
    """Chain sweeps over the fleet planner's tables (``planner``: a :class:`FleetPlanner` with its distances
    computed, 3 drones)."""

    def __init__(self, planner):
        self.fp = planner
        self.routes = {}  # (start, groups, regions) -> the front's route and the earliest parking indices
        self.tables = {}  # hop levels -> _build_tables
        sx, sy = planner.rule.station
        self.radius = np.hypot(planner.xy[:, 0] - sx, planner.xy[:, 1] - sy)  # from the station, per cell
        self.walk_radius = self.radius  # what the front's walks prefer low (simulate)
        self.codes = sorted(set(planner.codes) | {STAY})
        opposite = {code: MOVES.index((-MOVES[code][0], -MOVES[code][1])) for code in self.codes}
        self.back = [self.codes.index(opposite[code]) for code in self.codes]  # column of the reverse move

    # -- parking cells and the front's route -------------------------------------------------------------
    def candidates(self, level):
        """(c1, c2) pairs: the hop-2 cells linking the most far cells, each with the hop-1 cell linked to it that
        reaches the most far cells within two links."""
        link = self.fp.link
        far = level == 3
        mid = level == 2
        two = [(int((link[q] & far).sum()), int(q)) for q in np.nonzero(mid)[0]]
        two.sort(key=lambda t: (-t[0], t[1]))
        out = []
        for _m, c2 in two:
            ones = [int(p) for p in np.nonzero((level == 1) & link[c2])[0]]
            if not ones:
                continue
            reach = [(int((link[link[p] & mid].any(axis=0) & far).sum()), p) for p in ones]
            c1 = max(reach, key=lambda t: (t[0], -t[1]))[1]
            out.append((c1, c2))
            if len(out) >= CANDIDATES:
                break
        return out

    def groups(self, level, c1, c2):
        """The far cells in the front's order: [not supported by c1, supported by c1 only, linked to c2]."""
        link = self.fp.link
        far = level == 3
        third = far & link[c2]
        by_c1 = link[link[c1] & (level == 2)].any(axis=0) & far
        return [far & ~by_c1 & ~third, by_c1 & ~third, third]

    def regions(self, level, c1, c2):
        """Where the front may be in each phase: anywhere (both relays free), linked to a hop <= 2 cell linked to
        c1 (C parked there), linked to c2 (both parked)."""
        link = self.fp.link
        relay = (level == 1) | (level == 2)
        return [level > 0, link[link[c1] & relay].any(axis=0) & (level > 0), link[c2] & (level > 0)]

    def route(self, start, groups, regions):
        """The front's cells, index by index (adjacent steps), through every group in turn, inside the group's
        region; the index at which it first reaches each group's first target. (None, ...) when a target
        cannot be reached inside its region."""
        seen = np.zeros(self.fp.V, dtype=bool)
        cells = [int(start)]
        seen[start] = True
        firsts = []
        before = regions[0]
        for group, region in zip(groups, regions):
            left = np.nonzero(group & ~seen)[0]
            firsts.append(None)
            if len(left) == 0:
                continue
            for target in self.lanes(cells[-1], left):
                if seen[target]:
                    continue
                # to the group's first target inside the previous region (the relay parks there), then inside its own
                steps = self._walk(cells[-1], int(target), region if firsts[-1] is not None else before, seen)
                if steps is None:
                    return None, firsts
                for q in steps:
                    cells.append(q)
                    seen[q] = True
                if firsts[-1] is None:
                    firsts[-1] = len(cells) - 1
            before = region
        return cells, firsts

    def lanes(self, start, cells):
        """``cells`` in radial lanes around the station (out and back along rays, the angle advancing one cell
        at a time), from the side of ``start``: the relays' support moves slowly."""
        xy = self.fp.xy
        sx, sy = self.fp.rule.station
        cells = np.asarray(cells, dtype=np.int64)
        theta = np.arctan2(xy[cells, 1] - sy, xy[cells, 0] - sx)
        r = np.hypot(xy[cells, 0] - sx, xy[cells, 1] - sy)
        width = self.fp.problem.grid.cell_size / max(1.0, float(r.mean()))
        t0 = math.atan2(xy[start, 1] - sy, xy[start, 0] - sx)
        r0 = math.hypot(xy[start, 0] - sx, xy[start, 1] - sy)
        lane = np.floor((theta - theta.min()) / width).astype(np.int64)
        if abs(t0 - theta.max()) < abs(t0 - theta.min()):
            lane = lane.max() - lane
        outward = abs(r0 - r.min()) <= abs(r0 - r.max())
        order = []
        for k in np.unique(lane):
            members = cells[lane == k]
            radii = r[lane == k]
            members = members[np.argsort(radii if outward else -radii, kind='stable')]
            order.extend(int(c) for c in members)
            outward = not outward
        return order

    def _walk(self, start, target, region, seen):
        """Cells from ``start`` (excluded) to ``target`` along a shortest path inside ``region`` (breadth first),
        preferring cells not yet seen, then cells nearer the station (the relays' support moves less: on the
        3 x 1,000 square 2 waits instead of 8, 503 poses instead of 511); None when there is none."""
        nb = self.fp.nb
        radius = self.walk_radius
        parent = {start: None}
        frontier = [start]
        while frontier and target not in parent:
            nxt = []
            for u in sorted(frontier, key=lambda c: (bool(seen[c]), radius[c])):
                for code in self.codes:
                    q = int(nb[u, code])
                    if q >= 0 and q not in parent and region[q]:
                        parent[q] = u
                        nxt.append(q)
            frontier = nxt
        if target not in parent:
            return None
        steps = []
        q = target
        while q != start:
            steps.append(q)
            q = parent[q]
        return steps[::-1]

    # -- the relays -------------------------------------------------------------------------------------
    def _tables(self, level):
        """The :data:`RelayTables` of a hop-level table, computed once per table."""
        key = level.tobytes()
        if key not in self.tables:
            self.tables[key] = self._build_tables(level)
        return self.tables[key]

    def _build_tables(self, level):
        fp = self.fp
        B = np.nonzero((level == 1) | (level == 2))[0]
        C = np.nonzero(level == 1)[0]
        nb, nc = len(B), len(C)
        posB = np.full(fp.V + 1, nb, dtype=np.int64)
        posB[B] = np.arange(nb)
        posC = np.full(fp.V + 1, nc, dtype=np.int64)
        posC[C] = np.arange(nc)
        moveB = np.array([[posB[fp.nb[b, code]] for code in self.codes] for b in B], dtype=np.int64).reshape(nb, -1)
        moveC = np.array([[posC[fp.nb[c, code]] for code in self.codes] for c in C], dtype=np.int64).reshape(nc, -1)
        LBC = np.zeros((nb + 1, nc + 1), dtype=bool)
        LBC[:nb, :nc] = fp.link[np.ix_(B, C)]
        # C's moves as a matrix (symmetric: the move codes come in opposite pairs), so that "some move of C"
        # is one product: any(W[b, c'] for c' a move of c) = (W @ nearC)[b, c] > 0
        nearC = np.zeros((nc, nc), dtype=np.float32)
        rows = np.repeat(np.arange(nc), moveC.shape[1])
        cols = moveC.reshape(-1)
        keep = cols < nc
        nearC[rows[keep], cols[keep]] = 1.0
        return RelayTables(B, C, moveB, moveC, LBC, nearC)

    def repair(self, route, b0, c0, level):
        """The route with waits of the front inserted where no relay positions reachable from (b0, c0) support
        its next move (forward reachability over (B's cell, C's cell)), and after MAX_WAITS of them a detour of
        up to MAX_DETOUR cells instead (where the relays are pinned, e.g. along the ring's outer edge, waiting
        frees nothing); None when neither helps or beyond a quarter of the route in waits."""
        reach = RelayReach(self.fp.link, *self._tables(level))
        F = reach.start(route[0], b0, c0)
        if F is None:
            return None
        advance = reach.advance
        route = list(route)
        k, waits, total = 0, 0, 0
        limit = len(route) // 4 + MAX_WAITS  # waits in all at most
        while k < len(route) - 1:
            a, a1 = route[k], route[k + 1]
            nxt = advance(F, a, a1)
            if nxt.any():
                F, k = nxt, k + 1
                if a1 != a:
                    waits = 0  # the front moved on: its waits for this move are over
                continue
            if waits == 0:
                before = (k, F)  # where this move's waits begin
            waits += 1
            total += 1
            if waits > MAX_WAITS:
                # the waits did not help: fly a detour from where they began instead
                k0, F = before
                del route[k0 + 1:k + 1]
                total -= waits
                k, waits = k0, 0
                detour = self._detour(F, route[k], route[k + 1], advance, level)
                if detour is None:
                    return None
                route[k + 1:k + 1] = detour
                continue
            if total > limit:
                return None
            route.insert(k + 1, a)
        return route

    def _detour(self, F, a, a1, advance, level):
        """Up to MAX_DETOUR cells for the front to fly through from a to a1 with relay states reachable from F all
        the way: breadth first, the DETOUR_BREADTH first partial detours per length, cells nearer the station
        first (there the relays are freer); None if none is found."""
        nb = self.fp.nb
        beside = set(int(nb[a1, code]) for code in self.codes)
        layer = [([], a, F)]
        for _depth in range(MAX_DETOUR):
            nxt = []
            for cells, here, states in layer:
                steps = [int(nb[here, code]) for code in self.codes]
                for q in sorted(set(q for q in steps if q >= 0 and q != here and level[q] > 0),
                                key=lambda q: (self.radius[q], q)):
                    reached = advance(states, here, q)
                    if not reached.any():
                        continue
                    if q in beside and advance(reached, q, a1).any():
                        return cells + [q]
                    nxt.append((cells + [q], q, reached))
            layer = nxt[:DETOUR_BREADTH]
        return None

    def backward(self, route, kC, kB, level):
        """The feasible sets S[mode, index, B's cell, C's cell] (cells as positions in the B and C sets, the last
        one padding): from there the rest of ``route`` can be supported, with C parked from index kC at the
        latest and B from kB; None when the tables would exceed MAX_TABLE_BYTES."""
        fp = self.fp
        T = len(route) - 1
        B, C, moveB, moveC, LBC, nearC = self._tables(level)
        nb, nc = len(B), len(C)
        if not self._fits(T + 1, level):
            return None
        route = np.asarray(route, dtype=np.int64)
        LA = np.zeros((T + 1, nb + 1), dtype=bool)  # B linked to the front at index k
        LA[:, :nb] = fp.link[np.ix_(route, B)]
        notA = np.ones((T + 1, nc + 1), dtype=bool)
        notA[:, nc] = False
        hit = np.nonzero(C[None, :] == route[:, None])
        notA[hit[0], hit[1]] = False
        S = np.zeros((3, T + 1, nb + 1, nc + 1), dtype=bool)
        for k in range(T, -1, -1):
            valid = LA[k][:, None] & LBC & notA[k][None, :]
            if k == T:
                for m in range(3):
                    S[m, k] = valid
            else:
                S[2, k] = valid & S[2, k + 1]
                reach1 = S[1, k + 1] | S[2, k + 1]
                reach0 = S[0, k + 1] | reach1
                keep = valid & LA[k + 1][:, None]
                # only B's cells linked to the front at k and k + 1 can hold a state: the moves from those rows
                rows = np.nonzero(LA[k, :nb] & LA[k + 1, :nb])[0]
                one = np.zeros((len(rows), nc + 1), dtype=bool)
                zero = np.zeros((len(rows), nc + 1), dtype=bool)
                for db in range(moveB.shape[1] if k < kB and len(rows) else 0):
                    b1 = moveB[rows, db]
                    gate = LA[k][b1][:, None] & LBC[b1]  # B's new cell linked to the front before, to C
                    one |= gate & reach1[b1]
                    if k >= kC:
                        continue  # mode 0 is over: C is parked
                    W = (LBC[rows, :nc] & reach0[b1][:, :nc]).astype(np.float32)  # (B's old cell, C's new cell)
                    zero[:, :nc] |= gate[:, :nc] & ((W @ nearC) > 0)
                if k < kB:
                    S[1, k, rows] = keep[rows] & one
                if k < kC:
                    S[0, k, rows] = keep[rows] & zero
        return S

    def _fits(self, indices, level):
        """Whether the feasible sets of a route of ``indices`` indices stay within MAX_TABLE_BYTES."""
        tables = self._tables(level)
        return 3 * indices * (len(tables.B) + 1) * (len(tables.C) + 1) <= MAX_TABLE_BYTES

    def forward(self, S, route, b0, c0, level, todo, park_ratio, search='greedy'):
        """B's and C's cells index by index along ``route`` from (b0, c0) inside the feasible sets ``S``, by the
        ``search`` 'greedy' or 'beam', or None when the start is not in them."""
        tables = self._tables(level)
        B, C, moveB, moveC, LBC = tables.B, tables.C, tables.moveB, tables.moveC, tables.LBC
        nb = len(B)
        LA = np.zeros((len(route), nb + 1), dtype=bool)
        LA[:, :nb] = self.fp.link[np.ix_(np.asarray(route, dtype=np.int64), B)]
        start_b, start_c = np.nonzero(B == b0)[0], np.nonzero(C == c0)[0]
        if len(start_b) == 0 or len(start_c) == 0 or not S[0, 0, start_b[0], start_c[0]]:
            return None
        if search == 'beam':
            return self._beam(S, route, B, C, moveB, moveC, LBC, LA, int(start_b[0]), int(start_c[0]),
                              self.codes.index(STAY), level, todo)
        return self._forward(S, route, B, C, moveB, moveC, LBC, LA, int(start_b[0]), int(start_c[0]),
                             self.codes.index(STAY), level, todo, park_ratio)

    def _beam(self, S, route, B, C, moveB, moveC, LBC, LA, b, c, stay, level, todo):
        """The forward pass as a beam search: per index the BEAM_WIDTH partial plans (at most BEAM_PER_STATE with
        the relays on the same cells in the same mode) with the best score, CLEAN_UP_WORTH per new viewpoint of
        a relay minus one per pose of a relay not yet parked; each plan keeps its own viewpoints left. Mode as
        in :meth:`backward` (0 both move, 1 C parked, 2 both parked), only ever rising; B's parking costs
        BEYOND_REACH per viewpoint of its plan left beyond the front's reach with both relays parked."""
        nb, nc = len(B), len(C)
        T = len(route) - 1
        cellB, cellC = np.append(B, -1), np.append(C, -2)  # padding positions: no cell
        must_cells = ((level == 1) | (level == 2)) & ~self.after
        worth = CLEAN_UP_WORTH + MUST_WORTH * must_cells
        crossing = self._crossings(B, C)
        left = todo.copy()
        left[[route[0], B[b], C[c]]] = False
        # the beam, one entry per partial plan
        at_b, at_c, mode = np.array([b]), np.array([c]), np.array([0])
        score, left = np.zeros(1), left[None, :]
        history = []  # per index: (parent entry, B's position, C's position) of every entry
        n_b, n_c = moveB.shape[1], moveC.shape[1]
        db = np.arange(n_b)[None, :, None]
        dc = np.arange(n_c)[None, None, :]
        for k in range(T):
            a0, a1 = int(route[k]), int(route[k + 1])
            shape = (len(at_b), n_b, n_c)
            b1 = np.broadcast_to(moveB[at_b][:, :, None], shape)
            c1 = np.broadcast_to(moveC[at_c][:, None, :], shape)
            b0_, c0_ = at_b[:, None, None], at_c[:, None, None]
            m0 = mode[:, None, None]
            ok = (b1 < nb) & (c1 < nc) & ((m0 < 2) | (db == stay)) & ((m0 < 1) | (dc == stay))
            ok &= LA[k][b1] & LA[k + 1][b0_] & LBC[b1, c0_] & LBC[b0_, c1]
            old_b, old_c = B[at_b][:, None, None], C[at_c][:, None, None]
            new_b, new_c = cellB[b1], cellC[c1]
            ok &= (new_b != new_c) & (new_b != a1) & (new_c != a1)
            # no two of the three moves swap cells or cross diagonally
            xb, yb = crossing[0][at_b][:, :, None], crossing[1][at_b][:, :, None]  # the move B's crosses
            xc, yc = crossing[2][at_c][:, None, :], crossing[3][at_c][:, None, :]
            ok &= ~((new_b == old_c) & (new_c == old_b)) & ~((new_b == a0) & (a1 == old_b))
            ok &= ~((new_c == a0) & (a1 == old_c))
            ok &= ~(((old_c == xb) & (new_c == yb)) | ((old_c == yb) & (new_c == xb)))
            ok &= ~(((a0 == xb) & (a1 == yb)) | ((a0 == yb) & (a1 == xb)))
            ok &= ~(((a0 == xc) & (a1 == yc)) | ((a0 == yc) & (a1 == xc)))
            if a0 == a1:
                ok &= (db != stay) | (dc != stay)  # someone moves at every index
            cost = (mode < 1).astype(np.float64) + (mode < 2)
            must_left = (left & must_cells).sum(axis=1)  # per entry (O(entries x V), not per candidate)
            parts = []
            for m in range(3):
                w, i, j = np.nonzero(ok & (m0 <= m) & S[m, k + 1][b1, c1])
                if len(w) == 0:
                    continue
                pb, pc = b1[w, i, j], c1[w, i, j]
                gain = (worth[B[pb]] * left[w, B[pb]] * (mode[w] < 2) + worth[C[pc]] * left[w, C[pc]] * (mode[w] < 1)
                        - cost[w])
                if m == 2:  # B parks now: what its plan leaves beyond the front's reach needs a second sweep
                    rest = (must_left[w] - (must_cells[B[pb]] & left[w, B[pb]])
                            - (must_cells[C[pc]] & left[w, C[pc]]))  # (B and C on distinct cells)
                    gain -= (mode[w] < 2) * BEYOND_REACH * rest
                parts.append((score[w] + gain, w, pb, pc, np.full(len(w), m)))
            if not parts:
                return None
            s, w, pb, pc, m = (np.concatenate(x) for x in zip(*parts))
            # the best BEAM_PER_STATE per (B's cell, C's cell, mode), then the best BEAM_WIDTH of those
            state = (pb * (nc + 1) + pc) * 3 + m
            order = np.lexsort((-s, state))
            first = np.searchsorted(state[order], state[order])
            order = order[np.arange(len(order)) - first < BEAM_PER_STATE]
            chosen = order[np.argsort(-s[order], kind='stable')[:BEAM_WIDTH]]
            parent = w[chosen]
            at_b, at_c, mode, score = pb[chosen], pc[chosen], m[chosen], s[chosen]
            left = left[parent]
            rows = np.arange(len(chosen))
            left[rows, B[at_b]] = False
            left[rows, C[at_c]] = False
            history.append((parent.astype(np.int32), at_b.astype(np.int32), at_c.astype(np.int32)))
        e = int(np.argmax(score))
        bs, cs = [], []
        for parent, hb, hc in reversed(history):
            bs.append(int(B[hb[e]]))
            cs.append(int(C[hc[e]]))
            e = int(parent[e])
        bs.append(int(B[b]))
        cs.append(int(C[c]))
        return bs[::-1], cs[::-1]

    def _crossings(self, B, C):
        """(x_B, y_B, x_C, y_C): for B's cells and moves (rows, columns as in the move tables) the cells x, y of
        the move x -> y (either way) that crosses it diagonally, -3 where none does; likewise for C's."""
        out = []
        for cells in (B, C):
            x = np.full((len(cells), len(self.codes)), -3, dtype=np.int64)
            y = x.copy()
            for r, u in enumerate(cells):
                for i, code in enumerate(self.codes):
                    pair = self.fp.cross.get((int(u), int(self.fp.nb[u, code])))
                    if pair is not None:
                        x[r, i], y[r, i] = pair
            out += [x, y]
        return out

    def _forward(self, S, route, B, C, moveB, moveC, LBC, LA, b, c, stay, level, todo, park_ratio):
        fp = self.fp
        dist = fp.dist
        T = len(route) - 1
        todo = todo.copy()
        todo[[route[0], B[b], C[c]]] = False
        bs, cs = [int(B[b])], [int(C[c])]
        mode = 0
        levels_of = {'B': (level == 1) | (level == 2), 'C': level == 1}
        for k in range(T):
            a0, a1 = int(route[k]), int(route[k + 1])
            left_B, left_C = todo & levels_of['B'], todo & levels_of['C']
            must = left_B & ~self.after  # what the front cannot reach once both relays are parked
            if must.any():
                left_B = must  # B is drawn to these first and does not park before
            near_B = dist[:, left_B].min(axis=1) if left_B.any() else np.zeros(fp.V)
            near_C = dist[:, left_C].min(axis=1) if left_C.any() else np.zeros(fp.V)
            # a relay parks once the indices left exceed ``park_ratio`` x the viewpoints left at its levels
            want = {'C': int(left_C.sum()) * park_ratio <= T - k,
                    'B': not must.any() and int(left_B.sum()) * park_ratio <= T - k}
            best = None
            for db in (range(moveB.shape[1]) if mode < 2 else [stay]):
                b1 = int(moveB[b, db])
                if b1 >= len(B) or not (LA[k][b1] and LA[k + 1][b] and LBC[b1, c]):
                    continue
                for dc in (range(moveC.shape[1]) if mode < 1 else [stay]):
                    c1 = int(moveC[c, dc])
                    if c1 >= len(C) or not LBC[b, c1]:
                        continue
                    cb, cc = int(B[b1]), int(C[c1])
                    if a0 == a1 and db == stay and dc == stay:
                        continue  # someone moves at every index
                    if cb == cc or swaps_or_crosses(self.fp.cross, (a0, int(B[b]), int(C[c])), (a1, cb, cc)):
                        continue
                    for m in range(mode, 3):
                        if not S[m, k + 1, b1, c1]:
                            continue
                        score = 0.0
                        for who, cell, moved, active, parks in (
                                ('C', cc, dc != stay, m < 1, mode < 1 <= m),
                                ('B', cb, db != stay, m < 2, mode < 2 <= m)):
                            if mode >= (1 if who == 'C' else 2):
                                continue
                            new = bool(todo[cell])
                            score += NEW * new
                            if active:
                                if not new:
                                    score -= WASTE
                                score -= PULL * min(10.0, float((near_C if who == 'C' else near_B)[cell]))
                            elif moved and not new:
                                score -= WASTE
                            if parks:
                                score += PARKING if want[who] else -PARKING
                        if best is None or score > best[0]:
                            best = (score, b1, c1, m)
            if best is None:
                return None
            _, b, c, mode = best
            bs.append(int(B[b]))
            cs.append(int(C[c]))
            todo[[bs[-1], cs[-1]]] = False
        return bs, cs

    # -- clean-up and the whole run ----------------------------------------------------------------------
    def clean_up(self, path, fixed, todo, station):
        """The front's path extended over the viewpoints left, with the relays parked at ``fixed``, in the order
        of a short tour (:func:`.tether.short_tour`) over moves that keep it linked, at both ends, to the station
        (``station``: the front's station links) or to one parked relay; the viewpoints it cannot reach so are
        left."""
        fp = self.fp
        link = fp.link
        anchors = [int(f) for f in fixed]
        todo = todo.copy()
        todo[anchors] = False
        if not todo.any():
            return list(path)
        free = (self.level > 0).copy()
        free[anchors] = False
        rows, cols = [], []
        for u in np.nonzero(free)[0]:
            for code in self.codes:
                q = int(fp.nb[u, code])
                if q >= 0 and q != u and free[q] and (
                        (station[u] and station[q]) or any(link[x, u] and link[x, q] for x in anchors)):
                    rows.append(int(u))
                    cols.append(q)
        graph = csr_matrix((np.ones(len(rows)), (rows, cols)), shape=(fp.V, fp.V))
        stops = [int(path[-1])] + [int(c) for c in np.nonzero(todo)[0]]
        D, pred = shortest_path(graph, method='D', unweighted=True, indices=stops, return_predecessors=True)
        ok = np.isfinite(D[0, stops])
        stops = [c for c, good in zip(stops, ok) if good]
        index = {c: i for i, c in enumerate([int(path[-1])] + [int(c) for c in np.nonzero(todo)[0]])}
        rows_of = [index[c] for c in stops]
        order = short_tour(D[np.ix_(rows_of, stops)])
        path = list(path)
        for k in order:
            target = stops[k]
            if not todo[target]:
                continue
            here = int(path[-1])
            steps, q = [], target
            while q != here:
                steps.append(q)
                q = int(pred[index[here], q])
            for q in reversed(steps):
                path.append(q)
                todo[q] = False
        return path

    def simulate(self, start, reachable, level, c1, c2, park_ratio, slack, search='beam'):
        """Cell paths (one per drone, each ending at its last move) of one chain sweep, or None. The viewpoints
        a first sweep leaves beyond the front's reach with both relays parked join the front's route (in the
        phase whose region holds them) for a second. The front's walks prefer cells near the station; when
        that leaves reachable viewpoints uncovered, the sweep is made again with walks without that
        preference (on a 200 x 200 m square at mesh 75 and 20 m, one height: 348 of 349 against all)."""
        self.parking = (c1, c2)
        self.level = level
        total = int(reachable.sum())
        best = None
        for near_first in (True, False):
            self.walk_radius = self.radius if near_first else np.zeros_like(self.radius)
            found = self._sweeps(start, reachable, level, c1, c2, park_ratio, slack, search)
            if found is not None and (best is None or found[0] < best[0]):
                best = found
            if best is not None and best[0][0] == -total:
                break
        return None if best is None else best[1]

    def _sweeps(self, start, reachable, level, c1, c2, park_ratio, slack, search):
        """((-covered, poses), paths) of the best of the first sweep and the second, or None."""
        groups = self.groups(level, c1, c2)
        regions = self.regions(level, c1, c2)
        best = None
        for _attempt in range(2):
            found = self._sweep(start, reachable, level, groups, regions, park_ratio, slack, search)
            if found is None:
                break
            paths, left = found
            covered = len(set(c for p in paths for c in p if reachable[c]))
            score = (-covered, sum(len(p) for p in paths))
            if best is None or score < best[0]:
                best = (score, paths)
            if not left.any():
                break
            groups = [g.copy() for g in groups]
            groups[1] |= left & regions[1]
            groups[0] |= left & ~regions[1]
        return best

    def roles(self, start, first):
        """(front, B, C) among the drones: the front the one nearest to the cells ``first``, unless C, the
        station's link, needs it: C must have every station link the hop levels assume (the union over the
        drones; with each drone's station links from its own height, the lowest drone's)."""
        fp = self.fp
        n = len(start)
        full = [a for a in range(n) if (fp.problem.station_by_agent[:, a] >= fp.station).all()]

        def nearest(drones):
            return min(drones, key=lambda a: (int(fp.dist[start[a], first].min()), a))

        front = nearest(range(n))
        rb, rc = [a for a in range(n) if a != front]
        if full and rc not in full:
            if rb in full:
                rb, rc = rc, rb
            else:  # only the front has them all: it is C, and the nearer of the two others the front
                others = [rb, rc]
                rc = front
                front = nearest(others)
                rb = [a for a in others if a != front][0]
        return front, rb, rc

    def _route_and_parking(self, a0, b0, c0, groups, regions, level):
        """(the front's route with its waits, the earliest indices from which C, then B, can park for good) or
        None."""
        route, _firsts = self.route(a0, groups, regions)
        if route is None or not self._fits(len(route), level):
            return None  # (the feasible sets of the route, before any wait, would already be too large)
        route = self.repair(route, b0, c0, level)
        if route is None:
            return None
        S = self.backward(route, 0, len(route), level)  # modes 1 and 2 only
        if S is None:
            return None
        T = len(route) - 1
        kC = min([k for k in range(T + 1) if S[1, k].any()] or [T])
        kB = min([k for k in range(T + 1) if S[2, k].any()] or [T])
        return route, kC, kB

    def _sweep(self, start, reachable, level, groups, regions, park_ratio, slack, search):
        """(paths, viewpoints left) of one sweep over the front's ``groups``, or None."""
        n = len(start)
        first = np.nonzero(groups[0])[0]
        if len(first) == 0:
            first = np.nonzero(groups[1] | groups[2])[0]
        front, rb, rc = self.roles(start, first)
        c1, c2 = self.parking
        station = self.fp.problem.station_by_agent[:, front]  # the front's own station links
        self.after = (station | self.fp.link[c1] | self.fp.link[c2]) & (level > 0)  # its reach, both parked
        key = (tuple(int(c) for c in start), bool(self.walk_radius.any()),
               b''.join(g.tobytes() for g in list(groups) + list(regions)))
        if key not in self.routes:  # the same for every variant: computed once
            self.routes[key] = self._route_and_parking(start[front], start[rb], start[rc], groups, regions, level)
        if self.routes[key] is None:
            return None
        route, kC, kB = self.routes[key]
        S = self.backward(route, kC + slack, kB + slack, level)
        todo = reachable.copy()
        todo[route] = False  # the front's cells are its own: a relay there would image nothing new
        found = None
        for way in ([search, 'greedy'] if search == 'beam' else [search]):  # the greedy where the beam finds nothing
            if found is None and S is not None:
                found = self.forward(S, route, start[rb], start[rc], level, todo, park_ratio, way)
        if found is None:
            return None
        bs, cs = found
        todo = reachable.copy()
        todo[route] = False
        todo[bs] = False
        todo[cs] = False
        tail = self.clean_up(route, (bs[-1], cs[-1]), todo, station)
        todo[tail] = False
        paths = [None] * n
        paths[front] = tail
        paths[rb], paths[rc] = paths_from_frames(list(zip(bs, cs)))
        return paths, todo


class RelayReach(object):
    """Forward reachability of the relays' states (B's position, C's position in the B and C cell sets) along
    the front's moves, as (|B| + 1) x (|C| + 1) boolean tables (the last row and column: padding, never held)."""

    def __init__(self, link, B, C, moveB, moveC, LBC, nearC):
        self.B, self.C, self.moveB, self.moveC, self.LBC, self.nearC = B, C, moveB, moveC, LBC, nearC
        self.nb, self.nc = len(B), len(C)
        self.linkB = np.zeros((link.shape[0], self.nb + 1), dtype=bool)  # front's cell -> B's position linked
        self.linkB[:, :self.nb] = link[:, B]
        self.posC = {int(c): i for i, c in enumerate(C)}
        self.many = self.nb * self.nc // DENSE_SHARE

    def start(self, a0, b0, c0):
        """The table holding the start state, or None when the drones' start cells do not form the chain."""
        sb, sc = np.nonzero(self.B == b0)[0], np.nonzero(self.C == c0)[0]
        if len(sb) == 0 or len(sc) == 0 or not (self.linkB[a0, sb[0]] and self.LBC[sb[0], sc[0]] and a0 != c0):
            return None
        F = np.zeros((self.nb + 1, self.nc + 1), dtype=bool)
        F[sb[0], sc[0]] = True
        return F

    def advance(self, F, a, a1):
        """The states reachable from the states F while the front moves from a to a1 (links at the new poses
        and, for any timing of the moves, between both ends of every move): from each state held, or over the
        whole table when they are many (more than 1 / DENSE_SHARE of it)."""
        nb, nc = self.nb, self.nc
        G = F[:nb, :nc] & self.linkB[a1][:nb, None]  # B's old cell linked to the front's new one
        b, c = np.nonzero(G)
        if len(b) > self.many:
            return self.advance_table(G, a, a1)
        LBC = self.LBC
        b1, c1 = self.moveB[b], self.moveC[c]  # (state, move)
        # each relay's move alone first (linked to the other's old cell, B to the front before and after),
        # then the new cells together for the pairs of moves left
        ok_b = LBC[b1, c[:, None]] & (self.linkB[a1] & self.linkB[a])[b1]
        ok_c = LBC[b[:, None], c1]
        if a1 in self.posC:
            ok_c &= c1 != self.posC[a1]
        s, i, j = np.nonzero(ok_b[:, :, None] & ok_c[:, None, :])
        new_b, new_c = b1[s, i], c1[s, j]
        both = LBC[new_b, new_c]
        nxt = np.zeros((nb + 1, nc + 1), dtype=bool)
        nxt[new_b[both], new_c[both]] = True
        return nxt

    def advance_table(self, G, a, a1):
        """advance over the whole table (G: the states held whose B is linked to the front's new cell): per move
        of B the new cells b1 whose old cell (b1's neighbour) held a state with C's old cell linked to b1, then
        some move of C (one product with C's move matrix, symmetric) whose new cell is linked to B's old cell."""
        nb, nc, LBC = self.nb, self.nc, self.LBC
        G = np.vstack([G, np.zeros((1, nc), dtype=bool)])  # the padding row: B off its cells, no state
        rows = np.nonzero((self.linkB[a1] & self.linkB[a])[:nb])[0]  # B's new cells linked to the front, both ends
        out = np.zeros((len(rows), nc), dtype=bool)
        for db in range(self.moveB.shape[1]):
            old_b = self.moveB[rows, db]  # per new cell b1 of B, the old cell b with b1 among b's moves
            moved_b = (G[old_b] & LBC[rows, :nc]).astype(np.float32)  # (b1, C's old cell)
            out |= ((moved_b @ self.nearC) > 0) & LBC[old_b, :nc]
        out &= LBC[rows, :nc]
        if a1 in self.posC:
            out[:, self.posC[a1]] = False
        nxt = np.zeros((nb + 1, nc + 1), dtype=bool)
        nxt[rows, :nc] = out
        return nxt
