"""The layering rule of the tree, as data, and a checker over every import.

Ranks, lowest first: a module may import only from a strictly lower rank (or from its own
package). Packages of one rank are peers and never import each other.

    paramspec                parameters declared once (type, bounds, unit, doc, C type):
                             the validation, docs tables and C structs derive from it
    plant, protocol          physics, the wire (they import neither hil nor each other)
    hil.errors               the error types
    hil.controllers          the software controllers (pure: numpy + stdlib)
    hil.config               YAML -> frozen SI dataclasses
    hil.bus, hil.record      the bus wrappers; the recording, metrics and figures
    hil.loop                 clock, timing, safety, wire, plant side, DSP side
    hil.dspkit, hil.fmi      the DSP kit in C, and the C DSP for in-process buses; the FMU
                             export of the plant (FMI co-simulation)
    hil.run, hil.live        composition of a run (offline, over the bus), its summary;
                             the live status on the console (snapshots, the viewer)
    hil.testing, hil.engine, hil.scope
                             harnesses for tests; the batched engine (N closed loops at
                             once, the scalar reference, the executors); the run in the
                             browser (it reads run directories only, so the benchmarks and
                             the commands can start it beside a run)
    hil.campaign             campaigns (reproduction, sweeps): they orchestrate, the engine
                             simulates
    hil.bench                every benchmark
    hil.doctor               inspection of the bench PC
    hil.api                  the documented Python API (Bench, Run), the pytest plugin,
                             the domain assertions; the composition the CLI calls
    hil.cli                  argument parsing and printing only
    hil.__main__             ``python -m hil``

Every import counts, also those inside functions and under ``TYPE_CHECKING``. Beyond the
ranks: no cycle between modules, and no private name (``_x``) imported from, or read off,
another module.
"""

from __future__ import annotations

import ast
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path

RANKS: dict[str, int] = {
    "paramspec": -1,
    "plant": 0,
    "protocol": 0,
    "hil.errors": 1,
    "hil.controllers": 2,
    "hil.config": 3,
    "hil.bus": 4,
    "hil.record": 4,
    "hil.loop": 5,
    "hil.dspkit": 6,
    "hil.fmi": 6,
    "hil.run": 7,
    "hil.live": 7,
    "hil.testing": 8,
    "hil.engine": 8,
    "hil.campaign": 9,
    "hil.bench": 10,
    "hil.scope": 8,
    "hil.doctor": 11,
    "hil.api": 12,
    "hil.cli": 13,
    "hil.__main__": 14,
}
CHECKED = ("paramspec", "plant", "protocol", "hil")


@dataclass(frozen=True)
class Import:
    importer: str  # module name of the file
    imported: str  # module imported (resolved, absolute)
    names: tuple[str, ...]  # names taken with "from ... import"
    line: int


