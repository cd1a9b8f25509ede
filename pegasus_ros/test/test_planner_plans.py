"""Complete, valid plans from both algorithms on the thesis scenarios and concave regions (no roscore).

Every plan is checked with check_plan at every lockstep index (pairwise ranges, station range, no shared
cell, no swaps, no crossings, one grid move per step, poses on viewpoints).
"""
import math
import os

import pytest

from pegasus_ros.planning import PlannerConfig, PlanningError, check_plan, plan_coverage

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
THREE = ['uav0', 'uav1', 'uav2']


def square(w, h):
    return [(0.0, 0.0), (w, 0.0), (w, h), (0.0, h)]


L_SHAPE = [(0, 0), (60, 0), (60, 20), (20, 20), (20, 60), (0, 60)]

# the original's runs (planner-baseline.md): viewpoints, total poses, uncovered. The original planned every
# drone at one height: altitude_step 0 (set below) reproduces its model
REFERENCE = {
    'real': (square(35, 40), dict(agents=['uav0'], mesh_distance=60, agents_hover_height=20, depth_exit=64,
                                  c_power=0.9, early_exit=224), 16, 16, 0),
    'sim3': (square(50, 50), dict(mesh_distance=40, agents_hover_height=30), 25, 41, 0),
    'sim3-55': (square(50, 55), dict(mesh_distance=40, agents_hover_height=30), 30, 48, 0),
    'sim3_pA': (square(50, 50), dict(mesh_distance=40, agents_hover_height=30, depth_exit=64, c_power=0.9,
                                     early_exit=224), 25, 33, 2),
}


def assert_valid(result, cfg):
    cfg = cfg.validated()
    problems = check_plan(result.paths, cfg, grid_size=result.grid_size, viewpoints=result.viewpoints)
    assert problems == []
    for poses in result.paths.values():
        assert poses and all(p[2] == cfg.agents_hover_height for p in poses)
    stats = result.stats
    assert stats['total_poses'] == sum(len(p) for p in result.paths.values())
    assert stats['revisits'] == stats['total_poses'] - (stats['viewpoints'] - len(result.uncovered))


@pytest.mark.parametrize('name', sorted(REFERENCE))
def test_thesis_algorithm_with_the_original_mesh_rule_is_at_least_as_good_as_the_original(name):
    polygon, params, viewpoints, poses, uncovered = REFERENCE[name]
    cfg = PlannerConfig(algorithm='thesis', mesh_constraint='original', altitude_step=0, **params)
    result = plan_coverage(polygon, cfg)
    assert_valid(result, cfg)
    assert result.stats['viewpoints'] == viewpoints
    assert len(result.uncovered) <= uncovered
    assert result.stats['total_poses'] <= 1.1 * poses


@pytest.mark.parametrize('params, limit', [
    (dict(mesh_constraint='pairwise', station_distance='ground'), 32),
    (dict(mesh_constraint='connected'), 40),
])
def test_both_algorithms_cover_the_thesis_three_drone_square(params, limit):
    for algorithm in ('lockstep', 'thesis'):
        cfg = PlannerConfig(mesh_distance=40, algorithm=algorithm, **params)
        result = plan_coverage(square(50, 50), cfg)
        assert_valid(result, cfg)
        assert result.uncovered == [] and result.unreachable == []
        if algorithm == 'lockstep':
            assert result.stats['total_poses'] <= limit


def test_lockstep_covers_the_single_drone_field_with_one_pose_per_viewpoint():
    cfg = PlannerConfig(agents=['uav0'], mesh_distance=60, agents_hover_height=20)
    result = plan_coverage(square(35, 40), cfg)
    assert_valid(result, cfg)
    assert result.stats['total_poses'] == 16 and result.uncovered == []


@pytest.mark.parametrize('algorithm', ['lockstep', 'thesis'])
def test_single_agent_mode_has_no_idle_steps(algorithm):
    cfg = PlannerConfig(agents=['solo'], mesh_distance=60, agents_hover_height=20, algorithm=algorithm,
                        depth_exit=64, c_power=0.9, early_exit=224)
    result = plan_coverage(L_SHAPE, cfg)
    assert_valid(result, cfg)
    poses = result.paths['solo']
    assert all((a[0], a[1]) != (b[0], b[1]) for a, b in zip(poses, poses[1:]))
    # (55, 15) and (15, 55) are 60.4 m from the station at 20 m height: out of the 60 m range
    assert sorted(result.unreachable) == [(15.0, 55.0), (55.0, 15.0)]
    assert set(result.uncovered) == set(result.unreachable)


@pytest.mark.parametrize('algorithm', ['lockstep', 'thesis'])
def test_l_shaped_region_with_three_drones(algorithm):
    cfg = PlannerConfig(mesh_distance=40, algorithm=algorithm)
    result = plan_coverage(L_SHAPE, cfg)
    assert_valid(result, cfg)
    assert result.stats['viewpoints'] == 20
    assert result.uncovered == [] or algorithm == 'thesis'
    assert result.stats['coverage_pct'] >= (100.0 if algorithm == 'lockstep' else 80.0)


