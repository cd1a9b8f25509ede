"""Mesh rules, reachability and the plan checker on hand-made states (no roscore)."""
import dataclasses
import itertools
import random
import time

import numpy as np
import pytest

from pegasus_ros.planning import (
    CoverageProblem,
    MeshRule,
    PlannerConfig,
    PlanningError,
    check_plan,
    generate_viewpoints,
)
from pegasus_ros.planning.fleet import FleetPlanner
from pegasus_ros.planning.planner import plan_coverage


def config(**kw):
    kw.setdefault('agents_hover_height', 30.0)  # the thesis' simulation
    # every drone at one height: these tests compare the cell tables with the metric rule exactly; the altitude
    # stagger (where the cell tables are a conservative margin) is tested at the end of this file
    kw.setdefault('altitude_step', 0.0)
    return PlannerConfig(**kw).validated()


def test_station_link_3d_ground_and_original_strictness():
    # 3d: sqrt(25^2 + 5^2 + 30^2) = 39.4 <= 40; (25, 15): 43.3 > 40
    rule = MeshRule(config(mesh_distance=40))
    assert rule.station_link(25, 5) and not rule.station_link(25, 15)
    ground = MeshRule(config(mesh_distance=40, station_distance='ground'))
    assert ground.station_link(25, 15) and ground.station_link(35, 15) and not ground.station_link(35, 25)
    # a drone exactly at the range: in range for the thesis rules, out for the original's strict test
    exact = dict(mesh_distance=50, station_distance='ground', agents_hover_height=30)
    assert MeshRule(config(**exact)).station_link(30, 40)
    assert not MeshRule(config(mesh_constraint='original', **exact)).station_link(30, 40)


def test_connected_allows_relays_that_pairwise_refuses():
    chain = [(5, 5), (35, 5), (65, 5)]  # 30 m hops, 60 m end to end
    connected = MeshRule(config(mesh_distance=40))
    pairwise = MeshRule(config(mesh_distance=40, mesh_constraint='pairwise'))
    original = MeshRule(config(mesh_distance=40, mesh_constraint='original'))
    assert connected.violation(chain) is None
    assert 'apart' in pairwise.violation(chain)
    assert original.violation(chain) is None
    broken = [(5, 5), (35, 5), (85, 5)]
    assert 'not connected' in connected.violation(broken)
    assert original.violation(broken) is None  # the original checks only the station
    far = [(45, 45), (55, 45), (65, 45)]
    for rule in (connected, pairwise, original):
        assert rule.violation(far) is not None


@pytest.mark.parametrize('mode', ['connected', 'pairwise', 'original'])
def test_cell_mesh_check_matches_the_metric_rule(mode):
    cfg = config(mesh_distance=40, mesh_constraint=mode)
    grid = generate_viewpoints([(0, 0), (70, 0), (70, 70), (0, 70)], 10)
    problem = CoverageProblem(grid, cfg)
    rule = MeshRule(cfg)
    rng = random.Random(1)
    outcomes = set()
    for _ in range(400):
        cells = tuple(rng.sample(range(problem.V), 3))
        expected = rule.violation([problem.xy[c] for c in cells]) is None
        assert problem.mesh_ok(cells) == expected
        outcomes.add(expected)
    assert outcomes == {True, False}


@pytest.mark.parametrize('mode', ['connected', 'pairwise'])
def test_reachable_cells_match_an_exhaustive_search(mode):
    cfg = config(mesh_distance=25, agents_hover_height=15, mesh_constraint=mode)
    grid = generate_viewpoints([(0, 0), (60, 0), (60, 50), (0, 50)], 10)
    problem = CoverageProblem(grid, cfg)
    truth = np.zeros(problem.V, dtype=bool)
    for cells in itertools.combinations(range(problem.V), 3):
        if problem.mesh_ok(cells):
            truth[list(cells)] = True
    reach = problem.reachable_cells()
    assert truth.any() and not truth.all()
    assert np.array_equal(reach, truth)


@pytest.mark.parametrize('mode', ['connected', 'pairwise'])
def test_reachable_cells_of_four_agents_match_an_exhaustive_search(mode):
    cfg = config(agents=['a', 'b', 'c', 'd'], mesh_distance=22, agents_hover_height=10, mesh_constraint=mode)
    grid = generate_viewpoints([(0, 0), (60, 0), (60, 40), (0, 40)], 10)
    problem = CoverageProblem(grid, cfg)
    truth = np.zeros(problem.V, dtype=bool)
    for cells in itertools.combinations(range(problem.V), 4):
        if problem.mesh_ok(cells):
            truth[list(cells)] = True
    reach = problem.reachable_cells()
    assert truth.any() and not truth.all()
    assert np.array_equal(reach, truth)