def module_name(root: Path, path: Path) -> str:
    parts = list(path.relative_to(root).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _resolve(importer: str, is_package: bool, node: ast.ImportFrom) -> str:
    if not node.level:
        return node.module or ""
    base = importer.split(".")
    if not is_package:
        base = base[:-1]
    if node.level > 1:
        base = base[: len(base) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def imports_of(root: Path, path: Path, modules: set[str]) -> Iterator[Import]:
    """Every import in ``path`` (module level, in functions, under TYPE_CHECKING)."""
    name = module_name(root, path)
    tree = ast.parse(path.read_text(encoding="utf-8"))
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield Import(name, alias.name, (), node.lineno)
        elif isinstance(node, ast.ImportFrom):
            base = _resolve(name, path.name == "__init__.py", node)
            if base == "__future__":
                continue
            names = tuple(a.name for a in node.names)
            # "from pkg import mod" imports the module pkg.mod
            subs = [f"{base}.{n}" for n in names if f"{base}.{n}" in modules]
            for sub in subs:
                yield Import(name, sub, (), node.lineno)
            rest = tuple(n for n in names if f"{base}.{n}" not in modules)
            if rest or not subs:
                yield Import(name, base, rest, node.lineno)


def package_of(module: str) -> str | None:
    """The ranked package ``module`` belongs to (longest match), or None (stdlib etc.)."""
    best = None
    for pkg in RANKS:
        if module == pkg or module.startswith(pkg + "."):
            if best is None or len(pkg) > len(best):
                best = pkg
    return best


def all_modules(root: Path) -> dict[str, Path]:
    out = {}
    for top in CHECKED:
        for path in sorted((root / top).rglob("*.py")):
            out[module_name(root, path)] = path
    return out


def violations(root: Path) -> list[str]:
    """Every breach of the rule under ``root`` (a checkout), as readable lines."""
    modules = all_modules(root)
    found: list[str] = []
    graph: dict[str, set[str]] = {m: set() for m in modules}
    for mod, path in modules.items():
        where = f"{path.relative_to(root)}"
        src_pkg = package_of(mod)
        for imp in imports_of(root, path, set(modules)):
            dst_pkg = package_of(imp.imported)
            if imp.imported in modules or dst_pkg is not None:
                if imp.imported in modules:
                    graph[mod].add(imp.imported)
            if src_pkg is None and mod.startswith("hil"):
                if mod not in ("hil",):
                    found.append(f"{where}: module {mod} is in no ranked package")
                continue
            if dst_pkg is None:
                if imp.imported == "hil" or imp.imported.startswith("hil."):
                    found.append(f"{where}:{imp.line}: imports {imp.imported}, which is in "
                                 "no ranked package")
                continue
            if src_pkg is not None and dst_pkg != src_pkg:
                if RANKS[dst_pkg] >= RANKS[src_pkg]:
                    kind = "a peer" if RANKS[dst_pkg] == RANKS[src_pkg] else "upward"
                    found.append(f"{where}:{imp.line}: {src_pkg} imports {kind}: "
                                 f"{imp.imported}")
            private = [n for n in imp.names if n.startswith("_") and not n.startswith("__")]
            if private and imp.imported != mod:
                found.append(f"{where}:{imp.line}: imports private {', '.join(private)} "
                             f"from {imp.imported}")
        found.extend(_private_attribute_reads(root, path, set(modules)))
    found.extend(f"import cycle: {' -> '.join(c)}" for c in cycles(graph))
    return found


def _private_attribute_reads(root: Path, path: Path, modules: set[str]) -> Iterator[str]:
    """``mod._x`` where ``mod`` is a project module bound by an import in this file."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    bound: dict[str, str] = {}
    me = module_name(root, path)
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                if a.name in modules:
                    bound[a.asname or a.name.split(".")[0]] = a.name
        elif isinstance(node, ast.ImportFrom):
            base = _resolve(me, path.name == "__init__.py", node)
            for a in node.names:
                if f"{base}.{a.name}" in modules:
                    bound[a.asname or a.name] = f"{base}.{a.name}"
    for node in ast.walk(tree):
        if (isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name)
                and node.value.id in bound and node.attr.startswith("_")
                and not node.attr.startswith("__") and bound[node.value.id] != me):
            yield (f"{path.relative_to(root)}:{node.lineno}: reads private "
                   f"{bound[node.value.id]}.{node.attr}")


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components of more than one module (Tarjan), each as a path."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []
    counter = [0]

    def visit(v: str) -> None:
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in sorted(graph.get(v, ())):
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

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def lines_over(root: Path, limit: int, tops: Iterable[str]) -> list[str]:
    """Python modules under ``tops`` longer than ``limit`` lines."""
    out = []
    for top in tops:
        for path in sorted((root / top).rglob("*.py")):
            n = len(path.read_text(encoding="utf-8").splitlines())
            if n > limit:
                out.append(f"{path.relative_to(root)}: {n} lines")
    return out
