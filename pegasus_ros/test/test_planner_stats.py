"""The plan's figures (pegasus_ros.planning.stats) against numbers worked out by hand (no roscore)."""
import math
import os

import pytest

from pegasus_ros.planning import PlannerConfig, PlanningError, PlanResult, plan_coverage
from pegasus_ros.planning.model import MeshRule
from pegasus_ros.planning.stats import FlightModel, mesh_links, plan_stats, stats_lines

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
CALIBRATION = os.path.join(ROOT, 'pegasus_uav_ros', 'calibration')
SQUARE_50 = [(0.0, 0.0), (50.0, 0.0), (50.0, 50.0), (0.0, 50.0)]
FIELD_35_40 = [(0.0, 0.0), (35.0, 0.0), (35.0, 40.0), (0.0, 40.0)]


def result_of(paths, viewpoints, grid_size=10.0, uncovered=(), unreachable=()):
    return PlanResult(grid_size=grid_size, viewpoints=list(viewpoints), paths=paths, uncovered=list(uncovered),
                      unreachable=list(unreachable), unreachable_indices=[], notes=[], stats={})


def test_flight_time_of_a_trivial_path_stage_by_stage():
    # one drone, one pose 10 m east of the station, at 20 m
    config = PlannerConfig(agents=['solo'], agents_hover_height=20).validated()
    flight = FlightModel(horizontal_speed=5, climb_speed=2, descent_speed=1, image_time=2, command_time=1,
                         calibration_size=10, calibration_dwell=3, endurance_s=100)
    stats = plan_stats([(0, 0), (20, 0), (20, 20)], result_of({'solo': [(10.0, 0.0, 20.0, 0.0)]}, [(10.0, 0.0)]),
                       config, flight)
    # take-off 20/2 + 1; calibration 4 x (10/5 + 1 + 3); pre-run 0/5 + 1 (already at the origin);
    # survey 10/5 + 1 + 2 (image); return 10/5 + 20/1 (descent) + 1
    assert stats['stage_times_s'] == {'take_off': 11.0, 'calibration': 24.0, 'pre_run': 1.0, 'survey': 5.0}
    solo = stats['agents']['solo']
    assert solo['flight_time_s'] == pytest.approx(11 + 24 + 1 + 5 + 23)
    assert solo['battery_fraction'] == pytest.approx(0.64)
    assert solo['path_length_m'] == pytest.approx(20.0)  # out 10 m and back home
    assert solo['distance_m'] == pytest.approx(20.0 + 40.0)  # and the 10 m calibration square
    assert (solo['return_length_m'], solo['return_time_s']) == (pytest.approx(10.0), pytest.approx(23.0))
    assert solo['poses'] == 1 and solo['images'] == 1 and stats['images_expected'] == 1
    assert stats['area_m2'] == pytest.approx(200.0)
    assert stats['warnings'] == []
    assert stats['max_station_distance_m'] == pytest.approx(math.hypot(10, 20))  # 3d: drone up, station down
    assert stats['max_inter_agent_distance_m'] is None


def test_battery_above_eighty_percent_of_the_endurance_is_a_warning():
    config = PlannerConfig(agents=['solo'], agents_hover_height=20).validated()
    result = result_of({'solo': [(10.0, 0.0, 20.0, 0.0)]}, [(10.0, 0.0)])
    flight = dict(horizontal_speed=5, climb_speed=2, descent_speed=1, image_time=2, command_time=1,
                  calibration_size=10, calibration_dwell=3)
    triangle = [(0, 0), (20, 0), (20, 20)]
    assert plan_stats(triangle, result, config, FlightModel(endurance_s=81, **flight))['warnings'] == []
    warned = plan_stats(triangle, result, config, FlightModel(endurance_s=79, **flight))
    assert warned['agents']['solo']['battery_fraction'] == pytest.approx(64 / 79)
    assert len(warned['warnings']) == 1 and 'solo' in warned['warnings'][0] and '81 %' in warned['warnings'][0]
    over = plan_stats(triangle, result, config, FlightModel(endurance_s=60, **flight))
    assert 'cannot fly this plan' in over['warnings'][0]
    assert any(line.startswith('warning: solo') for line in stats_lines(over))


