#!/usr/bin/env python3
"""Planner benchmark: the original's reference scenarios, the targets of the port and of issue 16 (fleets),
and how time and memory grow with the viewpoints and the drones.

    ./pegasus env python3 pegasus_ros/benchmarks/planner_benchmark.py [scenario ...] [--algorithms A,B]
        [--repeat N] [--json FILE]
    ./pegasus env python3 pegasus_ros/benchmarks/planner_benchmark.py --scaling [--plot PNG] [--repeat N]

Prints the date and the machine, then per scenario and algorithm: viewpoints, reachable viewpoints, path size
per agent, total poses and their ratio to the reachable viewpoints, revisits, coverage %, path length per
agent, planning time (the minimum of --repeat runs: the machine is shared), the original's time divided by it
(original times from shared/reference/planner-baseline.md), peak memory (RSS of the process that planned, the
largest of the runs), the number of constraint violations check_plan finds (always 0 for a correct planner),
the relay lower bound on poses (planning/bounds.py), the number of indices whose mesh rule breaks once the
drones fly at the controller's staggered heights (drone i at z + ALTITUDE_STEP * i: 0 for every plan made with
that stagger; the original's reference rows plan with altitude_step 0, every drone at one height as the original
did, to compare with its figures) and the verdict against the scenario's target. Each run is a separate process,
so memory figures do not mix; a problem the planner refuses (memory bound) shows its message.

--scaling plans near-square rectangles of 100, 300, 1,000 and 3,000 viewpoints (10 m grid, station at a corner,
mesh 75 m, rule connected) with 1, 3, 5 and 10 drones, prints the table and the growth order fitted on it (time and
memory against the viewpoints, log-log slope) and writes the plot (default doc/planner-scaling.png).
"""
import argparse
import dataclasses
import datetime
import json
import math
import multiprocessing
import os
import platform
import resource
import sys
import time

from pegasus_ros.mission_defaults import ALTITUDE_STEP
from pegasus_ros.planning import PlannerConfig, PlanningError, check_plan, plan_coverage
from pegasus_ros.planning.bounds import relay_lower_bound
from pegasus_ros.planning.geometry import generate_viewpoints
from pegasus_ros.planning.model import CoverageProblem
from pegasus_ros.planning.planner import PER_DRONE_STATION_LINKS, start_cells

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def square(w, h):
    return [(0.0, 0.0), (w, 0.0), (w, h), (0.0, h)]


def drones(n):
    return ['uav%d' % i for i in range(n)]


SINGLE = dict(agents=['uav0'], agents_hover_height=20, mesh_distance=60, depth_exit=64, c_power=0.9,
              early_exit=224)
PARAMS_A = dict(depth_exit=64, c_power=0.9, early_exit=224)
# the thesis' three-drone simulation and issue 16's figures fly at 30 m (the planner's default is 20)
SIMULATION = dict(agents_hover_height=30)
FLEET = dict(mesh_distance=75, mesh_constraint='connected', max_cells=5000)
# issue 16's irregular regions (about 1,000 viewpoints each, station at the origin corner)
L_REGION = [(0, 0), (400, 0), (400, 200), (200, 200), (200, 400), (0, 400)]
# a concave polygon with a hole cut out of its outline: a 340 m square with a 120 m square hole in the middle,
# reached from the top edge through a 20 m wide cut (a simple polygon)
KEYHOLE = [(0, 0), (340, 0), (340, 340), (180, 340), (180, 230), (230, 230), (230, 110), (110, 110), (110, 230),
           (160, 230), (160, 340), (0, 340)]
U_REGION = [(0, 0), (300, 0), (300, 300), (200, 300), (200, 100), (100, 100), (100, 300), (0, 300)]
CORRIDOR = square(3000, 50)

