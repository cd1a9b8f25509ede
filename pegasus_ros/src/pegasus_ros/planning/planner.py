"""plan_coverage: polygon + PlannerConfig -> per-agent paths in pegasus_map, with statistics and notes."""
import dataclasses
import math
import time
from typing import Dict, List, Tuple

from .budget import choose_algorithm, require_memory
from .config import PlannerConfig, resolve_grid_size
from .geometry import PlanningError, generate_viewpoints, validate_polygon
from .model import CoverageProblem, check_plan

PER_DRONE_STATION_LINKS = 'per-drone station links'  # stats['altitude_model'] of that fallback's plan


@dataclasses.dataclass
class PlanResult:
    """The planner's answer. ``paths``: agent -> [(x, y, z, yaw)]; ``viewpoints``: [(x, y)];
    ``uncovered``: viewpoints no path visits; ``unreachable``: viewpoints no configuration of the agents can
    occupy under the mesh constraint (``unreachable_indices`` into ``viewpoints``)."""
    grid_size: float
    viewpoints: List[Tuple[float, float]]
    paths: Dict[str, List[Tuple[float, float, float, float]]]
    uncovered: List[Tuple[float, float]]
    unreachable: List[Tuple[float, float]]
    unreachable_indices: List[int]
    notes: List[str]
    stats: dict
    grid: object = None
    cell_paths: Dict[str, List[int]] = None

    def summary(self):
        s = self.stats
        agents = list(self.paths)
        sizes = ', '.join('%s %d' % (a, n) for a, n in zip(agents, s['path_sizes']))
        lengths = ', '.join('%.1f' % v for v in s['path_lengths_m'])
        text = ('%d viewpoints (%d reachable) on a %.2f m grid; path sizes %s (%d poses, %d revisits); '
                'coverage %.1f %%; path lengths %s m; planned in %.2f s (%s)'
                % (s['viewpoints'], s['reachable'], self.grid_size, sizes, s['total_poses'], s['revisits'],
                   s['coverage_pct'], lengths, s['planning_time_s'], s['algorithm']))
        if self.unreachable:
            text += '; %d unreachable under the mesh constraint: %s' % (
                len(self.unreachable), ' '.join('(%.1f, %.1f)' % p for p in self.unreachable))
        other = [p for p in self.uncovered if p not in set(self.unreachable)]
        if other:
            text += '; %d reachable viewpoints left uncovered: %s' % (
                len(other), ' '.join('(%.1f, %.1f)' % p for p in other))
        if self.notes:
            text += '; notes: ' + '; '.join(self.notes)
        return text


def start_cells(problem, notes):
    """Agent 0 on the station's cell, each next agent on the first free valid cell around it trying the moves
    from stay (code 8) down to 0 (the original's rule). If the station's cell is not a viewpoint, the valid
    cells nearest to the station are used instead; if the rule finds no start obeying the mesh constraint,
    the nearest such start is searched. Raises PlanningError when there is none."""
    grid, n = problem.grid, problem.n_agents
    if problem.V == 0:
        raise PlanningError('the polygon contains no viewpoint (grid size %.2f m too large?)' % grid.cell_size)
    if problem.V < n:
        raise PlanningError('no feasible start: %d viewpoints for %d agents' % (problem.V, n))
    sx, sy = problem.config.control_station_position
    by_distance = sorted(range(problem.V), key=lambda c: (math.hypot(problem.xy[c][0] - sx, problem.xy[c][1] - sy), c))
    station_cell = grid.index_of.get(grid.cell_of(sx, sy))
    if station_cell is None:
        station_cell = by_distance[0]
        notes.append('station cell outside polygon, started from nearest valid cells (%.1f, %.1f)'
                     % tuple(problem.xy[station_cell]))
    chosen = [station_cell]
    while len(chosen) < n:
        anchor = chosen[0]
        nxt = None
        for code in range(8, -1, -1):
            q = problem.neighbour[anchor][code]
            if q >= 0 and q not in chosen:
                nxt = q
                break
        if nxt is None:
            nxt = next(c for c in by_distance if c not in chosen)
        chosen.append(nxt)
    if problem.mesh_ok(tuple(chosen)):
        return chosen
    # the rule's start breaks the mesh constraint: nearest feasible configuration among the closest cells
    pool = by_distance[:max(n + 8, 24)]
    best = _search_start(problem, pool, n)
    if best is None:
        raise PlanningError('no feasible start: no placement of %d agents on viewpoints near the station obeys '
                            'the mesh constraint (%s, range %.1f m)' % (n, problem.rule.mode, problem.rule.range))
    notes.append('start cells moved to meet the mesh constraint')
    return best