def test_hundred_metre_square_with_mesh_40_has_77_cells_a_chain_can_reach():
    grid = generate_viewpoints([(0, 0), (100, 0), (100, 100), (0, 100)], 10)
    reach = CoverageProblem(grid, config(mesh_distance=40)).reachable_cells()
    assert reach.sum() == 77
    assert not reach[grid.index_of[(9, 9)]] and reach[grid.index_of[(9, 2)]]


PATHS_OK = {'a': [(5, 5), (15, 5), (25, 5)], 'b': [(5, 15), (15, 15), (25, 15)]}


def test_checker_accepts_a_valid_plan():
    assert check_plan(PATHS_OK, config(agents=['a', 'b'], mesh_distance=40), grid_size=10) == []


@pytest.mark.parametrize('paths, expected', [
    ({'a': [(5, 5), (15, 5)], 'b': [(25, 5), (15, 5)]}, 'same point'),
    ({'a': [(5, 5), (15, 5)], 'b': [(15, 5), (5, 5)]}, 'swap'),
    ({'a': [(5, 5), (15, 15)], 'b': [(15, 5), (5, 15)]}, 'cross'),
    ({'a': [(5, 5), (5, 5)], 'b': [(15, 5), (15, 5)]}, 'no agent moves'),
    ({'a': [(5, 5), (25, 5)], 'b': [(15, 15), (15, 25)]}, 'jumps'),
    ({'a': [(5, 5), (5, 15)], 'b': [(15, 5), (25, 5), (35, 5), (45, 5)]}, 'mesh'),
])
def test_checker_finds_each_violation(paths, expected):
    problems = check_plan(paths, config(agents=['a', 'b'], mesh_distance=40), grid_size=10)
    assert any(expected in p for p in problems), problems


def test_checker_keeps_a_finished_agent_at_its_last_pose():
    # b's path ends at (15, 5); a arrives there at index 2
    paths = {'a': [(5, 15), (5, 5), (15, 5)], 'b': [(25, 5), (15, 5)]}
    problems = check_plan(paths, config(agents=['a', 'b'], mesh_distance=40), grid_size=10)
    assert any('index 2' in p and 'same point' in p for p in problems), problems
    follow = {'a': [(5, 5), (15, 5), (25, 5)], 'b': [(15, 5), (25, 5), (35, 5)]}
    assert check_plan(follow, config(agents=['a', 'b'], mesh_distance=40), grid_size=10) == []


def test_checker_knows_four_directions_and_viewpoints():
    paths = {'a': [(5, 5), (15, 15)]}
    cfg = config(agents=['a'], num_directions=4, mesh_distance=60)
    assert any('diagonal' in p for p in check_plan(paths, cfg, grid_size=10))
    assert any('not a viewpoint' in p for p in check_plan({'a': [(5, 5), (6, 5)]}, cfg,
                                                          viewpoints=[(5, 5), (15, 5)]))


def test_transition_checks_between_two_indices():
    # station-A-B chain. Parallel moves: in range at both indices and all the way if the drones start together,
    # but not if B could arrive while A has not left (any timing)
    parallel = {'a': [(30, 0), (40, 0)], 'b': [(70, 0), (80, 0)]}
    base = dict(agents=['a', 'b'], mesh_distance=40, station_distance='ground')
    assert check_plan(parallel, config(transition_check='poses', **base)) == []
    assert check_plan(parallel, config(transition_check='synchronous', **base)) == []
    problems = check_plan(parallel, config(transition_check='any_timing', **base))
    assert len(problems) == 1 and 'during the move from index 0' in problems[0] and 'any timing' in problems[0]
    # a straight move ends before a diagonal one: B is at its far end while A is at 71 % of its diagonal
    early = {'a': [(0, 0), (10, 10)], 'b': [(40, 10), (50, 10)]}
    base = dict(agents=['a', 'b'], mesh_distance=41.5, station_distance='ground')
    assert check_plan(early, config(transition_check='poses', **base)) == []
    problems = check_plan(early, config(transition_check='synchronous', **base))
    assert len(problems) == 1 and 'flying together at one speed, between 0 % and 71 %' in problems[0]
    assert check_plan(early, config(transition_check='any_timing', **base))


