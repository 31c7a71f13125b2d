"""Scenes built from arrays, with settings given as keyword sections."""

from __future__ import annotations

import os
from typing import Any, Dict, Mapping, Optional, Union

import numpy as np

from . import _toml
from ._native import Simulation

#: Settings of a scene built from arrays when a section is not given: the paper's Table 2
#: contact law, gravity, no water, no shaking, dt automatic.
DEFAULTS: Dict[str, Dict[str, Any]] = {
    "simulation": {"duration": 0.01, "dt": "auto"},
    "contact.normal": {"model": "linear", "stiffness": 1.4e5},
    "contact.tangential": {"model": "coulomb", "stiffness": 3.5e4, "friction": 0.5},
    "contact.damping": {"model": "dashpot", "normal": 2.6, "tangential": 0.6},
}


def to_toml(sections: Mapping[str, Mapping[str, Any]]) -> str:
    """Case text (written by tomli-w) from sections named by their dotted table paths:
    {"contact.normal": {"model": "linear", ...}, "water": {...}}. Values are numbers, strings,
    booleans, lists and dicts (numpy scalars and arrays too)."""
    return _toml.dumps(_toml.nest(sections))


def from_arrays(
    positions,
    radii,
    roles,
    *,
    threads: int = 1,
    base_dir: Union[str, "os.PathLike[str]"] = ".",
    overrides: Optional[Mapping[str, Any]] = None,
    **sections: Mapping[str, Any],
) -> Simulation:
    """A simulation of particles given as arrays, instead of a case file's packing.

    positions: (N, 2) m; radii: (N,) m; roles: (N,) what each particle is: 0 grain, 1 wall
    particle (laminar, or with frame={"walls": "rigid"} moving with the ground), 2 bottom row
    (moves with the ground), sorted in that order. The simulation's `roles` gives them back in
    the same codes.

    Keyword sections are the case file's tables (docs/cases.md), a dotted table written as a
    double underscore or given through a dict: ``contact__normal={"model": "hysteretic", ...}``,
    ``water={...}``, ``motion={"type": "sine", ...}``. A section given replaces the section of
    ``DEFAULTS`` of its name (and those inside it); missing sections take ``DEFAULTS``.
    `overrides` ({dotted key: value}, as `Simulation.from_case` takes) are applied on top, and
    an error at one of them names it (``--set KEY=VALUE``). Relative paths in the settings (a
    motion record) are taken from `base_dir`. The start relaxes the packing on `threads`
    threads (the results do not depend on it).
    """
    given = {name.replace("__", "."): dict(keys) for name, keys in sections.items()}
    # a given section replaces the default of its name and those inside it
    merged = {k: dict(v) for k, v in DEFAULTS.items() if not any(k == g or k.startswith(g + ".") for g in given)}
    merged.update(given)
    return Simulation.from_arrays(
        np.ascontiguousarray(positions, dtype=np.float64),
        np.ascontiguousarray(radii, dtype=np.float64),
        np.ascontiguousarray(roles, dtype=np.uint8),
        to_toml(merged),
        base_dir,
        threads,
        _toml.overrides(overrides),
    )
