"""Fleets short of relays: the tethered sweeps of the fleet planner and the relay lower bound on poses (no
roscore). The 3 x 1,000 figures come from benchmarks/planner_benchmark.py."""
from pegasus_ros.planning import PlannerConfig, check_plan, plan_coverage
from pegasus_ros.planning.bounds import relay_lower_bound
from pegasus_ros.planning.geometry import generate_viewpoints
from pegasus_ros.planning.model import CoverageProblem
from pegasus_ros.planning.planner import start_cells

L_REGION = [(0, 0), (120, 0), (120, 40), (40, 40), (40, 120), (0, 120)]


def square(w, h):
    return [(0.0, 0.0), (w, 0.0), (w, h), (0.0, h)]


def config(n, mesh, height, **params):
    # every drone at one height (altitude_step 0): the distances in these tests' comments are computed so; the
    # stagger margin is tested in test_planner_constraints.py
    params.setdefault('altitude_step', 0)
    return PlannerConfig(agents=['uav%d' % i for i in range(n)], mesh_distance=mesh, agents_hover_height=height,
                         algorithm='fleet', **params).validated()


def bound_of(polygon, cfg):
    problem = CoverageProblem(generate_viewpoints(polygon, cfg.grid_size, max_cells=cfg.max_cells), cfg)
    return relay_lower_bound(problem, start_cells(problem, []), problem.reachable_cells())


def assert_complete_and_valid(result, cfg):
    assert check_plan(result.paths, cfg, grid_size=result.grid_size, viewpoints=result.viewpoints) == []
    assert result.stats['covered'] == result.stats['reachable']
    assert set(result.uncovered) == set(result.unreachable)


def test_two_drones_on_a_corridor_are_planned_one_pose_above_the_relay_bound():
    # mesh 40 m at 20 m: the station links x <= 25 (3 cells), the relay at x = 25 supports x = 35 .. 65 (4 far
    # cells), nothing beyond. The far cells take 4 distinct indices from index 2 on (d = 2: 15 -> 35), so the
    # coverer's path has >= 6 poses; a relay parked at x = 25 supports all 4, so the count gives it nothing, but
    # its path reaches x = 25, one move from the start at x = 15: >= 2 poses, 8 in all. The planner flies 9:
    # the bound lets both drones start from x = 15, while one of them starts at x = 5
    cfg = config(2, 40, 20)
    bound = bound_of(square(200, 10), cfg)
    assert (bound['far'], bound['d'], bound['M'], bound['L'], bound['L_crossing'], bound['bound']) == (
        4, 2, [4], [1, 6], [2, 6], 8)
    result = plan_coverage(square(200, 10), cfg)
    assert_complete_and_valid(result, cfg)
    assert result.stats['reachable'] == 7 and len(result.unreachable) == 20 - 7
    assert result.stats['total_poses'] == 9


def test_three_drones_short_of_relays_plan_with_a_tethered_sweep():
    # 100 x 100 m, mesh 40 m at 30 m: 45 of the 77 reachable viewpoints are 3 hops out, so two drones are the
    # third's chain whenever it is there. The greedy variants take 194 poses; the tethered sweep, where the
    # relays cover the viewpoints near the chain while the front works, fewer
    cfg = config(3, 40, 30)
    result = plan_coverage(square(100, 100), cfg)
    assert_complete_and_valid(result, cfg)
    assert result.stats['reachable'] == 77
    assert 'tether' in result.stats['variant']
    bound = bound_of(square(100, 100), cfg)
    assert bound['far'] == 45 and bound['bound'] == 93
    assert bound['bound'] <= result.stats['total_poses'] <= 2.05 * 77


def test_on_the_issues_square_at_mesh_40_no_plan_can_take_1_15_x_the_reachable_viewpoints():
    # issue 16's 320 x 320 m square (1,024 viewpoints) with 3 drones at the thesis' simulated mesh range: the
    # bound is above 1.15 x the 79 reachable viewpoints (90.85), so that figure is out of reach there
    cfg = config(3, 40, 30)
    bound = bound_of(square(320, 320), cfg)
    assert bound['trivial'] == 79 and bound['bound'] == 98 > 1.15 * 79
    result = plan_coverage(square(320, 320), cfg)
    assert_complete_and_valid(result, cfg)
    assert result.stats['viewpoints'] == 1024 and result.stats['reachable'] == 79
    assert result.stats['total_poses'] >= bound['bound']


def test_the_crossing_bound_counts_the_flight_between_the_ends_of_the_ring():
    # 100 x 100 m, mesh 40 m at 30 m: the count gives the first relay 3 + 6 + 1 = 10 poses (3 moves to the
    # nearest far cell, the 6 far cells the best hop-1 cell (1, 1) cannot support). Those 6 lie at both ends
    # of the ring, no two adjacent and 4 apart between the ends for any drone of the chain, 7 moves from the
    # starts: 7 + 5 + 5 + 2 = 19 with (1, 1); the best parking cell for the crossing bound, (2, 0), leaves 8
    # adjacent far cells on one side, 6 moves out: 6 + 7 + 2 = 15. The second relay's 25 become 30
    cfg = config(3, 40, 30)
    bound = bound_of(square(100, 100), cfg)
    assert (bound['L'], bound['L_crossing']) == ([10, 25, 48], [15, 30, 48])
    assert bound['bound'] == sum(bound['L_crossing']) > sum(bound['L'])


def test_relay_bound_below_the_plans_and_trivial_with_enough_relays():
    for polygon, cfg in ((L_REGION, config(3, 40, 20)), (square(150, 150), config(2, 75, 30)),
                         (square(100, 100), config(3, 40, 30, transition_check='poses'))):
        bound = bound_of(polygon, cfg)
        result = plan_coverage(polygon, cfg)
        assert_complete_and_valid(result, cfg)
        assert bound['trivial'] == result.stats['reachable']
        assert result.stats['reachable'] <= bound['bound'] <= result.stats['total_poses']
    # 3 drones, mesh 75 m on 100 x 100 m: two hops reach every viewpoint, no relay bound beyond the trivial one
    bound = bound_of(square(100, 100), config(3, 75, 30))
    assert bound == {'bound': 100, 'trivial': 100}
    # other mesh rules: only the trivial bound
    assert 'far' not in bound_of(square(100, 100), config(3, 40, 30, mesh_constraint='pairwise'))


def test_tethered_sweeps_stay_within_the_memory_estimate():
    # the estimate (budget.py) is what the planner refuses by: the tethered sweeps' blocks are in it
    import tracemalloc
    cfg = config(3, 75, 20)
    tracemalloc.start()
    try:
        result = plan_coverage(square(200, 200), cfg)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert 'tether' in result.stats['variant']
    assert_complete_and_valid(result, cfg)
    assert peak <= result.stats['memory_estimate_mb'] * 1024 * 1024
