"""Planner parameters (defaults: the thesis' three-drone simulation runs, but the hover height shared with the
controller: the real flight's 20 m) and the choice of the cell size."""
import ast
import dataclasses
import math
from typing import List, Optional, Tuple

from ..mission_defaults import AGENTS_HOVER_HEIGHT, ALTITUDE_STEP
from .geometry import PlanningError

MESH_CONSTRAINTS = ('connected', 'pairwise', 'original')
STATION_DISTANCES = ('3d', 'ground')
ALGORITHMS = ('auto', 'fleet', 'lockstep', 'thesis')
TRANSITION_CHECKS = ('auto', 'any_timing', 'synchronous', 'poses')


def agent_name(namespace):
    """``uav0`` for ``uav0``, ``/uav0``, ``/uav0/mavros`` (the original listed mavros namespaces)."""
    parts = [p for p in str(namespace).strip().split('/') if p]
    if parts and parts[-1] == 'mavros':
        parts = parts[:-1]
    if not parts:
        raise PlanningError('agent namespace %r has no name' % (namespace,))
    return parts[-1]


def parse_position(value, name='control_station_position'):
    """(x, y) from [x, y] or the original's string "[x, y]"; :class:`PlanningError` otherwise."""
    if isinstance(value, str):
        try:
            value = ast.literal_eval(value)
        except (ValueError, SyntaxError):
            raise PlanningError('%s %r is not "[x, y]"' % (name, value))
    try:
        x, y = (float(v) for v in value)
    except (TypeError, ValueError):
        raise PlanningError('%s must be [x, y], got %r' % (name, value))
    if not (math.isfinite(x) and math.isfinite(y)):
        raise PlanningError('%s must be finite, got %r' % (name, (x, y)))
    return x, y