def test_the_default_checks_transitions_except_for_the_thesis_algorithm():
    assert config().transition_check == 'any_timing'
    assert config(algorithm='thesis').transition_check == 'poses'
    assert config(algorithm='lockstep', transition_check='synchronous').transition_check == 'synchronous'
    with pytest.raises(PlanningError, match='thesis checks the mesh rule at the poses only'):
        config(algorithm='thesis', transition_check='any_timing')


@pytest.mark.parametrize('model', ['any_timing', 'synchronous', 'poses'])
@pytest.mark.parametrize('mode', ['connected', 'pairwise', 'original'])
def test_planner_checks_of_a_joint_step_agree_with_the_plan_checker(model, mode):
    cfg = config(agents=['a', 'b', 'c'], mesh_distance=40, mesh_constraint=mode, transition_check=model)
    grid = generate_viewpoints([(0, 0), (90, 0), (90, 90), (0, 90)], 10)
    problem = CoverageProblem(grid, cfg)
    fleet = FleetPlanner(problem, cfg)
    rule = MeshRule(cfg)
    rng = random.Random(7)
    outcomes = set()
    near = [c for c in range(problem.V) if max(problem.xy[c]) < 50]  # so that every outcome occurs
    for _ in range(400):
        P = rng.sample(near if rng.random() < 0.5 else range(problem.V), 3)
        Q = [int(rng.choice([q for q in problem.neighbour_array[p] if q >= 0])) for p in P]
        if len(set(Q)) < 3:
            continue
        fast = fleet.joint_ok(P, Q)
        assert fast == bool(problem.steps_ok([P], [Q])[0])
        before = [(x, y, 30.0) for x, y in problem.xy[P]]
        after = [(x, y, 30.0) for x, y in problem.xy[Q]]
        exact = rule.violation(after) is None and rule.transition_violation(before, after, model) is None
        if model == 'synchronous':
            assert exact or not fast  # the planners' condition is the stronger one
        else:
            assert fast == exact
        outcomes.add(fast)
    assert outcomes == {True, False}


# -- the controller's altitude stagger: drone i flies at agents_hover_height + altitude_step * i ----------------

def test_check_plan_flies_each_drone_at_its_staggered_height():
    # a relays b: 40.0 m apart on the ground, 40.05 m with 2 m between their heights (range 40)
    paths = {'a': [(10, 0), (20, 0)], 'b': [(50, 0), (60, 0)]}
    base = dict(agents=['a', 'b'], mesh_distance=40, station_distance='ground', transition_check='poses')
    assert check_plan(paths, config(**base)) == []
    problems = check_plan(paths, config(altitude_step=2, **base))
    assert len(problems) == 2 and all('mesh (connected)' in p and 'not connected' in p for p in problems), problems
    # the height comes from the agent's place in config.agents: 39.9 m apart is in range 2 m apart in height
    # (40.0 m) but not 4 m apart (40.1 m)
    near = {'a': [(10, 0), (20, 0)], 'b': [(49.9, 0), (59.9, 0)]}
    assert check_plan(near, config(altitude_step=2, **base)) == []
    base['agents'] = ['a', 'middle', 'b']
    assert len(check_plan(near, config(altitude_step=2, **base))) == 2
    # the station link from the drone's own height (3d): (25, 5) is 39.4 m from the station at 30 m, 42.5 m at
    # 34 m (the third drone's height); (20, 5) is in range at both
    third = {'c': [(20, 5), (25, 5)]}
    base = dict(agents=['a', 'b', 'c'], mesh_distance=40)
    assert check_plan(third, config(**base)) == []
    problems = check_plan(third, config(altitude_step=2, **base))
    assert len(problems) == 1 and problems[0].startswith('index 1: mesh'), problems


def test_the_cell_tables_are_a_safe_margin_for_staggered_drones():
    cfg = config(agents=['a', 'b', 'c'], mesh_distance=40, altitude_step=2)
    grid = generate_viewpoints([(0, 0), (80, 0), (80, 80), (0, 80)], 10)
    problem = CoverageProblem(grid, cfg)
    rule = MeshRule(cfg)
    assert list(problem.station_heights) == [34.0] * 3 and problem.agent_range == pytest.approx(39.8, abs=0.01)
    rng = random.Random(3)
    outcomes = set()
    for _ in range(400):
        cells = rng.sample(range(problem.V), 3)
        ok = problem.mesh_ok(cells)
        if ok:  # whichever drone is on which cell, the rule holds at the flown heights
            for order in itertools.permutations(range(3)):
                points = [tuple(problem.xy[cells[i]]) + (rule.flight_height(k),) for k, i in enumerate(order)]
                assert rule.violation(points) is None
        outcomes.add(ok)
    assert outcomes == {True, False}
    # altitude_step 0: the tables of one height (the thesis' and the original's model)
    flat = CoverageProblem(grid, config(agents=['a', 'b', 'c'], mesh_distance=40))
    assert (list(flat.station_heights), flat.agent_range) == ([30.0] * 3, 40.0)
    assert flat.link.sum() > problem.link.sum() and flat.station_ok.sum() > problem.station_ok.sum()