def test_four_directions_use_straight_moves_only():
    for algorithm in ('lockstep', 'thesis'):
        cfg = PlannerConfig(num_directions=4, mesh_distance=40, algorithm=algorithm)
        result = plan_coverage(square(40, 40), cfg)
        assert_valid(result, cfg)
        for poses in result.paths.values():
            for a, b in zip(poses, poses[1:]):
                assert a[0] == b[0] or a[1] == b[1]


def test_unreachable_viewpoints_are_reported_and_the_rest_covered():
    cfg = PlannerConfig(agents=['a', 'b'], mesh_distance=25, agents_hover_height=15, time_limit_s=3)
    result = plan_coverage(square(50, 50), cfg)
    assert_valid(result, cfg)
    assert result.stats['reachable'] == 13 and len(result.unreachable) == 12
    assert result.unreachable_indices and all(result.viewpoints[i] in result.unreachable
                                              for i in result.unreachable_indices)
    assert set(result.uncovered) == set(result.unreachable)
    assert (45.0, 45.0) in result.unreachable
    assert '12 unreachable' in result.summary()


def test_poses_carry_height_and_yaw_of_each_step():
    cfg = PlannerConfig(agents=['uav0'], mesh_distance=60, agents_hover_height=20)
    result = plan_coverage(square(35, 40), cfg)
    poses = result.paths['uav0']
    assert poses[0][3] == pytest.approx(math.atan2(poses[0][1], poses[0][0]))  # from (0, 0)
    for a, b in zip(poses, poses[1:]):
        assert b[3] == pytest.approx(math.atan2(b[1] - a[1], b[0] - a[0]))
    assert all(p[2] == 20.0 for p in poses)


def test_station_outside_the_polygon_starts_from_the_nearest_cells():
    polygon = [(20, 20), (60, 20), (60, 60), (20, 60)]
    cfg = PlannerConfig(mesh_distance=60, control_station_position=(0.0, 0.0))
    result = plan_coverage(polygon, cfg)
    assert_valid(result, cfg)
    assert any('station cell outside polygon' in n for n in result.notes)
    assert result.paths['uav0'][0][:2] == (25.0, 25.0)
    assert result.uncovered == []


def test_no_feasible_start_is_an_error():
    far = [(500, 500), (550, 500), (550, 550), (500, 550)]
    with pytest.raises(PlanningError, match='no feasible start'):
        plan_coverage(far, PlannerConfig(mesh_distance=40))
    with pytest.raises(PlanningError, match='no feasible start'):
        plan_coverage(square(10, 20), PlannerConfig())  # 2 viewpoints, 3 agents


def test_invalid_inputs_are_errors():
    with pytest.raises(PlanningError, match='self-intersecting'):
        plan_coverage([(0, 0), (50, 50), (50, 0), (0, 50)])
    with pytest.raises(PlanningError, match='max_cells'):
        plan_coverage(square(1000, 1000))
    with pytest.raises(PlanningError, match='mesh_constraint'):
        plan_coverage(square(50, 50), PlannerConfig(mesh_constraint='everything'))
    with pytest.raises(PlanningError, match='num_directions'):
        plan_coverage(square(50, 50), PlannerConfig(num_directions=8))


def test_grid_size_from_the_camera_file():
    camera = os.path.join(ROOT, 'pegasus_uav_ros', 'calibration', 'sim_camera.yaml')
    from pegasus_uav_ros.camera import load_calibration, viewpoint_spacing
    along, across = viewpoint_spacing(load_calibration(camera), 30.0, 70, 60)
    cfg = PlannerConfig(camera_file=camera, front_overlap=70, side_overlap=60, mesh_distance=100,
                        agents_hover_height=30, time_limit_s=2)
    result = plan_coverage(square(50, 50), cfg)
    assert result.grid_size == pytest.approx(min(along, across))
    assert any('from camera' in n for n in result.notes)
    assert_valid(result, cfg)
    with pytest.raises(PlanningError, match='camera'):
        plan_coverage(square(50, 50), PlannerConfig(camera_file='/nonexistent.yaml'))


def test_summary_reports_the_figures():
    result = plan_coverage(square(50, 50), PlannerConfig(mesh_distance=40))
    text = result.summary()
    for expected in ('25 viewpoints', 'uav0', 'revisits', 'coverage 100.0 %', 'path lengths', 'planned in'):
        assert expected in text
    assert set(result.stats) >= {'viewpoints', 'reachable', 'path_sizes', 'total_poses', 'revisits',
                                 'coverage_pct', 'path_lengths_m', 'planning_time_s', 'algorithm'}