def test_a_lawnmower_over_the_thesis_square_from_the_station():
    # 25 viewpoints at 5, 15, ..., 45 m; rows along x, alternating: 5 rows x 40 m + 4 steps of 10 m
    rows = [[(x, y) for x in (5.0, 15.0, 25.0, 35.0, 45.0)] for y in (5.0, 15.0, 25.0, 35.0, 45.0)]
    poses = []
    for n, row in enumerate(rows):
        poses.extend((x, y, 30.0, 0.0) for x, y in (row if n % 2 == 0 else row[::-1]))
    config = PlannerConfig(agents=['uav0'], agents_hover_height=30, mesh_distance=80).validated()
    stats = plan_stats(SQUARE_50, result_of({'uav0': poses}, [p[:2] for p in poses]), config)
    uav0 = stats['agents']['uav0']
    assert stats['area_m2'] == pytest.approx(2500.0)
    assert stats['viewpoints'] == 25 and stats['images_expected'] == 25 and uav0['images'] == 25
    assert uav0['survey_length_m'] == pytest.approx(5 * 40 + 4 * 10)
    # home (0, 0) -> (5, 5), the survey, (45, 45) -> home
    assert uav0['path_length_m'] == pytest.approx(math.hypot(5, 5) + 240 + math.hypot(45, 45))
    # the farthest pose from the ground station, 30 m up
    assert stats['max_station_distance_m'] == pytest.approx(math.sqrt(45 ** 2 + 45 ** 2 + 30 ** 2))


def test_revisited_poses_take_no_second_image_and_lockstep_waits_for_the_slowest():
    config = PlannerConfig(agents=['a', 'b'], agents_hover_height=10, mesh_distance=100,
                           mesh_constraint='pairwise', altitude_step=0).validated()
    paths = {'a': [(10.0, 0.0, 10.0, 0.0), (20.0, 0.0, 10.0, 0.0), (10.0, 0.0, 10.0, 0.0)],
             'b': [(0.0, 10.0, 10.0, 0.0)]}
    flight = FlightModel(horizontal_speed=10, climb_speed=10, descent_speed=10, image_time=5, command_time=0,
                         calibration_size=0, calibration_dwell=0)
    stats = plan_stats(SQUARE_50, result_of(paths, [(10, 0), (20, 0), (0, 10)]), config, flight)
    assert stats['agents']['a']['images'] == 2 and stats['agents']['b']['images'] == 1
    assert stats['images_expected'] == 3 and stats['steps'] == 3
    # index 0: both fly 10 m (1 s) and image (5 s); index 1: a 1 s + 5 s; index 2: a flies back, no image
    assert stats['stage_times_s']['survey'] == pytest.approx(6 + 6 + 1)
    # b waits as a relay for the whole survey, then flies 10 m home and descends 10 m
    assert stats['agents']['b']['flight_time_s'] == pytest.approx(1 + 0 + 0 + 13 + 1 + 1)
    assert stats['max_inter_agent_distance_m'] == pytest.approx(math.hypot(20, 10))


def test_the_thesis_three_drone_simulation_plan():
    config = PlannerConfig(mesh_distance=40, agents_hover_height=30).validated()
    result = plan_coverage(SQUARE_50, config)
    stats = plan_stats(SQUARE_50, result, config, FlightModel(
        calibration_size=5, stats_camera_file=os.path.join(CALIBRATION, 'sim_camera.yaml')))
    assert stats['area_m2'] == pytest.approx(2500.0) and stats['viewpoints'] == 25
    assert stats['uncovered'] == 0 and stats['unreachable'] == 0
    assert list(stats['agents']) == ['uav0', 'uav1', 'uav2']
    # the controller's stagger: the heights flown, and which link model the plan was kept on
    assert stats['altitude_step_m'] == 2.0 and stats['altitude_model'] == result.stats['altitude_model']
    assert [stats['agents'][a]['height_m'] for a in config.agents] == [30.0, 32.0, 34.0]
    assert stats['images_expected'] == 25 + result.stats['revisits'] - sum(
        len(p) - len({(round(q[0], 3), round(q[1], 3)) for q in p}) for p in result.paths.values())
    for name, length in zip(config.agents, result.stats['path_lengths_m']):
        poses, agent = result.paths[name], stats['agents'][name]
        assert agent['poses'] == len(poses)
        assert agent['survey_length_m'] == pytest.approx(length)
        # the drones take off at the station (0, 0), the map origin: out to the first pose, back from the last
        assert agent['path_length_m'] == pytest.approx(
            math.hypot(*poses[0][:2]) + length + math.hypot(*poses[-1][:2]))
        assert agent['height_m'] == 30 + 2 * config.agents.index(name)
    # the plan obeys the mesh rule, so no link it needs is longer than the range
    assert 0 < stats['max_station_distance_m'] <= 40 + 1e-9
    assert 0 < stats['max_inter_agent_distance_m'] <= 40 + 1e-9
    # the simulated camera (640 x 480, f 500 px) at 30 m: 38.4 x 28.8 m, 6 cm/px; 10 m grid
    assert stats['ground_sampling_distance_cm'] == pytest.approx(6.0)
    assert stats['footprint_m'] == pytest.approx([38.4, 28.8])
    assert stats['front_overlap'] == pytest.approx(100 * (1 - 10 / 28.8))
    assert stats['side_overlap'] == pytest.approx(100 * (1 - 10 / 38.4))
    assert stats['mission_time_s'] == max(a['flight_time_s'] for a in stats['agents'].values())


