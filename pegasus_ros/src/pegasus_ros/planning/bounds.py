"""Lower bounds on the poses of any plan, under the planners' own counting (``total_poses``).

A plan's poses are the sum of its path lengths; a drone's path runs from its start (index 0) to its last move,
after which it hovers for free. So a drone that waits and moves again pays one pose per index it waits.

**Trivial bound**: every reachable viewpoint needs a pose of its own: poses >= reachable.

**Relay bound** (rule ``connected``, n = 2 or 3 drones short of relays, i.e. some viewpoint at hop level n from
the station over the mesh links): call F the viewpoints at hop n (the *far* ones, H of them).

1. A drone on a far cell needs the n - 1 others as its chain, one at each hop level 1 .. n - 1, so at most one
   drone is on a far cell at any index: the far cells are first visited at H distinct indices.
2. No drone can be on a far cell before index d, the fewest grid moves from a start cell to a far cell (the
   Chebyshev distance, or Manhattan with four directions: a lower bound of the moves).
3. Sort the path lengths L_1 <= ... <= L_n. From index L_j - 1 on, the j drones with the shortest paths stay at
   their last cells, so the far cells visited from then on are within what a chain through those fixed cells
   can support: at most M_j of them (M_j: the largest such count over all placements of j fixed drones,
   computed exactly for j = 1, 2 below). The other far cells are visited before, at distinct indices from d on.

Hence L_n >= d + H and L_j >= d + H + 1 - M_j, and poses >= max(reachable, sum_j L_j). For 3 drones:
M_1 = the far cells within two links of one station-linked cell (or one link of a hop-2 cell), M_2 = the far
cells linked to one hop-2 cell that is linked to a station-linked cell.

**Crossing bound** (sharper, same setting). Step 3 counts the far cells a parked relay cannot support but not
where they lie: with the best parking cell they lie at both ends of the ring, and the fleet must cross between
the two ends before the relay can park. For a far cell a, the other n - 1 drones are its chain while a drone
is on a (one at each hop level, linked), so a drone that visits a far cell b after a visit to a at index t was
at index t on a or on a chain cell of a, and needs at least delta(a, b) = min over those cells y of the grid
distance from y to b (Chebyshev, Manhattan with four directions: a lower bound of the moves) more indices.
For a set U of far cells that must all be visited before some index, at distinct indices: the first visit is
not before d(U) (the fewest moves from a start cell to a cell of U), and cutting U's minimum spanning tree over
min(delta(a, b), delta(b, a)) at a weight w leaves k components, between which any visiting order switches at
least k - 1 times, each switch taking at least w indices: the last visit is at least d(U) + |U| - 1 + max over w
of (k(w) - 1)(w - 1).
With g(U) that figure + 2 (a visit at the index a relay reaches its last cell is one its parked cell supports):

- L_1 >= min over the first relay's last cell p of g(F minus what a chain through p supports), and >= the
  moves from a start to p + 1 (its path reaches p);
- L_2 >= min over the hop-2 cell q of the two parked relays (with a hop-1 cell linked to it) of
  g(F minus the far cells linked to q) (the first relay's unsupported cells are among these), likewise;
- parked anywhere else a relay supports at most its own cell (L_1 >= d + H; two: L_2 >= d + H - 1);
- L_n >= d + H as above; and poses >= the sum, minimised jointly over (p, q) for 3 drones.

The bound reported is the larger of the two sums. Both ignore that the relays fly out with the front, its
waits and the viewpoints left to image nearer the station, so they are optimistic: what can be proven
cheaply, not the best plan.
"""
import numpy as np
from scipy.sparse.csgraph import minimum_spanning_tree


def hop_levels(problem, reachable):
    """Hop level (1 = linked to the station) of each reachable cell over the mesh links; 0 elsewhere."""
    level = np.zeros(problem.V, dtype=np.int64)
    current = problem.station_ok & reachable
    seen = current.copy()
    h = 1
    while current.any():
        level[current] = h
        current = problem.link[current].any(axis=0) & reachable & ~seen
        seen |= current
        h += 1
    return level


