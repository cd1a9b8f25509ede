"""The chain sweeps of the fleet planner (planning/chain.py) for 3 drones short of relays (no roscore): the
front's route first, the two relays by dynamic programming, parked for good. The 3 x 1,000 figures come from
benchmarks/planner_benchmark.py."""
import itertools

import numpy as np

from pegasus_ros.planning import PlannerConfig, chain, check_plan, plan_coverage
from pegasus_ros.planning.bounds import relay_lower_bound
from pegasus_ros.planning.fleet import FleetPlanner
from pegasus_ros.planning.geometry import generate_viewpoints
from pegasus_ros.planning.model import CoverageProblem
from pegasus_ros.planning.planner import PER_DRONE_STATION_LINKS, start_cells

SQUARE = [(0.0, 0.0), (100.0, 0.0), (100.0, 100.0), (0.0, 100.0)]


def config(**params):
    # every drone at one height (altitude_step 0), as test_planner_tether.py: mesh 40 m at 30 m on 100 x 100 m,
    # 45 of the 77 reachable viewpoints 3 hops out
    params.setdefault('altitude_step', 0)
    params.setdefault('mesh_distance', 40)
    return PlannerConfig(agents=['uav0', 'uav1', 'uav2'], agents_hover_height=30, algorithm='fleet',
                         **params).validated()


def assert_complete_and_valid(result, cfg):
    assert check_plan(result.paths, cfg, grid_size=result.grid_size, viewpoints=result.viewpoints) == []
    assert result.stats['covered'] == result.stats['reachable']
    assert set(result.uncovered) == set(result.unreachable)


def test_chain_sweep_parks_both_relays_and_beats_the_tethered_sweep(monkeypatch):
    cfg = config()
    result = plan_coverage(SQUARE, cfg)
    assert_complete_and_valid(result, cfg)
    assert result.stats['reachable'] == 77
    assert result.stats['variant'].startswith('tether-chain')
    # the relays park for good: both paths end well before the front's
    front = max(result.stats['path_sizes'])
    assert sorted(result.stats['path_sizes'])[1] < 0.7 * front
    # 124 poses planned (the tethered sweeps and the greedy without the chain sweeps: 155); the relay bound is 83
    monkeypatch.setattr(chain, 'CHAIN_VARIANTS', ())
    without = plan_coverage(SQUARE, cfg)
    assert not without.stats['variant'].startswith('tether-chain')
    assert 83 <= result.stats['total_poses'] < 0.85 * without.stats['total_poses']


def chain_sweeps(polygon, cfg, per_drone_station=False):
    """(problem, start cells, reachable, hop levels, ChainPlanner) as the fleet planner sets them up."""
    problem = CoverageProblem(generate_viewpoints(polygon, cfg.grid_size, max_cells=cfg.max_cells), cfg,
                              per_drone_station=per_drone_station)
    start = start_cells(problem, [])
    reachable = problem.reachable_cells()
    planner = FleetPlanner(problem, cfg)
    planner.dist = planner._distances(reachable)
    planner.base_tree = planner.hop_tree(reachable)
    return problem, start, reachable, planner.base_tree[0], chain.ChainPlanner(planner)


def test_chain_sweep_alone_is_valid_and_covers_every_reachable_viewpoint():
    cfg = config(transition_check='any_timing')
    problem, start, reachable, level, sweeps = chain_sweeps(SQUARE, cfg)
    pairs = sweeps.candidates(level)
    assert len(pairs) == chain.CANDIDATES
    for (c1, c2), (_label, park_ratio, slack, search) in itertools.product(pairs, chain.CHAIN_VARIANTS):
        assert level[c1] == 1 and level[c2] == 2 and problem.link[c1, c2]
        paths = sweeps.simulate(start, reachable, level, c1, c2, park_ratio, slack, search)
        assert paths is not None
        assert set(c for p in paths for c in p) >= set(int(c) for c in reachable.nonzero()[0])
        assert [p[0] for p in paths] == list(start)
        poses = {agent: [tuple(problem.xy[c]) + (30.0,) for c in p] for agent, p in zip(cfg.agents, paths)}
        assert check_plan(poses, cfg, grid_size=cfg.grid_size, viewpoints=problem.xy) == []
        bound = relay_lower_bound(problem, start, reachable)['bound']
        assert bound <= sum(len(p) for p in paths) <= 1.7 * int(reachable.sum())


def test_chain_sweep_over_its_table_bound_is_skipped(monkeypatch):
    # feasible sets larger than MAX_TABLE_BYTES are refused up front: the variant is skipped, the other variants
    # still plan (the tethered sweep's 155 poses)
    monkeypatch.setattr(chain, 'MAX_TABLE_BYTES', 1000)
    cfg = config()
    result = plan_coverage(SQUARE, cfg)
    assert_complete_and_valid(result, cfg)
    assert not result.stats['variant'].startswith('tether-chain')
    assert result.stats['total_poses'] > 1.6 * 77


