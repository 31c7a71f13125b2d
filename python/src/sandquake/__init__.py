"""sandquake: 2D DEM of saturated sand under seismic shaking.

The stepper (`Simulation`) is the Rust core, through a thin native module; `results` reads
HDF5 output files as numpy arrays; `sweep` runs grids of case settings on Dask; `plot` (with
the `plot` extra: ``pip install 'sandquake[plot]'``, matplotlib) draws the paper's kinds of
figure. Settings given beside a case (`overrides={"motion.amplitude": 3.0}`) are applied by
the core as if the file said so. Warnings of a preparation or a run arrive as UserWarnings.
"""

from ._native import (
    ArgumentError,
    BlowUpError,
    CaseError,
    CheckpointError,
    InputError,
    OutputError,
    RunInterrupted,
    SandquakeError,
    UnstableError,
    __version__,
    resume_run,
)
from ._simulation import Simulation, run_case
from . import results
from ._arrays import from_arrays
from .sweep import sweep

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
    "OutputError",
    "ArgumentError",
    "RunInterrupted",
    "CheckpointError",
    "__version__",
]