# name: (polygon, config, original (poses, uncovered, seconds) or None,
#        target (max poses or None, max seconds or None, max poses per reachable viewpoint or None))
SCENARIOS = {
    # the original's runs (planner-baseline.md); its mesh rule is 'original'
    'real': (square(35, 40), dict(SINGLE, mesh_constraint='original'), (16, 0, 3.0), None),
    'sim3': (square(50, 50), dict(mesh_distance=40, mesh_constraint='original'), (41, 0, 16.1), None),
    'sim3-55': (square(50, 55), dict(mesh_distance=40, mesh_constraint='original'), (48, 0, 25.4), None),
    'sim3_pA': (square(50, 50), dict(PARAMS_A, mesh_distance=40, mesh_constraint='original'), (33, 2, 7.3), None),
    'big75-orig': (square(100, 100), dict(mesh_distance=75, mesh_constraint='original'), (118, 0, 48.0), None),
    'big40-orig': (square(100, 100), dict(mesh_distance=40, mesh_constraint='original'), (None, 7, 87.0), None),
    # the port's own targets
    'T1-single': (square(35, 40), dict(SINGLE, mesh_constraint='connected'), (16, 0, 3.0), (16, None, None)),
    'T2-pairwise': (square(50, 50), dict(mesh_distance=40, mesh_constraint='pairwise', station_distance='ground'),
                    None, (32, None, None)),
    'T3-connected': (square(50, 50), dict(mesh_distance=40, mesh_constraint='connected'), None, (40, None, None)),
    'T4-big75': (square(100, 100), dict(mesh_distance=75, mesh_constraint='connected'), (118, 0, 48.0),
                 (118, 5.0, None)),
    'T5-big40': (square(100, 100), dict(mesh_distance=40, mesh_constraint='connected'), (None, 7, 87.0),
                 (None, None, None)),
    # issue 16: fleets
    'F1-10x1000': (square(320, 320), dict(FLEET, agents=drones(10)), None, (None, 10.0, 1.15)),
    'F2-3x1000': (square(320, 320), dict(FLEET, agents=drones(3)), None, (None, 5.0, 1.15)),
    'F3-10x100': (square(100, 100), dict(FLEET, agents=drones(10)), None, (None, 10.0, None)),
    'F4-L10': (L_REGION, dict(FLEET, agents=drones(10)), None, (None, 10.0, None)),
    'F5-L3': (L_REGION, dict(FLEET, agents=drones(3)), None, (None, 5.0, None)),
    'F6-keyhole10': (KEYHOLE, dict(FLEET, agents=drones(10)), None, (None, 10.0, None)),
    'F7-keyhole3': (KEYHOLE, dict(FLEET, agents=drones(3)), None, (None, 5.0, None)),
    'F8-corridor10': (CORRIDOR, dict(FLEET, agents=drones(10)), None, (None, 10.0, None)),
    'F9-corridor3': (CORRIDOR, dict(FLEET, agents=drones(3)), None, (None, 5.0, None)),
    'F10-U10': (U_REGION, dict(FLEET, agents=drones(10)), None, (None, 10.0, None)),
    # three drones short of relays at longer mesh ranges (the chain sweeps' tables grow as the range^4)
    'F11-3x-mesh90': (square(260, 260), dict(FLEET, agents=drones(3), mesh_distance=90), None, (None, None, None)),
    'F12-3x-mesh120': (square(400, 400), dict(FLEET, agents=drones(3), mesh_distance=120), None,
                       (None, None, None)),
    # issue 16's 3 x 1,000 square at the thesis' simulated mesh range (40 m): there the lower bound is above the
    # issue's 1.15 x the reachable viewpoints, so no plan can meet that figure
    'F13-3x1000-mesh40': (square(320, 320), dict(FLEET, agents=drones(3), mesh_distance=40), None,
                          (None, 5.0, 1.15)),
}
ORIGINAL = ('real', 'sim3', 'sim3-55', 'sim3_pA', 'big75-orig', 'big40-orig')
for _name in ORIGINAL:  # the original planned every drone at one height: reproduce its figures
    SCENARIOS[_name][1]['altitude_step'] = 0
DEFAULT_ALGORITHMS = {name: ('thesis', 'lockstep', 'fleet') for name in SCENARIOS}
for _name in SCENARIOS:
    if _name.startswith('F'):
        DEFAULT_ALGORITHMS[_name] = ('fleet',)
    if _name in ORIGINAL:
        DEFAULT_ALGORITHMS[_name] = ('thesis',)
SCALING_VIEWPOINTS = (100, 300, 1000, 3000)
SCALING_DRONES = (1, 3, 5, 10)
SCALING_SHAPES = {100: (10, 10), 300: (20, 15), 1000: (40, 25), 3000: (60, 50)}  # cells along x, y


