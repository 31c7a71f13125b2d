"""TOML in and out of the package: `tomllib` (or `tomli` before Python 3.11) to read, `tomli_w`
to write. The package writes no TOML by hand: settings given beside a case go to the core as
overrides (a dotted key and its value as TOML text), which applies them to the case's text.
`sandquake.scale` edits a whole case, comments kept, with tomlkit."""

from __future__ import annotations

import os
import sys
from collections.abc import Mapping
from typing import Any, Dict, List, Optional, Tuple

import tomli_w

if sys.version_info >= (3, 11):
    import tomllib
else:  # Python < 3.11: the same parser, as a package
    import tomli as tomllib

__all__ = ["tomllib", "plain", "value_text", "read_value", "overrides", "dumps", "nest"]


def plain(value: Any) -> Any:
    """`value` as the Python types tomli-w writes: numpy scalars and arrays as numbers, bools
    and lists, paths as strings, tuples as lists, mappings as dicts (recursively)."""
    if isinstance(value, Mapping):
        return {str(k): plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value]
    if isinstance(value, os.PathLike):
        return os.fspath(value)
    tolist = getattr(value, "tolist", None)  # numpy scalars and arrays, without importing numpy
    if tolist is not None and type(value).__module__ == "numpy":
        return plain(tolist())
    return value


def read_value(text: str) -> Any:
    """A `--set KEY=VALUE` value as `sandquake run --set` reads it: a TOML value (9, 9.0, 1e3,
    true, "sine"), or else the text as a string (sine)."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def value_text(value: Any) -> str:
    """One setting's value as TOML value text on one line: `3.0`, `true`, `"sine"`, `[1, 2]`,
    `{ model = "linear", stiffness = 10000.0 }` (a dict is an inline table). Raises TypeError
    for a value TOML cannot hold (None, an object)."""
    v = plain(value)
    if v is None:
        raise TypeError("None has no TOML value: leave the key out to keep the case's own")
    try:
        # written as the one item of a list inside a list: tomli-w writes a dict there as an
        # inline table (at the top it would be a [table]), and every item on a line of its own
        text = tomli_w.dumps({"v": [[v]]})
    except TypeError as e:
        raise TypeError(f"setting value {value!r}: {e}") from None
    lines = [line.strip() for line in text.splitlines()]
    # lines: 'v = [', '[', <the value over one or more lines, ending with ','>, '],', ']'.
    # Strings are written with their line breaks escaped, so a line break is only ever the
    # layout of an array: an item line ends with ',', an opening line with '[', a closing one
    # starts with ']'. Joined on one line:
    if lines[:2] != ["v = [", "["] or lines[-2:] != ["],", "]"]:
        raise AssertionError(f"unexpected tomli-w layout: {text!r}")
    one_line = ""
    for line in lines[2:-2]:
        if line.startswith("]"):
            one_line = one_line[:-1] + line  # the last item's comma dropped
        elif one_line.endswith("[") or not one_line:
            one_line += line
        else:
            one_line += " " + line
    one_line = one_line[:-1]  # the item's own comma
    # the text must read back as the value (compared as tomli-w writes both: NaN included)
    back = tomllib.loads(f"v = {one_line}")["v"]
    if tomli_w.dumps({"v": [[back]]}) != text:
        raise AssertionError(f"{value!r} written as {one_line!r}")
    return one_line


def overrides(settings: Optional[Mapping[str, Any]]) -> List[Tuple[str, str]]:
    """{dotted key: value} as the native module's overrides, [(dotted key, TOML value text)], in
    the mapping's order (a later key wins where two set the same)."""
    if not settings:
        return []
    if not isinstance(settings, Mapping):
        raise TypeError(f"overrides must be a mapping {{dotted key: value}}, got {type(settings).__name__}")
    out = []
    for key, value in settings.items():
        if not isinstance(key, str):
            raise TypeError(f"override key {key!r}: give the dotted key as a string, e.g. 'motion.amplitude'")
        try:
            out.append((key, value_text(value)))
        except TypeError as e:
            raise TypeError(f"override {key}: {e}") from None
    return out


def dumps(tables: Mapping[str, Any]) -> str:
    """A TOML document of nested tables {"contact": {"normal": {...}}, ...}."""
    return tomli_w.dumps(plain(tables))


def nest(sections: Mapping[str, Mapping[str, Any]]) -> Dict[str, Any]:
    """Sections named by dotted paths {"contact.normal": {...}} as nested tables
    {"contact": {"normal": {...}}}; a section inside another given one is merged into it.
    Raises ValueError for a key given twice."""
    root: Dict[str, Any] = {}
    for name, keys in sections.items():
        table = root
        path = name.split(".")
        for k, part in enumerate(path):
            sub = table.setdefault(part, {})
            if not isinstance(sub, dict):
                raise ValueError(f"section {name}: {'.'.join(path[:k + 1])} is already a value, not a table")
            table = sub
        for key, value in keys.items():
            if key in table and not (isinstance(table[key], dict) and isinstance(value, Mapping)):
                raise ValueError(f"{name}.{key} is given twice")
            if key in table:
                table[key].update(plain(value))
            else:
                table[key] = plain(value)
    return root
