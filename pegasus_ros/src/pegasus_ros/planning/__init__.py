"""Planning layer (thesis section 3.3.2): viewpoint grid and multi-agent coverage paths (pure Python).

``plan_coverage(polygon, PlannerConfig(...))`` -> :class:`PlanResult`; ``check_plan`` verifies a plan's
constraints at every lockstep index; :class:`PlanningError` reports invalid input.
"""
from .config import PlannerConfig, resolve_grid_size  # noqa: F401
from .geometry import Grid, PlanningError, generate_viewpoints, points_inside, validate_polygon  # noqa: F401
from .model import CoverageProblem, MeshRule, check_plan, lockstep_positions  # noqa: F401
from .planner import PlanResult, plan_coverage, verify  # noqa: F401
