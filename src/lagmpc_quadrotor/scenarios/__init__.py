"""Quadrotor scenarios: TOML configuration -> controller, plant, trajectory -> a run.

:mod:`.config` holds the defaults, the schema and the loading; :mod:`.build` turns a
validated configuration into a controller, plant and trajectory and runs it.
"""

from .build import (
    ScenarioRun,
    build,
    design_model,
    flight_controller,
    plant_params,
    rotorpy_plant,
    run,
    scenario_input_bounds,
    state_bounds,
    tilt_cone_rows,
    true_tilt_deg,
)
from .config import (
    DEFAULTS,
    SCHEMA,
    ConfigError,
    apply_settings,
    list_scenarios,
    load_scenario,
    validate,
)

__all__ = [
    "DEFAULTS",
    "SCHEMA",
    "ConfigError",
    "ScenarioRun",
    "apply_settings",
    "build",
    "design_model",
    "flight_controller",
    "list_scenarios",
    "load_scenario",
    "plant_params",
    "rotorpy_plant",
    "run",
    "scenario_input_bounds",
    "state_bounds",
    "tilt_cone_rows",
    "true_tilt_deg",
    "validate",
]