def _search_start(problem, pool, n, budget=200000):
    steps = [0]

    def extend(chosen, rest):
        if len(chosen) == n:
            return list(chosen) if problem.mesh_ok(tuple(chosen)) else None
        for k, c in enumerate(rest):
            steps[0] += 1
            if steps[0] > budget:
                return None
            found = extend(chosen + [c], rest[k + 1:])
            if found:
                return found
        return None

    return extend([], list(pool))


def poses_from_cells(problem, cell_path, height, single):
    """(x, y, z, yaw) poses: yaw = atan2 of the step from the previous point, the first from (0, 0); a zero
    step keeps the previous yaw. A single agent's idle steps are dropped."""
    cells = list(cell_path)
    if single:
        cells = [c for k, c in enumerate(cells) if k == 0 or c != cells[k - 1]]
    poses = []
    px, py, yaw = 0.0, 0.0, 0.0
    for c in cells:
        x, y = float(problem.xy[c][0]), float(problem.xy[c][1])
        if abs(x - px) > 1e-12 or abs(y - py) > 1e-12:
            yaw = math.atan2(y - py, x - px)
        poses.append((x, y, float(height), yaw))
        px, py = x, y
    return poses, cells


def plan_coverage(polygon, config=None):
    """Plan coverage paths for ``polygon`` (list of (x, y) in pegasus_map) with ``config``.

    With an altitude stagger (``altitude_step`` > 0, several drones) the plan is first made with every drone at
    one height and kept when ``check_plan`` finds its mesh rule holding at the controller's staggered heights
    (the one-height links are a superset of the staggered ones, so its reachable viewpoints are the flown
    ones). Otherwise it is planned again twice, with each drone's station links at its own height and with the
    margin for every station link (drone-drone links with the margin in both, see :class:`CoverageProblem`),
    and the better plan (viewpoints covered, then poses) is kept; both hold at the flown heights. When neither
    finds a plan, the one-height plan is kept with a warning in ``stats['warnings']``;
    ``stats['altitude_model']`` says which was kept.

    Raises :class:`PlanningError` for an invalid polygon or configuration, a grid of more than max_cells cells,
    a problem that would need more than max_memory_mb (checked before the large tables are allocated), or no
    feasible start.
    """
    started = time.monotonic()
    config = (config or PlannerConfig()).validated()
    polygon = validate_polygon(polygon)
    if config.altitude_step <= 0 or len(config.agents) < 2:
        return _plan(polygon, config, started, 'one height' if len(config.agents) > 1 else 'one drone')
    flat = _plan(polygon, dataclasses.replace(config, altitude_step=0.0), started, 'one height, holds staggered')
    broken = set(p.split(':')[0] for p in check_plan(flat.paths, config) if ': mesh' in p)
    if not broken:
        flat.stats['planning_time_s'] = time.monotonic() - started
        return flat
    kept, errors = None, []
    for model, per_drone in ((PER_DRONE_STATION_LINKS, True), ('stagger margin', False)):
        try:
            result = _plan(polygon, config, started, model, per_drone_station=per_drone)
        except PlanningError as error:
            errors.append('%s: %s' % (model, error))
            continue
        # the per-drone links reach more, but the planners' trees and hop levels then assume the lowest drone's
        # station links for every drone and their plans can take more poses (5 drones on 200 x 200 m: 601
        # against the margin's 506): both are made and the better kept
        if kept is None or (result.stats['covered'], -result.stats['total_poses']) > (
                kept.stats['covered'], -kept.stats['total_poses']):
            kept = result
    if kept is None:
        # The margin is conservative (every station link from the highest drone); with per-drone links a fleet
        # can still find no start (drone 0 out of range too). Keep the one-height plan and say so before flying.
        warning = ("the plan breaks the mesh rule at %d indices at the controller's staggered heights (drone i "
                   "%.1f m x i higher) and no plan holds at those heights (%s): lower altitude_step or "
                   'agents_hover_height, or fly fewer drones' % (len(broken), config.altitude_step,
                                                                 '; '.join(errors)))
        flat.stats['altitude_model'] = 'one height, breaks staggered'
        flat.stats.setdefault('warnings', []).append(warning)
        flat.notes.append(warning)
        flat.stats['planning_time_s'] = time.monotonic() - started
        return flat
    kept.notes.append('the plan with every drone at one height breaks the mesh rule at %d indices at the '
                      "controller's staggered heights (altitude_step %.1f m): planned again with %s"
                      % (len(broken), config.altitude_step, kept.stats['altitude_model']))
    kept.stats['planning_time_s'] = time.monotonic() - started
    return kept


