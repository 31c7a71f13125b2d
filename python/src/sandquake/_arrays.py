"""Scenes built from arrays, with settings given as keyword sections."""

from __future__ import annotations

from typing import Any, Mapping

import numpy as np

from ._native import Simulation

#: Settings of a scene built from arrays when a section is not given: the paper's Table 2
#: contact law, gravity, no water, no shaking, dt automatic.
DEFAULTS: dict[str, dict[str, Any]] = {
    "simulation": {"duration": 0.01, "dt": "auto"},
    "contact.normal": {"model": "linear", "stiffness": 1.4e5},
    "contact.tangential": {"model": "coulomb", "stiffness": 3.5e4, "friction": 0.5},
    "contact.damping": {"model": "dashpot", "normal": 2.6, "tangential": 0.6},
}


def _value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float, np.floating, np.integer)):
        return repr(float(v)) if isinstance(v, (float, np.floating)) else str(int(v))
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    raise TypeError(f"setting value {v!r}: allowed are numbers, strings and booleans")


def to_toml(sections: Mapping[str, Mapping[str, Any]]) -> str:
    """Case text from sections {"contact.normal": {"model": "linear", ...}, ...}."""
    lines = []
    for name, keys in sections.items():
        lines.append(f"[{name}]")
        lines.extend(f"{k} = {_value(v)}" for k, v in keys.items())
        lines.append("")
    return "\n".join(lines)


def from_arrays(positions, radii, kinds, *, threads: int = 1, base_dir: str = ".", **sections: Mapping[str, Any]) -> Simulation:
    """A simulation of particles given as arrays.

    positions: (N, 2) m; radii: (N,) m; kinds: (N,) 0 grain, 1 wall particle (laminar or, with
    frame={"walls": "rigid"}, moving with the ground), 2 bottom row, sorted in that order; the
    simulation's `kinds` gives them back in the same codes.
    Keyword sections are the case file's tables, with dots written as in TOML through a dict
    or as double underscores: ``contact__normal={"model": "hysteretic", ...}``,
    ``water={...}``, ``motion={"type": "sine", ...}``. Missing sections take ``DEFAULTS``.
    """
    merged = {k: dict(v) for k, v in DEFAULTS.items()}
    for name, keys in sections.items():
        merged[name.replace("__", ".")] = dict(keys)
    return Simulation.from_arrays(
        np.ascontiguousarray(positions, dtype=np.float64),
        np.ascontiguousarray(radii, dtype=np.float64),
        np.ascontiguousarray(kinds, dtype=np.uint8),
        to_toml(merged),
        base_dir,
        threads,
    )
