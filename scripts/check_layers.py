#!/usr/bin/env python3
"""Lists the module imports of the core crate (crates/sandquake/src) and fails when they form a
cycle.

Usage: python3 scripts/check_layers.py [SRC_DIR] [--list]

A module is a file (`pore/faces.rs` is `pore::faces`, `pore/mod.rs` is `pore`). A module
imports another when its code names it: `crate::a::b` paths (in `use` lines, brace groups
expanded, and inline in code), `super::` and `self::` paths, and a child named by its bare name
in a `mod.rs` (`faces::Faces`). A path is charged to the longest module prefix it names. What
does not count: comments and doc links, string literals, `mod child;` declarations, and
`#[cfg(test)]` modules (tests may reach across layers; production code may not).

Exit status 0 when the import graph has no cycle, 1 with each cycle listed when it has.
`--list` prints every module's imports too.
"""
import pathlib
import re
import sys

ROOT = pathlib.Path(__file__).resolve().parent.parent


def module_of(src, path):
    rel = path.relative_to(src).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] in ("mod", "lib"):
        parts = parts[:-1]
    return tuple(parts)


def strip(text):
    """The code without comments, string and char literals, and `#[cfg(test)]` modules."""
    out, i, n = [], 0, len(text)
    while i < n:
        c = text[i]
        if text.startswith("//", i):
            j = text.find("\n", i)
            i = n if j < 0 else j
        elif text.startswith("/*", i):
            depth, i = 1, i + 2
            while i < n and depth:
                if text.startswith("/*", i):
                    depth, i = depth + 1, i + 2
                elif text.startswith("*/", i):
                    depth, i = depth - 1, i + 2
                else:
                    i += 1
        elif text.startswith('r#"', i) or text.startswith('r"', i):
            hashes = 1 if text[i + 1] == "#" else 0
            end = '"' + "#" * hashes
            j = text.find(end, i + 2 + hashes)
            i = n if j < 0 else j + len(end)
            out.append('""')
        elif c == '"':
            i += 1
            while i < n and text[i] != '"':
                i += 2 if text[i] == "\\" else 1
            i += 1
            out.append('""')
        elif c == "'" and re.match(r"'(\\.|[^\\'])'", text[i:i + 4] + "  "):
            m = re.match(r"'(\\[^']*|[^\\'])'", text[i:])
            i += len(m.group(0)) if m else 1
        else:
            out.append(c)
            i += 1
    code = "".join(out)
    # drop #[cfg(test)] mod NAME { ... } blocks
    while True:
        m = re.search(r"#\[cfg\(test\)\]\s*(pub(\([^)]*\))?\s+)?mod\s+\w+\s*\{", code)
        if not m:
            return code
        depth, j = 1, m.end()
        while j < len(code) and depth:
            depth += {"{": 1, "}": -1}.get(code[j], 0)
            j += 1
        code = code[:m.start()] + code[j:]


def expand_use(tree):
    """`a::{b, c::{d, e}}` -> [a::b, a::c::d, a::c::e]."""
    tree = re.sub(r"\s+", "", tree)
    m = re.match(r"^(.*?)\{(.*)\}$", tree)
    if not m:
        return [tree]
    prefix, inner = m.group(1), m.group(2)
    items, depth, cur = [], 0, ""
    for ch in inner:
        if ch == "," and depth == 0:
            items.append(cur)
            cur = ""
            continue
        depth += {"{": 1, "}": -1}.get(ch, 0)
        cur += ch
    items.append(cur)
    return [p for it in items if it for p in expand_use(prefix + it)]


def imports(src):
    files = sorted(src.rglob("*.rs"))
    modules = {module_of(src, f): f for f in files}
    graph = {}
    for mod, f in modules.items():
        code = strip(f.read_text())
        children = {m[-1] for m in modules if len(m) == len(mod) + 1 and m[:-1] == mod}
        paths = []
        for m in re.finditer(r"\buse\s+([^;]+);", code):
            paths += expand_use(m.group(1))
        body = re.sub(r"\buse\s+[^;]+;", "", code)
        paths += re.findall(r"\b(?:crate|super|self)(?:::\w+)+", body)
        if f.name == "mod.rs" or mod == ():
            for head, tail in re.findall(r"(?<![:\w])(\w+)((?:::\w+)+)", body):
                if head in children:
                    paths.append(head + tail)
        deps = set()
        for p in paths:
            segs = [s for s in p.split("::") if s and s != "*"]
            if not segs:
                continue
            if segs[0] == "crate":
                base, rest = (), segs[1:]
            elif segs[0] == "super":
                base, rest = mod, segs
                while rest and rest[0] == "super":
                    base, rest = base[:-1], rest[1:]
            elif segs[0] == "self":
                base, rest = mod, segs[1:]
            elif segs[0] in children:
                base, rest = mod, segs
            else:
                continue  # another crate or std
            target = base
            for s in rest:
                if target + (s,) in modules:
                    target = target + (s,)
                else:
                    break
            if target != mod and target in modules and target != ():
                deps.add(target)
        graph[mod] = deps
    return graph


def cycles(graph):
    """The strongly connected components with more than one module (Tarjan)."""
    index, low, stack, on, out, counter = {}, {}, [], set(), [], [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    sys.setrecursionlimit(10000)
    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def name(m):
    return "::".join(m) or "crate"


def main():
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    src = pathlib.Path(args[0]) if args else ROOT / "crates" / "sandquake" / "src"
    graph = imports(src)
    if "--list" in sys.argv:
        for m in sorted(graph):
            print(f"{name(m)} -> {', '.join(name(d) for d in sorted(graph[m])) or '-'}")
    found = cycles(graph)
    if not found:
        print(f"check_layers: {len(graph)} modules of {src}, no import cycle")
        return 0
    for comp in found:
        inside = {m for m in comp}
        print(f"check_layers: an import cycle of {len(comp)} modules:")
        for m in comp:
            print(f"  {name(m)} -> {', '.join(name(d) for d in sorted(graph[m] & inside))}")
    print("check_layers: each module may import only the modules below it; see docs/architecture.md")
    return 1


if __name__ == "__main__":
    sys.exit(main())