def _run(polygon, params, algorithm, queue):
    try:
        config = PlannerConfig(**dict(SIMULATION, **dict(params, algorithm=algorithm)))
        started, cpu = time.monotonic(), time.process_time()
        result = plan_coverage(polygon, config)
        elapsed, cpu = time.monotonic() - started, time.process_time() - cpu
        problems = check_plan(result.paths, config.validated(), grid_size=result.grid_size,
                              viewpoints=result.viewpoints)
        # the controller flies drone i at z + ALTITUDE_STEP * i: the plan's indices whose mesh rule breaks then
        # (0 when the plan was made with that stagger; the original's rows plan at one height, as it did)
        flown = dataclasses.replace(config.validated(), altitude_step=ALTITUDE_STEP)
        broken = set(p.split(':')[0] for p in check_plan(result.paths, flown) if 'mesh' in p)
        stats = dict(result.stats)
        stats.update(wall_s=elapsed, cpu_s=cpu, violations=len(problems), uncovered=len(result.uncovered),
                     unreachable=len(result.unreachable), notes=result.notes, staggered_broken=len(broken))
    except PlanningError as exc:
        stats = {'refused': str(exc)}
    except Exception as exc:  # report it instead of leaving the parent waiting
        stats = {'error': '%s: %s' % (type(exc).__name__, exc)}
    stats['peak_rss_mb'] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    queue.put(stats)


def run(polygon, params, algorithm, repeat=1):
    """Plan ``repeat`` times, each in a fresh process: the fastest run's figures, the largest peak RSS."""
    best = None
    rss = 0.0
    for _ in range(max(1, repeat)):
        context = multiprocessing.get_context('fork')
        queue = context.Queue()
        process = context.Process(target=_run, args=(polygon, params, algorithm, queue))
        process.start()
        stats = queue.get()
        process.join()
        rss = max(rss, stats['peak_rss_mb'])
        if 'planning_time_s' not in stats:
            return stats
        if best is None or stats['planning_time_s'] < best['planning_time_s']:
            best = stats
    best['peak_rss_mb'] = rss
    best['runs'] = max(1, repeat)
    return best


def lower_bound(polygon, params, stats):
    """The relay lower bound on poses (planning/bounds.py), computed in this process (not timed), on the link
    model of the plan kept (``stats['altitude_model']``: one height, per-drone station links or the stagger
    margin; with per-drone links the bound's hop levels take the lowest drone's station links for every drone, a
    relaxation, so it stays a lower bound)."""
    model = stats.get('altitude_model', '')
    if model.startswith('one height'):
        params = dict(params, altitude_step=0)
    config = PlannerConfig(**dict(SIMULATION, **params)).validated()
    problem = CoverageProblem(generate_viewpoints(polygon, config.grid_size, max_cells=config.max_cells), config,
                              per_drone_station=model == PER_DRONE_STATION_LINKS)
    return relay_lower_bound(problem, start_cells(problem, []), problem.reachable_cells())['bound']


def verdict(name, algorithm, stats):
    _, params, original, target = SCENARIOS[name]
    notes = []
    if stats['violations']:
        notes.append('CONSTRAINTS BROKEN')
    if algorithm == 'thesis' and original and params.get('mesh_constraint') == 'original':
        poses, uncovered, seconds = original
        ok = stats['uncovered'] <= uncovered and (poses is None or stats['total_poses'] <= 1.1 * poses)
        ok = ok and seconds / stats['planning_time_s'] >= 20
        notes.append('faithful target %s' % ('met' if ok else 'MISSED'))
    if algorithm != 'thesis' and target:
        max_poses, max_seconds, max_ratio = target
        ok = stats['covered'] == stats['reachable']
        if max_poses is not None:
            ok = ok and stats['total_poses'] <= max_poses
        if max_seconds is not None:
            ok = ok and stats['planning_time_s'] < max_seconds
        if max_ratio is not None:
            ok = ok and stats['total_poses'] <= max_ratio * stats['reachable']
        notes.append('target %s' % ('met' if ok else 'MISSED'))
    return ', '.join(notes)


def machine():
    """Date and machine, printed with the figures."""
    cpu = platform.processor() or platform.machine()
    try:
        with open('/proc/cpuinfo') as stream:
            for line in stream:
                if line.startswith('model name'):
                    cpu = line.split(':', 1)[1].strip()
                    break
    except OSError:
        pass
    memory = ''
    try:
        with open('/proc/meminfo') as stream:
            memory = ', %.0f GiB RAM' % (int(stream.readline().split()[1]) / 1024.0 ** 2)
    except (OSError, ValueError, IndexError):
        pass
    load = ', load %.1f' % os.getloadavg()[0] if hasattr(os, 'getloadavg') else ''
    return '%s on %s (%s, %d cores%s%s), Python %s' % (
        datetime.datetime.now().strftime('%Y-%m-%d %H:%M'), platform.node(), cpu, os.cpu_count() or 1, memory,
        load, platform.python_version())


