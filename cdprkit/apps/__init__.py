"""Applications on top of the library: whole logs solved (`solve_log`), synthetic logs
(`simulate_log`), and the paper's Table 1 on a bundle (`cdprkit.apps.bench`)."""

from .simulate import SimulationReport, Trajectory, simulate_log
from .solve_log import SolveLogSummary, solve_log

__all__ = ["SimulationReport", "SolveLogSummary", "Trajectory", "simulate_log", "solve_log"]
