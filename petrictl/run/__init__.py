"""Running a task: the execution loop (the paper's Algorithm 1), the world it acts on, a whole run
from a configuration (``run_session``), the simulated world's adapter, the simulated teacher and the
run log."""
