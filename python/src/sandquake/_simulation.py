"""`sandquake.Simulation` and `sandquake.run_case`: the native ones, with settings given beside a
case (`overrides`) as Python values."""

from __future__ import annotations

import os
from typing import Any, Mapping, Optional, Union

from . import _native, _toml

PathLike = Union[str, "os.PathLike[str]"]


class _SimulationType(type):
    """The type of `sandquake.Simulation`: every simulation is an instance of it (it is the
    native class's), and what it does not define itself comes from the native class (`load`,
    the properties' docs)."""

    def __instancecheck__(cls, obj: object) -> bool:
        return isinstance(obj, _native.Simulation)

    def __subclasscheck__(cls, sub: type) -> bool:
        return sub is cls or issubclass(sub, _native.Simulation)

    def __getattr__(cls, name: str) -> Any:
        return getattr(_native.Simulation, name)

    def __dir__(cls):
        return sorted(set(super().__dir__()) | set(dir(_native.Simulation)))


class Simulation(metaclass=_SimulationType):
    """A running scene: the Rust core's stepper (`sandquake._native.Simulation`, whose methods
    and properties a simulation has: step, run, positions, contacts(), sample(), save, ...).

    Made by `Simulation.from_case`, `Simulation.from_toml`, `Simulation.from_arrays` (or
    `sandquake.from_arrays`, with keyword sections) and `Simulation.load`. `overrides` are
    settings given beside the case, {dotted key: value}, e.g. ``{"motion.amplitude": 3.0,
    "water.pore_solver": "implicit", "output.blocks": {"rows": 2, "columns": 2}}``: applied to
    the case as if the file said so, and checked by the same schema and ranges; an error at one
    names it (a CaseError starting ``--set KEY=VALUE``). A key the file has is replaced, one it
    lacks is added; a dict is an inline table, for a table the file does not have or has inline
    (one it has under its own [header] is set key by key: ``"contact.normal.stiffness"``).
    Warnings of the preparation (a time step above an advisory limit, say) arrive as
    UserWarnings.
    """

    def __new__(cls, *args: Any, **kwargs: Any):
        raise TypeError("make a Simulation with Simulation.from_case, from_toml, from_arrays or load")

    @staticmethod
    def from_case(path: PathLike, threads: int = 1, *, overrides: Optional[Mapping[str, Any]] = None) -> "_native.Simulation":
        """The simulation of the case file `path`, with `overrides` applied; prepared (its
        packing settled, or read from the cache beside the case, and relaxed) on `threads`
        threads (0: all cores; the results do not depend on it)."""
        return _native.Simulation.from_case(path, threads, _toml.overrides(overrides))

    @staticmethod
    def from_toml(text: str, base_dir: PathLike = ".", threads: int = 1, *, overrides: Optional[Mapping[str, Any]] = None) -> "_native.Simulation":
        """The simulation of case text `text`, its relative paths (packing, motion record) taken
        from `base_dir`, with `overrides` applied; prepared on `threads` threads."""
        return _native.Simulation.from_toml(text, base_dir, threads, _toml.overrides(overrides))

    @staticmethod
    def from_arrays(
        positions,
        radii,
        roles,
        case_toml: str,
        base_dir: PathLike = ".",
        threads: int = 1,
        *,
        overrides: Optional[Mapping[str, Any]] = None,
    ) -> "_native.Simulation":
        """A simulation of particles given as arrays: positions (N, 2) m, radii (N,) m, roles
        (N,) uint8 (0 grain, 1 wall particle, 2 bottom row, sorted in that order) and
        `case_toml`, a case without a [packing] section, with `overrides` applied.
        `sandquake.from_arrays` takes the case's sections as keyword dicts instead."""
        return _native.Simulation.from_arrays(positions, radii, roles, case_toml, base_dir, threads, _toml.overrides(overrides))


def run_case(
    path: PathLike,
    output: PathLike,
    until: Optional[float] = None,
    threads: int = 1,
    checkpoint_interval: Optional[float] = None,
    *,
    overrides: Optional[Mapping[str, Any]] = None,
) -> None:
    """Runs the case file `path` exactly as `sandquake run` does (`sandquake run PATH -o OUTPUT
    --set KEY=VALUE ...`), writing HDF5 to `output`: to `until` s (default: the case's
    duration), on `threads` threads, with a checkpoint every `checkpoint_interval` s of
    simulated time and at the end when given, and `overrides` ({dotted key: value}) applied to
    the case (the file records them: attributes `case_toml` and `case_overrides`).

    Ctrl-C stops it between two output intervals, with a checkpoint written and the file marked
    interrupted, and raises KeyboardInterrupt; `resume_run` goes on. Warnings arrive as
    UserWarnings; errors as the package's exceptions (CaseError, UnstableError, BlowUpError,
    InputError for a case that cannot be read, OutputError for an output that cannot be
    written)."""
    _native.run_case(path, output, until, threads, checkpoint_interval, _toml.overrides(overrides))
