"""sandquake: 2D DEM of saturated sand under seismic shaking.

The stepper (`Simulation`) is the Rust core, through a thin native module; `results` reads
HDF5 output files as numpy arrays, `plot` draws the paper's kinds of figure.
"""

from ._native import (
    ArgumentError,
    BlowUpError,
    CaseError,
    CheckpointError,
    InputError,
    RunInterrupted,
    SandquakeError,
    UnstableError,
    __version__,
    resume_run,
    run_case,
)
from ._native import Simulation as _NativeSimulation
from . import results
from ._arrays import from_arrays
from .sweep import sweep

Simulation = _NativeSimulation

__all__ = [
    "Simulation",
    "from_arrays",
    "sweep",
    "run_case",
    "resume_run",
    "results",
    "SandquakeError",
    "CaseError",
    "UnstableError",
    "BlowUpError",
    "InputError",
    "ArgumentError",
    "RunInterrupted",
    "CheckpointError",
    "__version__",
]