@pytest.mark.parametrize('algorithm', ['fleet', 'lockstep', 'thesis'])
def test_a_plan_at_one_height_breaks_in_flight_and_a_staggered_plan_does_not(algorithm):
    # the thesis' 100 x 100 m square at mesh 40 with its three drones: grid distances of exactly 40 m
    from pegasus_ros.planning import plan_coverage
    square = [(0, 0), (100, 0), (100, 100), (0, 100)]
    base = dict(mesh_distance=40, mesh_constraint='connected', algorithm=algorithm, time_limit_s=5)
    flown = config(altitude_step=2, **base)
    flat_plan = plan_coverage(square, config(**base))
    assert check_plan(flat_plan.paths, config(**base)) == []
    assert any('mesh' in p for p in check_plan(flat_plan.paths, flown))
    plan = plan_coverage(square, flown)
    assert check_plan(plan.paths, flown, grid_size=plan.grid_size, viewpoints=plan.viewpoints) == []
    assert plan.stats['altitude_model'] == 'per-drone station links'
    assert any('breaks the mesh rule' in note for note in plan.notes)
    assert plan.stats['covered'] == plan.stats['reachable'] or algorithm == 'thesis'
    # the margin (every station link from the highest drone, 34 m) reaches fewer viewpoints than the plan covers
    margin = CoverageProblem(generate_viewpoints(square, plan.grid_size), flown).reachable_cells().sum()
    assert plan.stats['covered'] > margin or algorithm == 'thesis'


def test_a_plan_at_one_height_that_holds_staggered_is_kept():
    # mesh 75 m over 50 x 50 m: every link holds with 4 m between the heights, the one-height plan is the plan
    from pegasus_ros.planning import plan_coverage
    square = [(0, 0), (50, 0), (50, 50), (0, 50)]
    base = dict(mesh_distance=75, algorithm='fleet')
    plan = plan_coverage(square, config(altitude_step=2, **base))
    assert plan.stats['altitude_model'] == 'one height, holds staggered'
    assert plan.paths == plan_coverage(square, config(**base)).paths


def test_one_drone_plans_the_same_with_and_without_a_stagger():
    from pegasus_ros.planning import plan_coverage
    square = [(0, 0), (40, 0), (40, 40), (0, 40)]
    base = dict(agents=['uav0'], mesh_distance=40)
    assert plan_coverage(square, config(**base)).paths == plan_coverage(square, config(altitude_step=5, **base)).paths


def test_per_drone_station_links_hold_for_the_drone_on_each_cell_and_accept_what_the_margin_refuses():
    cfg = config(agents=['a', 'b', 'c'], mesh_distance=40, altitude_step=2)
    grid = generate_viewpoints([(0, 0), (80, 0), (80, 80), (0, 80)], 10)
    own = CoverageProblem(grid, cfg, per_drone_station=True)
    margin = CoverageProblem(grid, cfg)
    rule = MeshRule(cfg)
    assert list(own.station_heights) == [30.0, 32.0, 34.0]
    assert (own.station_ok == own.station_by_agent[:, 0]).all()  # the lowest drone's: the union
    assert (own.station_by_agent[:, 2] == margin.station_ok).all()
    rng = random.Random(5)
    accepted_only_by_own = 0
    for _ in range(600):
        cells = rng.sample(range(own.V), 3)
        points = [tuple(own.xy[c]) + (rule.flight_height(k),) for k, c in enumerate(cells)]
        ok = own.mesh_ok(cells)
        assert ok == bool(own.steps_ok([cells], [cells])[0])
        if ok:  # drone k on cells[k]: the rule holds at the flown heights
            assert rule.violation(points) is None
        if margin.mesh_ok(cells):
            assert ok  # the margin's links are a subset
        elif ok:
            accepted_only_by_own += 1
    assert accepted_only_by_own > 0
    # the same cells with the drones swapped: drone 2 (34 m) cannot be the station's relay at 24 m out
    near, mid, far = (int(np.argmin(np.hypot(own.xy[:, 0] - x, own.xy[:, 1] - 5))) for x in (25, 55, 75))
    assert own.xy[near].tolist() == [25.0, 5.0] and own.xy[far].tolist() == [75.0, 5.0]
    assert own.station_by_agent[near, 0] and not own.station_by_agent[near, 2]
    assert own.mesh_ok((near, mid, far)) and not own.mesh_ok((far, mid, near))