def test_chain_sweep_only_for_rule_connected():
    # its chain station - C - B - front is the rule connected's; pairwise needs every two drones linked
    cfg = config(mesh_constraint='pairwise')
    result = plan_coverage(SQUARE, cfg)
    assert_complete_and_valid(result, cfg)
    assert 'chain' not in result.stats['variant']


# 160 x 160 m at mesh 60 m: along the ring's outer edge the relays are pinned to one position per front cell, and
# some moves of the front's lanes cannot be supported however long it waits
WIDE = [(0.0, 0.0), (160.0, 0.0), (160.0, 160.0), (0.0, 160.0)]


def test_chain_sweep_detours_where_waiting_frees_nothing(monkeypatch):
    cfg = config(mesh_distance=60)
    result = plan_coverage(WIDE, cfg)
    assert_complete_and_valid(result, cfg)
    assert result.stats['variant'].startswith('tether-chain')
    # without detours the waits cannot repair the route: every chain sweep fails (351 poses with the others)
    monkeypatch.setattr(chain, 'MAX_DETOUR', 0)
    without = plan_coverage(WIDE, cfg)
    assert_complete_and_valid(without, cfg)
    assert not without.stats['variant'].startswith('tether-chain')
    assert result.stats['total_poses'] < 0.9 * without.stats['total_poses']


def test_beam_search_places_the_relays_better_than_the_greedy():
    cfg = config(mesh_distance=60)
    problem, start, reachable, level, sweeps = chain_sweeps(WIDE, cfg)
    c1, c2 = sweeps.candidates(level)[0]
    poses = {}
    for search in ('greedy', 'beam'):
        paths = sweeps.simulate(start, reachable, level, c1, c2, 2.0, 10, search)
        assert set(c for p in paths for c in p) >= set(int(c) for c in reachable.nonzero()[0])
        plan = {agent: [tuple(problem.xy[c]) + (30.0,) for c in p] for agent, p in zip(cfg.agents, paths)}
        assert check_plan(plan, cfg, grid_size=cfg.grid_size, viewpoints=problem.xy) == []
        poses[search] = sum(len(p) for p in paths)
    # (measured: 308 and 293 poses before the improvement pass)
    assert poses['beam'] < 0.97 * poses['greedy']


def test_greedy_takes_over_where_the_beam_finds_nothing(monkeypatch):
    cfg = config()
    monkeypatch.setattr(chain.ChainPlanner, '_beam', lambda self, *args: None)
    result = plan_coverage(SQUARE, cfg)
    assert_complete_and_valid(result, cfg)
    assert result.stats['variant'].startswith('tether-chain')
    assert result.stats['total_poses'] <= 0.85 * 155  # the plan without the chain sweeps: 155 poses



def test_relay_reach_over_the_whole_table_matches_state_by_state():
    # the repair's step goes over the whole (B x C) table when the relay states are many (DENSE_SHARE); from the
    # same states both ways must reach the same states, for front moves all over the region and tables from
    # nearly empty to full
    cfg = config(mesh_distance=60)
    problem, start, reachable, level, sweeps = chain_sweeps(WIDE, cfg)
    reach = chain.RelayReach(problem.link, *sweeps._tables(level))
    rng = np.random.default_rng(5)
    front = np.nonzero(level > 0)[0]
    compared = reached = 0
    for a in rng.choice(front, 60, replace=False):
        for a1 in set(int(q) for q in problem.neighbour_array[a] if q >= 0 and level[q] > 0):
            F = np.zeros((reach.nb + 1, reach.nc + 1), dtype=bool)
            F[:reach.nb, :reach.nc] = rng.random((reach.nb, reach.nc)) < rng.choice([0.002, 0.05, 0.5, 1.0])
            reach.many = 10 ** 9  # state by state
            by_state = reach.advance(F, int(a), a1)
            reach.many = -1  # over the whole table
            by_table = reach.advance(F, int(a), a1)
            assert np.array_equal(by_state, by_table)
            compared += 1
            reached += int(by_state.any())
    assert compared > 300 and reached > 100


def test_repair_over_the_whole_table_matches_the_repair_state_by_state(monkeypatch):
    # the repair's step goes over the whole (B x C) table when the relay states are many (DENSE_SHARE); both ways
    # must give the same route, waits and detours included
    cfg = config(mesh_distance=60)
    problem, start, reachable, level, sweeps = chain_sweeps(WIDE, cfg)
    routes = {}
    for share in (1, 10 ** 9):  # never, always over the whole table
        monkeypatch.setattr(chain, 'DENSE_SHARE', share)
        routes[share] = []
        for c1, c2 in sweeps.candidates(level):
            groups, regions = sweeps.groups(level, c1, c2), sweeps.regions(level, c1, c2)
            route, _firsts = sweeps.route(start[0], groups, regions)
            repaired = sweeps.repair(route, start[1], start[2], level)
            assert repaired is not None and len(repaired) > len(route)  # it inserted waits or detours
            routes[share].append(repaired)
    assert routes[1] == routes[10 ** 9]