def test_the_thesis_real_flight_with_its_camera():
    # §4.1.2: one drone at 20 m, 10 m grid over about 35 x 40 m; the Mobius camera (1280 x 960, fx 620.84,
    # fy 700.74): 20 x 1280 / 620.84 = 41.23 m across, 20 x 960 / 700.74 = 27.40 m along
    config = PlannerConfig(agents=['uav0'], agents_hover_height=20, mesh_distance=60).validated()
    result = plan_coverage(FIELD_35_40, config)
    stats = plan_stats(FIELD_35_40, result, config,
                       FlightModel(stats_camera_file=os.path.join(CALIBRATION, 'mobius.yaml')))
    assert stats['area_m2'] == pytest.approx(1400.0) and stats['viewpoints'] == 16
    assert stats['images_expected'] == 16 and stats['agents']['uav0']['poses'] == 16
    across, along = 20 * 1280 / 620.84342, 20 * 960 / 700.74483
    assert stats['ground_sampling_distance_cm'] == pytest.approx(100 * across / 1280)
    assert stats['front_overlap'] == pytest.approx(100 * (1 - 10 / along))
    assert stats['side_overlap'] == pytest.approx(100 * (1 - 10 / across))
    assert stats['max_inter_agent_distance_m'] is None
    assert stats['agents']['uav0']['battery_fraction'] < 0.8 and stats['warnings'] == []


def test_overlap_gaps_are_a_warning():
    config = PlannerConfig(agents=['uav0'], agents_hover_height=5, grid_size=10).validated()
    result = plan_coverage(FIELD_35_40, config)
    stats = plan_stats(FIELD_35_40, result, config,
                       FlightModel(stats_camera_file=os.path.join(CALIBRATION, 'sim_camera.yaml')))
    # 5 m up the simulated camera sees 6.4 x 4.8 m: 10 m apart the images leave gaps
    assert stats['front_overlap'] < 0 and stats['side_overlap'] < 0
    assert any('do not overlap' in w for w in stats['warnings'])


@pytest.mark.parametrize('mode, station, pair', [
    ('connected', 30.0, math.hypot(30, 2)),   # tree: station - a (30 m), a - b (30 m, b flies 2 m higher)
    ('pairwise', 30.0, math.hypot(30, 2)),
    ('original', 30.0, None),
])
def test_mesh_links_are_the_longest_links_the_rule_needs(mode, station, pair):
    config = PlannerConfig(agents=['a', 'b'], agents_hover_height=10, mesh_distance=40, mesh_constraint=mode,
                           station_distance='ground').validated()
    paths = {'a': [(0.0, 30.0, 10.0, 0.0)], 'b': [(0.0, 60.0, 10.0, 0.0)]}
    assert mesh_links(paths, MeshRule(config)) == (pytest.approx(station), pair)


def test_a_spanning_tree_takes_two_station_links_rather_than_a_long_one_between_drones():
    config = PlannerConfig(agents=['a', 'b'], agents_hover_height=10, mesh_distance=40,
                           station_distance='ground').validated()
    paths = {'a': [(30.0, 0.0, 10.0, 0.0)], 'b': [(-30.0, 0.0, 10.0, 0.0)]}
    assert mesh_links(paths, MeshRule(config)) == (pytest.approx(30.0), None)


@pytest.mark.parametrize('values, word', [
    (dict(horizontal_speed=0), 'horizontal_speed'),
    (dict(climb_speed=-1), 'climb_speed'),
    (dict(image_time='x'), 'image_time'),
    (dict(endurance_s=float('nan')), 'endurance_s'),
    (dict(takeoff_positions=[[0, 0, 0]]), 'takeoff_positions'),
    (dict(takeoff_positions='[[0, 0], [1]]'), 'takeoff_positions'),
])
def test_bad_flight_parameters_are_refused_by_name(values, word):
    with pytest.raises(PlanningError, match=word):
        FlightModel(**values).validated()


def test_takeoff_positions_are_per_agent():
    config = PlannerConfig(agents=['solo'], agents_hover_height=20).validated()
    result = result_of({'solo': [(10.0, 0.0, 20.0, 0.0)]}, [(10.0, 0.0)])
    stats = plan_stats(SQUARE_50, result, config, FlightModel(takeoff_positions='[[0, 10]]'))
    # home (0, 10) -> the map origin -> (10, 0) -> home
    assert stats['agents']['solo']['path_length_m'] == pytest.approx(10 + 10 + math.hypot(10, 10))
    with pytest.raises(PlanningError, match='2 entries for 1 agents'):
        plan_stats(SQUARE_50, result, config, FlightModel(takeoff_positions=[[0, 0], [1, 1]]))