@dataclasses.dataclass
class PlannerConfig:
    """Everything the planner needs besides the polygon.

    ``mesh_constraint``: ``connected`` (the agents and the station form a connected graph, multi-hop relays
    allowed), ``pairwise`` (the thesis text: every pair of agents in range, one agent in range of the station)
    or ``original`` (what the original code enforced with several agents: only "some agent strictly closer than
    mesh_distance to the station"). ``station_distance``: ``3d`` (drone at agents_hover_height, station on the
    ground) or ``ground``. ``algorithm``: ``lockstep`` (this port's planner) or ``thesis`` (the thesis'
    iterative A*). ``camera_file`` with ``front_overlap``/``side_overlap`` (%): the cell size is the smaller
    of the two viewpoint spacings at agents_hover_height (pegasus_fov's formula) instead of ``grid_size``.
    ``beam_width`` sets the lockstep planner's beam (0: chosen from the number of viewpoints);
    ``time_limit_s`` is a safety net on planning time (lockstep: past it the search narrows to a greedy one;
    thesis: its iterations stop after 2 x time_limit_s; fleet: no further sweep is tried), counted from the
    start of ``plan_coverage``, so that the plans it makes one after the other (``auto``'s two algorithms, the
    altitude stagger's fallbacks) share it.
    ``algorithm`` ``fleet`` is the planner for large fleets (doc/planner-scaling.md), ``auto`` (the default)
    runs both fleet and lockstep on small problems, keeping the better plan, and fleet otherwise.
    ``transition_check``: whether the mesh rule must also hold while the drones fly between two lockstep
    indices: ``any_timing`` (for any speeds and start times along the straight segments), ``synchronous``
    (drones starting together at one speed), ``poses`` (only at the poses, as in the thesis); ``auto`` is
    ``poses`` with algorithm thesis and ``any_timing`` otherwise.
    ``max_memory_mb``: the planner estimates the memory a plan needs before allocating it and refuses a
    problem that would need more.
    ``altitude_step``: pegasus_controller's altitude stagger (one parameter for both): agent i (in the order of
    ``agents``) flies at agents_hover_height + altitude_step * i. ``check_plan`` checks each drone at its own
    height; every algorithm (thesis included) keeps its plan at one height when that holds at these heights and
    otherwise plans with a margin (station links from the highest drone, drone-drone links within the
    horizontal range sqrt(d^2 - ((n - 1) altitude_step)^2)); see ``plan_coverage``. 0 plans every drone at one
    height, as the thesis and the original did (what reproduces their figures).
    """
    agents: List[str] = dataclasses.field(default_factory=lambda: ['uav0', 'uav1', 'uav2'])
    agents_hover_height: float = AGENTS_HOVER_HEIGHT
    grid_size: float = 10.0
    mesh_distance: float = 40.0
    control_station_position: Tuple[float, float] = (0.0, 0.0)
    depth_exit: int = 16
    c_power: float = 0.4
    retry_threshold: int = 8
    early_exit: int = 1024
    num_directions: int = 9
    mesh_constraint: str = 'connected'
    station_distance: str = '3d'
    algorithm: str = 'auto'
    max_cells: int = 2000
    camera_file: Optional[str] = None
    front_overlap: Optional[float] = None
    side_overlap: Optional[float] = None
    beam_width: int = 0
    time_limit_s: float = 20.0
    transition_check: str = 'auto'
    max_memory_mb: float = 1024.0
    altitude_step: float = ALTITUDE_STEP

    def validated(self):
        """A copy with normalised types; :class:`PlanningError` for a value that cannot work."""
        cfg = dataclasses.replace(self)
        agents = cfg.agents
        if isinstance(agents, str):
            agents = [a.strip() for a in agents.replace(',', ' ').split()]
        if not agents or any(not str(a).strip() for a in agents):
            raise PlanningError('agents must be a non-empty list of names')
        cfg.agents = [agent_name(a) for a in agents]
        if len(set(cfg.agents)) != len(cfg.agents):
            raise PlanningError('agent names must be distinct: %s' % cfg.agents)

        def number(name, positive=True, allow_zero=False):
            value = getattr(cfg, name)
            try:
                value = float(value)
            except (TypeError, ValueError):
                raise PlanningError('%s must be a number, got %r' % (name, value))
            if not math.isfinite(value) or (positive and (value < 0 or (value == 0 and not allow_zero))):
                raise PlanningError('%s must be a %s number, got %r'
                                    % (name, 'non-negative' if allow_zero else 'positive', value))
            setattr(cfg, name, value)

        def integer(name, minimum):
            value = getattr(cfg, name)
            try:
                if isinstance(value, bool) or float(value) != int(float(value)):
                    raise ValueError
                value = int(float(value))
            except (TypeError, ValueError, OverflowError):
                raise PlanningError('%s must be an integer, got %r' % (name, value))
            if value < minimum:
                raise PlanningError('%s must be at least %d, got %d' % (name, minimum, value))
            setattr(cfg, name, value)

        number('agents_hover_height', allow_zero=True)
        number('grid_size')
        number('mesh_distance')
        number('c_power')
        number('time_limit_s')
        number('max_memory_mb')
        number('altitude_step', allow_zero=True)
        integer('depth_exit', 1)
        integer('retry_threshold', 1)
        integer('early_exit', 1)
        integer('max_cells', 1)
        integer('beam_width', 0)
        integer('num_directions', 4)
        if cfg.num_directions not in (4, 9):
            raise PlanningError('num_directions must be 4 or 9, got %d' % cfg.num_directions)
        cfg.control_station_position = parse_position(cfg.control_station_position)
        for name, allowed in (('mesh_constraint', MESH_CONSTRAINTS), ('station_distance', STATION_DISTANCES),
                              ('algorithm', ALGORITHMS), ('transition_check', TRANSITION_CHECKS)):
            value = str(getattr(cfg, name)).strip().lower()
            if value not in allowed:
                raise PlanningError('%s must be one of %s, got %r' % (name, '|'.join(allowed), getattr(cfg, name)))
            setattr(cfg, name, value)
        for name in ('front_overlap', 'side_overlap'):
            value = getattr(cfg, name)
            if value is not None:
                try:
                    value = float(value)
                except (TypeError, ValueError):
                    raise PlanningError('%s must be a percentage, got %r' % (name, value))
                if not (math.isfinite(value) and 0.0 <= value < 100.0):
                    raise PlanningError('%s must be a percentage in [0, 100), got %r' % (name, value))
                setattr(cfg, name, value)
        if cfg.camera_file in ('',):
            cfg.camera_file = None
        if cfg.transition_check == 'auto':
            cfg.transition_check = 'poses' if cfg.algorithm == 'thesis' else 'any_timing'
        elif cfg.algorithm == 'thesis' and cfg.transition_check != 'poses':
            raise PlanningError('algorithm thesis checks the mesh rule at the poses only (as the thesis does): '
                                'use transition_check auto or poses with it, or another algorithm')
        return cfg


def resolve_grid_size(config):
    """(cell size in metres, note or None): ``grid_size``, or the camera's viewpoint spacing when a camera file
    is given (the smaller of the along- and across-track spacings, so that both overlaps are met)."""
    if not config.camera_file:
        return float(config.grid_size), None
    from pegasus_uav_ros.camera import CalibrationError, load_calibration, viewpoint_spacing
    if not config.agents_hover_height > 0:
        raise PlanningError('a camera-derived grid needs a positive agents_hover_height')
    front = 0.0 if config.front_overlap is None else config.front_overlap
    side = 0.0 if config.side_overlap is None else config.side_overlap
    try:
        calibration = load_calibration(config.camera_file)
        along, across = viewpoint_spacing(calibration, config.agents_hover_height, front, side)
    except (CalibrationError, ValueError) as exc:
        raise PlanningError('cannot derive the grid size from the camera: %s' % exc)
    size = min(along, across)
    note = ('grid size %.2f m from camera %s at %.1f m with %.0f %% front / %.0f %% side overlap '
            '(spacing %.2f m along, %.2f m across)' % (size, config.camera_file, config.agents_hover_height,
                                                       front, side, along, across))
    if config.front_overlap is None or config.side_overlap is None:
        note += '; a missing overlap counts as 0 %'
    return size, note
