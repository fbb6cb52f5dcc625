"""Simulation stage: run exported models in CalculiX to prove they are simulation-ready."""

from .calculix import SimulationError, SimulationResult, run_valve_opening, valve_opening_step

__all__ = ["SimulationError", "SimulationResult", "run_valve_opening", "valve_opening_step"]