def relay_lower_bound(problem, start, reachable):
    """{'bound': poses, 'trivial': reachable count, and for the relay bound 'far', 'd', 'M', 'L'} for the
    problem's drones starting at ``start`` (cells). The relay bound applies to rule ``connected`` with 2 or 3
    drones that have far cells; otherwise the bound is the trivial one."""
    n = problem.n_agents
    total = int(reachable.sum())
    out = {'bound': total, 'trivial': total}
    if problem.rule.mode != 'connected' or n not in (2, 3):
        return out
    level = hop_levels(problem, reachable)
    far = level == n
    H = int(far.sum())
    if H == 0:
        return out
    ij = problem.ij
    gap = np.abs(ij[far][:, None, :] - ij[list(start)][None, :, :])
    d = int((gap.max(axis=2) if problem.config.num_directions == 9 else gap.sum(axis=2)).min())
    link = problem.link
    if n == 2:
        # one fixed drone: on a station-linked cell, the far cells linked to it
        M = [int(max((link[p] & far).sum() for p in np.nonzero(level == 1)[0]))]
    else:
        two = [int((link[q] & far).sum()) for q in np.nonzero(level == 2)[0]]
        one = [int((link[link[p]].any(axis=0) & far).sum()) for p in np.nonzero(level == 1)[0]]
        M = [max(one + two), max(two)]
    # (a relay that can support every far cell from where it parks gets no bound from the count: 1)
    L = [max(1, d + H + 1 - m) if m < H else 1 for m in M] + [d + H]
    out.update(far=H, d=d, M=M, L=L, bound=max(total, sum(L)))
    crossing = _crossing_bound(problem, start, level, n)
    out.update(L_crossing=crossing, bound=max(out['bound'], sum(crossing)))
    return out


def _chain_cells(level, link, n):
    """Rows: the far cells (level n); columns: all cells. True where another drone can be while a drone is on
    the far cell: its chain's cells, one per hop level 1 .. n - 1, each linked to the next."""
    far = level == n
    hop1 = level == 1
    if n == 2:
        return link[far] & hop1[None, :]
    hop2 = link[far] & (level == 2)[None, :]
    via = (hop2.astype(np.float32) @ link.astype(np.float32)) > 0  # linked to one of those hop-2 cells
    return hop2 | (via & hop1[None, :])


def _crossing_bound(problem, start, level, n):
    """[L_1, .., L_n] of the crossing bound (module docstring) for 2 or 3 drones with far cells."""
    link, ij = problem.link, problem.ij
    far = np.nonzero(level == n)[0]
    H = len(far)
    chain = _chain_cells(level, link, n)

    def moves(a, b):
        """Fewest grid moves between the cells of a (rows) and b (columns), ignoring the region's shape."""
        gap = np.abs(ij[a][:, None, :] - ij[b][None, :, :])
        return gap.max(axis=2) if problem.config.num_directions == 9 else gap.sum(axis=2)

    # delta[a, b]: the fewest moves after a visit to far cell a before a visit to far cell b
    delta = np.empty((H, H), dtype=np.int64)
    for a in range(H):
        delta[a] = moves(np.append(np.nonzero(chain[a])[0], far[a]), far).min(axis=0)
    step = np.maximum(1, np.minimum(delta, delta.T))
    np.fill_diagonal(step, 0)  # no edge (the spanning tree's zeros)
    out = moves(np.arange(problem.V), list(start)).min(axis=1)  # moves from the nearest start
    reach = out[far]

    def g(unsupported):
        """The index bound g(U) for the far cells (positions in ``far``) of the mask ``unsupported``."""
        members = np.nonzero(unsupported)[0]
        if len(members) == 0:
            return 1
        weights = minimum_spanning_tree(step[np.ix_(members, members)]).data if len(members) > 1 else []
        switches = max([int((weights >= w).sum()) * (w - 1) for w in set(int(x) for x in weights)] or [0])
        return int(reach[members].min()) + len(members) - 1 + switches + 2

    d = int(reach.min())
    last = d + H
    # a relay parked anywhere else supports at most its own cell: at least H - 1 cells unsupported, g without
    # crossings; two relays parked without a linked hop-1 / hop-2 pair: at most two
    elsewhere_first, elsewhere_second = d + H, d + H - 1
    # a relay's path also reaches the cell it parks on: L >= the moves from a start to it + 1
    if n == 2:
        firsts = [max(g(~link[p][far]), out[p] + 1) for p in np.nonzero(level == 1)[0]]
        return [min(firsts + [elsewhere_first]), last]
    first = {int(p): g(~link[link[p] & (level == 2)].any(axis=0)[far]) for p in np.nonzero(level == 1)[0]}
    second = {int(q): g(~link[q][far]) for q in np.nonzero(level == 2)[0]}
    alone = [max(v, out[c] + 1) for c, v in list(first.items()) + list(second.items())]
    best = (min(alone + [elsewhere_first]), elsewhere_second)
    for q, by_q in second.items():
        ones = [p for p in first if link[p, q]]
        if not ones:
            continue
        # hop-1 cell p first and q second, or q first (it alone supports what the pair does) and p second
        pairs = [(max(first[p], out[p] + 1), max(by_q, out[q] + 1)) for p in ones]
        pairs += [(max(by_q, out[q] + 1), max(by_q, out[p] + 1)) for p in ones]
        pair = min(pairs, key=sum)
        if sum(pair) < sum(best):
            best = pair
    return [int(best[0]), int(best[1]), last]