def test_a_fleet_whose_highest_drone_cannot_reach_the_station_plans_with_per_drone_station_links():
    # 10 drones from 30 m, 2 m apart: the highest at 48 m, beyond the 40 m range of the station even straight
    # above it, so the stagger margin (every station link from the highest drone) finds no start; with each
    # drone's own station links the low drones relay for the others
    agents = ['uav%d' % i for i in range(10)]
    config = PlannerConfig(agents=agents, agents_hover_height=30.0, mesh_distance=40.0)
    rectangle = [(0, 0), (60, 0), (60, 50), (0, 50)]
    one_height = plan_coverage(rectangle, dataclasses.replace(config, altitude_step=0.0))
    assert any(': mesh' in p for p in check_plan(one_height.paths, config))
    result = plan_coverage(rectangle, config)
    assert result.stats['altitude_model'] == 'per-drone station links'
    assert check_plan(result.paths, config, grid_size=result.grid_size, viewpoints=result.viewpoints) == []
    assert result.stats['covered'] == result.stats['reachable'] == one_height.stats['covered']
    assert any('planned again with per-drone station links' in note for note in result.notes)
    with pytest.raises(PlanningError):
        plan_coverage(rectangle, dataclasses.replace(config, algorithm='fleet', altitude_step=0.0,
                                                     agents_hover_height=48.0))  # the margin's heights


def test_a_fleet_that_no_staggered_plan_holds_for_keeps_the_one_height_plan_with_a_warning():
    # 2 drones, 36 m apart on the grid, mesh 40: linked at one height; 20 m apart in height their horizontal
    # range is 34.6 m and the upper one (50 m) cannot reach the station, so no start holds staggered
    config = PlannerConfig(agents=['uav0', 'uav1'], agents_hover_height=30.0, mesh_distance=40.0,
                           altitude_step=20.0, grid_size=36.0)
    strip = [(0, 0), (110, 0), (110, 20), (0, 20)]
    result = plan_coverage(strip, config)
    one_height = plan_coverage(strip, dataclasses.replace(config, altitude_step=0.0))
    assert result.paths == one_height.paths
    assert result.stats['altitude_model'] == 'one height, breaks staggered'
    broken = [p for p in check_plan(result.paths, config) if ': mesh' in p]
    assert broken  # said, not hidden: check_plan finds the breaks the warning counts
    warning = result.stats['warnings'][-1]
    assert warning.startswith('the plan breaks the mesh rule at %d indices' % len(set(
        p.split(':')[0] for p in broken)))
    assert 'per-drone station links: ' in warning and 'stagger margin: ' in warning
    assert 'lower altitude_step or agents_hover_height, or fly fewer drones' in warning


def test_the_plans_of_the_stagger_fallback_share_one_time_limit(monkeypatch):
    from pegasus_ros.planning import planner
    from pegasus_ros.planning.lockstep import LockstepPlanner
    square = [(0, 0), (100, 0), (100, 100), (0, 100)]
    cfg = config(mesh_distance=40, algorithm='lockstep', altitude_step=2, time_limit_s=5)
    calls = []
    original = LockstepPlanner.plan

    def plan(self, start, reachable, started=None):
        calls.append(started)
        return original(self, start, reachable, started)

    monkeypatch.setattr(LockstepPlanner, 'plan', plan)
    result = planner.plan_coverage(square, cfg)
    assert result.stats['altitude_model'] == 'per-drone station links'
    # one height, per drone, margin: one start of the clock, plan_coverage's
    assert len(calls) == 3 and len(set(calls)) == 1 and calls[0] is not None
    # a search whose time is already spent still returns a plan, greedily, and says so
    problem = CoverageProblem(generate_viewpoints(square, 10), cfg)
    search = LockstepPlanner(problem, cfg)
    paths = original(search, planner.start_cells(problem, []), problem.reachable_cells(), time.monotonic() - 60)
    assert search.work['time_limit_hit'] and all(len(p) >= 1 for p in paths)
