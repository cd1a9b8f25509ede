"""The fleet planner, the memory bound and the choice of algorithm (no roscore).

Small-to-medium cases that plan in seconds; the 10 x 1,000 figures come from benchmarks/planner_benchmark.py.
"""
import tracemalloc

import pytest

from pegasus_ros.planning import PlannerConfig, PlanningError, check_plan, plan_coverage
from pegasus_ros.planning.budget import choose_algorithm, require_memory

L_REGION = [(0, 0), (120, 0), (120, 40), (40, 40), (40, 120), (0, 120)]


def square(w, h):
    return [(0.0, 0.0), (w, 0.0), (w, h), (0.0, h)]


def drones(n):
    return ['uav%d' % i for i in range(n)]


def assert_complete_and_valid(result, cfg, ratio):
    cfg = cfg.validated()
    assert check_plan(result.paths, cfg, grid_size=result.grid_size, viewpoints=result.viewpoints) == []
    stats = result.stats
    assert stats['covered'] == stats['reachable']  # every viewpoint some configuration reaches is visited
    assert set(result.uncovered) == set(result.unreachable)
    assert stats['total_poses'] <= ratio * stats['reachable']


def test_ten_drones_plan_the_square_that_exhausted_the_lockstep_memory():
    # the issue: 10 drones x 100 viewpoints asked numpy for 6.26 GiB with the lockstep search
    cfg = PlannerConfig(agents=drones(10), mesh_distance=75, algorithm='fleet')
    result = plan_coverage(square(100, 100), cfg)
    assert result.stats['algorithm'] == 'fleet'
    assert_complete_and_valid(result, cfg, 1.35)


@pytest.mark.parametrize('n, ratio', [(5, 1.3), (8, 1.25)])
def test_fleet_covers_a_medium_square_with_relays(n, ratio):
    # 200 x 200 m from a corner station: the far corner needs relays (hop 1 ends 68.7 m from the station)
    cfg = PlannerConfig(agents=drones(n), mesh_distance=75)
    result = plan_coverage(square(200, 200), cfg)
    assert result.stats['algorithm'] == 'fleet'
    assert result.stats['reachable'] == 400
    assert_complete_and_valid(result, cfg, ratio)


def test_fleet_on_an_l_shaped_region_with_the_thesis_range():
    # with 40 m of range at one height (altitude_step 0, as the thesis) both arms' ends need all four drones in a
    # chain: the chain has to come back from one arm to reach the other (with the 2 m stagger the links of exactly
    # 40 m are lost and the plan takes more poses, doc/planner-scaling.md)
    cfg = PlannerConfig(agents=drones(4), mesh_distance=40, algorithm='fleet', altitude_step=0)
    result = plan_coverage(L_REGION, cfg)
    assert result.stats['viewpoints'] == 80
    assert_complete_and_valid(result, cfg, 2.0)


def test_fleet_reports_the_end_of_a_corridor_out_of_reach():
    # 3 drones, mesh 75 m, 30 m high: hop 1 reaches x = 65 (68.7 m), each relay 75 m more from a viewpoint:
    # x = 135, then x = 205
    cfg = PlannerConfig(agents=drones(3), mesh_distance=75, algorithm='fleet')
    result = plan_coverage(square(600, 20), cfg)
    assert result.stats['reachable'] == 2 * 21 and len(result.unreachable) == 120 - 42
    assert min(x for x, _ in result.unreachable) == 215.0
    assert '78 unreachable' in result.summary()
    assert_complete_and_valid(result, cfg, 2.0)


def test_fleet_keeps_the_other_mesh_rules_and_four_directions():
    for params in (dict(mesh_constraint='pairwise', station_distance='ground'), dict(num_directions=4),
                   dict(transition_check='synchronous'), dict(transition_check='poses')):
        cfg = PlannerConfig(agents=drones(4), mesh_distance=60, algorithm='fleet', **params)
        result = plan_coverage(square(80, 80), cfg)
        assert_complete_and_valid(result, cfg, 1.6)


def test_auto_runs_both_planners_on_small_problems_and_the_fleet_planner_on_large_ones():
    small = PlannerConfig(mesh_distance=40).validated()
    assert choose_algorithm(small, 25, 3) == ['fleet', 'lockstep']
    assert choose_algorithm(small, 1000, 3) == ['fleet']
    assert choose_algorithm(PlannerConfig(agents=drones(6)).validated(), 25, 6) == ['fleet']
    assert choose_algorithm(PlannerConfig(algorithm='thesis').validated(), 1000, 3) == ['thesis']
    result = plan_coverage(square(50, 50), PlannerConfig(mesh_distance=40))
    assert any('auto: fleet and lockstep' in n for n in result.notes)
    assert result.stats['total_poses'] <= 40 and result.uncovered == []


def test_too_many_drones_for_the_lockstep_search_are_refused_before_allocating():
    cfg = PlannerConfig(agents=drones(10), mesh_distance=75, algorithm='lockstep')
    tracemalloc.start()
    try:
        with pytest.raises(PlanningError) as error:
            plan_coverage(square(100, 100), cfg)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    message = str(error.value)
    assert 'max_memory_mb' in message and 'joint moves' in message and 'fleet' in message
    assert peak < 20 * 1024 * 1024  # refused from the size alone


def test_a_grid_too_large_for_the_memory_limit_is_refused_with_the_grid_size_to_use():
    cfg = PlannerConfig(agents=drones(10), mesh_distance=75, max_cells=100000, max_memory_mb=64)
    tracemalloc.start()
    try:
        with pytest.raises(PlanningError) as error:
            plan_coverage(square(1000, 1000), cfg)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    message = str(error.value)
    assert '10000 viewpoints' in message and 'coarser grid' in message and 'max_memory_mb 64' in message
    assert peak < 32 * 1024 * 1024
    # and the estimate's advice works: that many viewpoints fit
    fit = int(message.split('grid_size about ')[1].split(' times larger, ')[1].split(' ')[0])
    require_memory(cfg.validated(), fit, 10, 'fleet')


def test_default_memory_limit_accepts_the_issue_sizes_and_stays_under_two_gib():
    cfg = PlannerConfig().validated()
    for V, n in ((1000, 10), (3000, 10), (1000, 3)):
        assert require_memory(cfg, V, n, 'fleet') < 2 * 1024 ** 3 - 300 * 1024 ** 2