def test_backward_feasible_sets_follow_their_recursion():
    # S[mode, k] from S[:, k + 1] state by state, as the backward pass defines it (modes: 0 both relays move,
    # 1 C parked, 2 both parked), on the chain sweep's own route with its parking deadlines
    cfg = config()
    problem, start, reachable, level, sweeps = chain_sweeps(SQUARE, cfg)
    c1, c2 = sweeps.candidates(level)[0]
    sweeps.after, sweeps.level = (problem.station_ok | problem.link[c1] | problem.link[c2]) & (level > 0), level
    route, kC, kB = sweeps._route_and_parking(start[0], start[1], start[2], sweeps.groups(level, c1, c2),
                                              sweeps.regions(level, c1, c2), level)
    kC, kB = kC + 4, kB + 4
    S = sweeps.backward(route, kC, kB, level)
    tables = sweeps._tables(level)
    B, C, moveB, moveC, LBC = tables.B, tables.C, tables.moveB, tables.moveC, tables.LBC
    link = problem.link
    rng = np.random.default_rng(3)
    held = 0
    for k in sorted(set(rng.choice(len(route) - 1, 12, replace=False)) | {kC - 1, kB - 1}):
        a0, a1 = route[k], route[k + 1]
        for b, c in itertools.product(range(len(B)), range(len(C))):
            valid = link[a0, B[b]] and LBC[b, c] and C[c] != a0
            moves_b = [b1 for b1 in moveB[b] if b1 < len(B) and link[a0, B[b1]] and LBC[b1, c]]
            nxt = S[:, k + 1]
            expected = [
                valid and link[a1, B[b]] and k < kC and any(
                    LBC[b, c1] and nxt[:, b1, c1].any() for b1 in moves_b for c1 in moveC[c] if c1 < len(C)),
                valid and link[a1, B[b]] and k < kB and any(nxt[1:, b1, c].any() for b1 in moves_b),
                valid and bool(nxt[2, b, c]),
            ]
            assert list(S[:, k, b, c]) == expected, (k, b, c)
            held += sum(expected)
    assert held > 100


def test_chain_sweep_gives_the_station_link_to_a_drone_that_has_it(monkeypatch):
    # at the controller's staggered heights (altitude_step 2 m) the one-height plan breaks and the plan with each
    # drone's station links from its own height is kept: only the lowest drone reaches every hop-1 cell from the
    # station, so C, the chain's station link, must be that drone
    cfg = config(altitude_step=2.0)
    result = plan_coverage(SQUARE, cfg)
    assert_complete_and_valid(result, cfg)
    assert result.stats['altitude_model'] == PER_DRONE_STATION_LINKS
    assert result.stats['variant'].startswith('tether-chain')  # (104 poses for the 71 reachable viewpoints)

    def nearest_first(self, start, first):  # the roles without that rule: the checker refuses every chain sweep
        front = min(range(len(start)), key=lambda a: (int(self.fp.dist[start[a], first].min()), a))
        return (front,) + tuple(a for a in range(len(start)) if a != front)

    monkeypatch.setattr(chain.ChainPlanner, 'roles', nearest_first)
    without = plan_coverage(SQUARE, cfg)
    assert_complete_and_valid(without, cfg)
    assert not without.stats['variant'].startswith('tether-chain')  # (the tethered sweeps: 128 poses)
    assert result.stats['total_poses'] < 0.9 * without.stats['total_poses']


def test_roles_give_c_to_the_only_drone_with_every_station_link():
    # each drone's station links from its own height: only drone 0, the lowest, has them all. When it is also
    # the nearest to the front's first target it is C nonetheless, and the nearer of the others is the front
    cfg = config(altitude_step=2.0)
    problem, start, reachable, level, sweeps = chain_sweeps(SQUARE, cfg, per_drone_station=True)
    links = problem.station_by_agent.sum(axis=0)
    assert links[0] > links[1] >= links[2]
    front, b, c = sweeps.roles(start, np.array([start[0]]))
    assert c == 0
    nearer = min((1, 2), key=lambda a: (int(sweeps.fp.dist[start[a], start[0]]), a))
    assert (front, b) == (nearer, 3 - nearer)
    # at one height every drone has them all: the nearest is the front, C the last of the others
    problem, start, reachable, level, sweeps = chain_sweeps(SQUARE, config())
    assert sweeps.roles(start, np.array([start[0]])) == (0, 1, 2)