def _plan(polygon, config, started, altitude_model, per_drone_station=False):
    """plan_coverage on one link model (``config.altitude_step`` 0: one height; else the stagger margin, with
    each drone's own station links when ``per_drone_station``)."""
    notes = []
    grid_size, note = resolve_grid_size(config)
    if note:
        notes.append(note)
    grid = generate_viewpoints(polygon, grid_size, max_cells=config.max_cells)
    n = len(config.agents)
    V = len(grid.viewpoint_cells)
    algorithms = choose_algorithm(config, V, n)
    if algorithms != [config.algorithm]:
        notes.append('algorithm %s: %s (%d drones, %d viewpoints)' % (config.algorithm, ' and '.join(algorithms),
                                                                    n, V))
    memory = max(require_memory(config, V, n, a) for a in algorithms)
    problem = CoverageProblem(grid, config, per_drone_station=per_drone_station)
    start = start_cells(problem, notes)
    reachable = problem.reachable_cells()
    best = None
    for algorithm in algorithms:
        cell_paths, work = _run(algorithm, problem, config, start, reachable, started, notes)
        covered = len(set(c for cells in cell_paths for c in cells))
        score = (-covered, sum(len(p) for p in cell_paths))
        if best is None or score < best[0]:
            best = (score, algorithm, cell_paths, work)
    _, algorithm, cell_paths, work = best
    if len(algorithms) > 1:
        notes.append('kept the %s plan' % algorithm)
    paths, cells_by_agent = {}, {}
    for agent, cells in zip(config.agents, cell_paths):
        paths[agent], cells_by_agent[agent] = poses_from_cells(problem, cells, config.agents_hover_height, n == 1)
    elapsed = time.monotonic() - started
    visited = set(c for cells in cells_by_agent.values() for c in cells)
    viewpoints = [tuple(map(float, p)) for p in problem.xy]
    uncovered = [viewpoints[c] for c in range(problem.V) if c not in visited]
    unreachable_idx = [c for c in range(problem.V) if not reachable[c]]
    if unreachable_idx:
        notes.append('%d viewpoints cannot be reached without breaking the mesh constraint' % len(unreachable_idx))
    left = [c for c in range(problem.V) if c not in visited and reachable[c]]
    if left:
        notes.append('%d reachable viewpoints left uncovered' % len(left))
    sizes = [len(paths[a]) for a in config.agents]
    total = sum(sizes)
    stats = {
        'viewpoints': problem.V,
        'reachable': int(reachable.sum()),
        'path_sizes': sizes,
        'total_poses': total,
        'revisits': total - len(visited),
        'covered': len(visited),
        'coverage_pct': 100.0 * len(visited) / problem.V,
        'path_lengths_m': [_length(paths[a]) for a in config.agents],
        'planning_time_s': elapsed,
        'algorithm': algorithm,
        'mesh_constraint': config.mesh_constraint,
        'transition_check': config.transition_check,
        'memory_estimate_mb': memory / (1024.0 * 1024.0),
        'steps': max(sizes),
        'altitude_model': altitude_model,
    }
    stats.update(work)
    return PlanResult(grid_size=grid_size, viewpoints=viewpoints, paths=paths, uncovered=uncovered,
                      unreachable=[viewpoints[c] for c in unreachable_idx], unreachable_indices=unreachable_idx,
                      notes=notes, stats=stats, grid=grid, cell_paths=cells_by_agent)


def _run(algorithm, problem, config, start, reachable, started, notes):
    """(cell paths, work statistics) of one algorithm; notes about its safety stops are appended."""
    n = problem.n_agents
    if algorithm == 'thesis':
        from .thesis_astar import ThesisPlanner, sequential_to_paths
        planner = ThesisPlanner(problem, config)
        states = planner.plan(start, started)
        work = {'expansions': planner.expansions, 'iterations': planner.iterations}
        if planner.stopped_on_time:
            notes.append('thesis search stopped after %.0f s (2 x time_limit_s)' % planner.time_limit)
        if planner.stopped_on_memory:
            notes.append('thesis search iterations cut at %d nodes (max_memory_mb)' % planner.max_nodes)
        return sequential_to_paths(states, n), work
    if algorithm == 'fleet':
        from .fleet import FleetPlanner
        planner = FleetPlanner(problem, config)
        cell_paths = planner.plan(start, reachable, deadline=started + config.time_limit_s)
        if planner.stopped_on_time:
            notes.append('fleet planner reached time_limit_s %.0f s: fewer variants tried' % config.time_limit_s)
        return cell_paths, dict(planner.work)
    from .lockstep import LockstepPlanner
    planner = LockstepPlanner(problem, config)
    cell_paths = planner.plan(start, reachable, started)
    work = dict(planner.work)
    if work.pop('time_limit_hit', False):
        notes.append('lockstep search reached time_limit_s %.0f s and finished greedily' % config.time_limit_s)
    return cell_paths, work


def _length(poses):
    return sum(math.hypot(b[0] - a[0], b[1] - a[1]) for a, b in zip(poses, poses[1:]))


def verify(result, config):
    """check_plan on a PlanResult (grid moves and viewpoints included)."""
    return check_plan(result.paths, config.validated(), grid_size=result.grid_size, viewpoints=result.viewpoints)