def table_row(cells):
    return ' | '.join(str(c) for c in cells)


def print_header(cells):
    print(table_row(cells))
    print(table_row('---' for _ in cells))


def scenarios(args):
    names = args.scenarios or list(SCENARIOS)
    unknown = [n for n in names if n not in SCENARIOS]
    if unknown:
        raise SystemExit('unknown scenarios: %s (known: %s)' % (' '.join(unknown), ' '.join(SCENARIOS)))
    print_header(('scenario', 'algorithm', 'mesh', 'vps', 'reach', 'path sizes', 'poses', 'poses/reach',
                  'bound', 'bound/reach', 'revisits', 'cover%', 'path lengths m', 'time s', 'CPU s', 'vs orig',
                  'RSS MB', 'viol', 'staggered', 'verdict'))
    figures = []
    for name in names:
        polygon, params, original, _ = SCENARIOS[name]
        algorithms = args.algorithms.split(',') if args.algorithms else DEFAULT_ALGORITHMS[name]
        for algorithm in algorithms:
            stats = run(polygon, params, algorithm, args.repeat)
            if 'planning_time_s' not in stats:
                print(table_row((name, algorithm, stats.get('refused') or stats.get('error'))))
                continue
            ratio = '%.0fx' % (original[2] / stats['planning_time_s']) if original else '-'
            stats['bound'] = lower_bound(polygon, params, stats)
            row = (name, stats['algorithm'], stats['mesh_constraint'], stats['viewpoints'], stats['reachable'],
                   '/'.join(str(s) for s in stats['path_sizes']), stats['total_poses'],
                   '%.3f' % (stats['total_poses'] / max(1, stats['reachable'])), stats['bound'],
                   '%.3f' % (stats['bound'] / max(1, stats['reachable'])), stats['revisits'],
                   '%.0f' % stats['coverage_pct'], '/'.join('%.0f' % v for v in stats['path_lengths_m']),
                   '%.2f' % stats['planning_time_s'], '%.2f' % stats['cpu_s'], ratio, '%.0f' % stats['peak_rss_mb'],
                   stats['violations'], stats['staggered_broken'],
                   verdict(name, algorithm, stats))
            print(table_row(row))
            sys.stdout.flush()
            stats.update(scenario=name, requested=algorithm)
            figures.append(stats)
    return figures


def slope(points):
    """Least-squares slope of log(y) against log(x): the growth order."""
    pts = [(math.log(x), math.log(y)) for x, y in points if x > 0 and y > 0]
    if len(pts) < 2:
        return float('nan')
    mx = sum(p[0] for p in pts) / len(pts)
    my = sum(p[1] for p in pts) / len(pts)
    den = sum((p[0] - mx) ** 2 for p in pts)
    return sum((p[0] - mx) * (p[1] - my) for p in pts) / den if den else float('nan')


