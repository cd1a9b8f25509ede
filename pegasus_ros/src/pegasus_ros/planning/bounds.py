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

The bound ignores that the relays must also fly out and that the far cells cannot all be visited one per index,
so it is optimistic; it is what can be proven cheaply, not the best plan.
"""
import numpy as np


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
    L = [max(1, d + H + 1 - m) for m in M] + [d + H]
    out.update(far=H, d=d, M=M, L=L, bound=max(total, sum(L)))
    return out
