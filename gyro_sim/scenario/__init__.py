"""Scenarios of ``gyro-sim simulate``: the file format, its validation and the built-in ones."""

from gyro_sim.scenario.scenario import (
    builtin_scenario,
    load_scenario,
    Scenario,
    scenario_from_dict,
)

__all__ = ['builtin_scenario', 'load_scenario', 'Scenario', 'scenario_from_dict']