def scaling(args):
    algorithm = args.algorithms or 'fleet'
    print('scaling of algorithm %s: rectangles of 10 x 10, 20 x 15, 40 x 25 and 60 x 50 cells from a corner '
          'station, grid 10 m, mesh 75 m, rule connected, time limit 60 s' % algorithm)
    print_header(('viewpoints', 'drones', 'reachable', 'covered', 'poses', 'poses/reach', 'bound/reach', 'time s',
                  'CPU s', 'RSS MB', 'estimate MB', 'viol'))
    figures = []
    for V in SCALING_VIEWPOINTS:
        w, h = SCALING_SHAPES[V]
        for n in SCALING_DRONES:
            params = dict(FLEET, agents=drones(n), max_cells=4000, time_limit_s=60)
            stats = run(square(10.0 * w, 10.0 * h), params, algorithm, args.repeat)
            if 'planning_time_s' not in stats:
                print(table_row((V, n, stats.get('refused') or stats.get('error'))))
                continue
            stats['bound'] = lower_bound(square(10.0 * w, 10.0 * h), params, stats)
            print(table_row((stats['viewpoints'], n, stats['reachable'], stats['covered'], stats['total_poses'],
                             '%.3f' % (stats['total_poses'] / max(1, stats['reachable'])),
                             '%.3f' % (stats['bound'] / max(1, stats['reachable'])),
                             '%.2f' % stats['planning_time_s'], '%.2f' % stats['cpu_s'], '%.0f' % stats['peak_rss_mb'],
                             '%.0f' % stats['memory_estimate_mb'], stats['violations'])))
            sys.stdout.flush()
            stats.update(drones=n)
            figures.append(stats)
    print()
    for n in SCALING_DRONES:
        rows = [s for s in figures if s['drones'] == n]
        print('%2d drone%s: CPU time ~ V^%.2f, time ~ V^%.2f, peak RSS ~ V^%.2f, estimated tables ~ V^%.2f' % (
            n, ' ' if n == 1 else 's', slope([(s['viewpoints'], s['cpu_s']) for s in rows]),
            slope([(s['viewpoints'], s['planning_time_s']) for s in rows]),
            slope([(s['viewpoints'], s['peak_rss_mb']) for s in rows]),
            slope([(s['viewpoints'], s['memory_estimate_mb']) for s in rows])))
    for V in SCALING_VIEWPOINTS:
        rows = [s for s in figures if s['viewpoints'] and abs(s['viewpoints'] - V) < V * 0.1]
        print('%4d viewpoints: CPU time ~ n^%.2f, time ~ n^%.2f' % (
            V, slope([(s['drones'], s['cpu_s']) for s in rows]),
            slope([(s['drones'], s['planning_time_s']) for s in rows])))
    if args.plot:
        plot(figures, args.plot)
        print('wrote %s' % args.plot)
    return figures


def plot(figures, path):
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    fig, (left, right) = plt.subplots(1, 2, figsize=(10, 4))
    for n in SCALING_DRONES:
        rows = sorted((s for s in figures if s['drones'] == n), key=lambda s: s['viewpoints'])
        xs = [s['viewpoints'] for s in rows]
        label = '%d drone%s' % (n, '' if n == 1 else 's')
        line, = left.plot(xs, [s['cpu_s'] for s in rows], 'o-', label=label + ', CPU')
        left.plot(xs, [s['planning_time_s'] for s in rows], ':', color=line.get_color(), label=label + ', wall')
        right.plot(xs, [s['peak_rss_mb'] for s in rows], 'o-', label=label)
    left.legend(fontsize=7)
    for axis, label in ((left, 'planning time, s (CPU; dotted: wall, load %.1f)' % os.getloadavg()[0]),
                        (right, 'peak RSS, MB')):
        axis.set_xscale('log')
        axis.set_yscale('log')
        axis.set_xlabel('viewpoints')
        axis.set_ylabel(label)
        axis.grid(True, which='both', alpha=0.3)
    right.legend()
    right.axhline(2048, color='red', lw=0.8)
    right.text(110, 2048 * 0.8, '2 GiB', color='red', fontsize=8)
    fig.suptitle('fleet planner: near-square regions from a corner station, grid 10 m, mesh 75 m (%s, %s)'
                 % (platform.node(), datetime.date.today().isoformat()), fontsize=10)
    fig.tight_layout()
    directory = os.path.dirname(os.path.abspath(path))
    os.makedirs(directory, exist_ok=True)
    temporary = path + '.tmp.png'
    fig.savefig(temporary, dpi=90)
    plt.close(fig)
    os.replace(temporary, path)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('scenarios', nargs='*', help='subset of: %s' % ' '.join(SCENARIOS))
    parser.add_argument('--algorithms', help='comma-separated (default: per scenario; fleet for --scaling)')
    parser.add_argument('--repeat', type=int, default=3, help='runs per figure, the fastest kept (default 3)')
    parser.add_argument('--json', help='also write the figures to this file')
    parser.add_argument('--scaling', action='store_true', help='the growth table and plot instead')
    parser.add_argument('--plot', default=os.path.join(ROOT, 'doc', 'planner-scaling.png'),
                        help='the plot of --scaling (default doc/planner-scaling.png)')
    args = parser.parse_args(argv)
    print(machine())
    print('times: the fastest of %d runs (the machine may be shared; CPU s: the planning process alone); '
          'RSS: the largest' % max(1, args.repeat))
    figures = scaling(args) if args.scaling else scenarios(args)
    if args.json:
        with open(args.json, 'w') as stream:
            json.dump(figures, stream, indent=1, default=str)


if __name__ == '__main__':
    main()
