"""The architecture's rules (docs/architecture.md), checked by reading the sources' imports.

- no import cycle among the project's modules (imports inside functions count too);
- ``sitl_plant`` and ``autopilot`` never import each other or ``groundstation``;
- in ``groundstation`` only ``groundstation/harness/`` imports ``autopilot`` or ``sitl_plant``;
- ``ftsitl.mavlink`` imports nothing of the project but itself (pymavlink, numpy, stdlib);
- no source module over 600 lines.
"""
from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("ftsitl", "autopilot", "sitl_plant", "groundstation")
MAX_LINES = 600


def _modules() -> dict[str, Path]:
    out = {}
    for pkg in PACKAGES:
        for path in sorted((ROOT / pkg).rglob("*.py")):
            parts = list(path.relative_to(ROOT).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            out[".".join(parts)] = path
    return out


MODULES = _modules()


def _is_package(name: str) -> bool:
    return MODULES[name].name == "__init__.py"


def _resolve(name: str) -> str | None:
    """The project module an imported dotted name lands in (longest known prefix)."""
    parts = name.split(".")
    while parts:
        cand = ".".join(parts)
        if cand in MODULES:
            return cand
        parts.pop()
    return None


def imports_of(module: str) -> set[str]:
    """Project modules that ``module`` imports, at module level or inside functions."""
    tree = ast.parse(MODULES[module].read_bytes())
    package = module if _is_package(module) else module.rpartition(".")[0]
    out: set[str] = set()
    type_only = {id(n) for top in ast.walk(tree) if isinstance(top, ast.If)
                 and getattr(top.test, "id", getattr(top.test, "attr", "")) == "TYPE_CHECKING"
                 for n in ast.walk(top)}
    for node in ast.walk(tree):
        if id(node) in type_only:      # annotations only: never imported at run time
            continue
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - (node.level - 1)]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            # "from pkg import name": the submodule pkg.name if there is one, else pkg itself
            targets = [f"{mod}.{a.name}" if f"{mod}.{a.name}" in MODULES else mod for a in node.names]
        else:
            continue
        for t in targets:
            r = _resolve(t)
            if r is not None and r != module:
                out.add(r)
    return out


GRAPH = {m: imports_of(m) for m in MODULES}


def _cycles() -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan)."""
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
        for w in GRAPH[v]:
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

    for v in sorted(GRAPH):
        if v not in index:
            visit(v)
    return out


def _top(module: str) -> str:
    return module.split(".")[0]


def test_the_scan_sees_the_project():
    assert {"autopilot.core.step", "sitl_plant.world", "groundstation.cli", "ftsitl.mavlink.mission",
            "groundstation.harness.scenario.inproc"} <= set(MODULES)
    assert "autopilot.core" in GRAPH["groundstation.harness.scenario.inproc"]
    assert "ftsitl.mavlink.mission" in GRAPH["autopilot.gcs.mission_server"]


def test_no_import_cycle():
    assert _cycles() == []


def test_a_cycle_would_be_found(monkeypatch):
    monkeypatch.setitem(GRAPH, "ftsitl.mavlink.dialect", GRAPH["ftsitl.mavlink.dialect"] | {"ftsitl.mavlink.text"})
    assert ["ftsitl.mavlink.dialect", "ftsitl.mavlink.text"] in _cycles()


@pytest.mark.parametrize("package, forbidden", [("autopilot", {"sitl_plant", "groundstation"}),
                                                ("sitl_plant", {"autopilot", "groundstation"})])
def test_plant_and_autopilot_never_import_each_other(package, forbidden):
    bad = sorted((m, t) for m in GRAPH if _top(m) == package for t in GRAPH[m] if _top(t) in forbidden)
    assert bad == []


def test_only_the_harness_of_the_ground_station_imports_the_vehicle():
    bad = sorted((m, t) for m in GRAPH
                 if _top(m) == "groundstation" and not m.startswith("groundstation.harness")
                 for t in GRAPH[m] if _top(t) in ("autopilot", "sitl_plant"))
    assert bad == []
    # and the harness does use them: the rule is not vacuous
    assert any(_top(t) == "autopilot" for m in GRAPH if m.startswith("groundstation.harness") for t in GRAPH[m])


def test_the_shared_mavlink_layer_stands_alone():
    bad = sorted((m, t) for m in GRAPH if m.startswith("ftsitl.mavlink")
                 for t in GRAPH[m] if not t.startswith("ftsitl.mavlink"))
    assert bad == []
    for m in GRAPH:
        if m.startswith("ftsitl.mavlink"):
            tree = ast.parse(MODULES[m].read_bytes())
            third = {a.name.split(".")[0] for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}
            third |= {(n.module or "").split(".")[0] for n in ast.walk(tree)
                      if isinstance(n, ast.ImportFrom) and not n.level}
            assert third - {"pymavlink", "numpy", "__future__"} <= {
                "os", "math", "struct", "json", "itertools", "dataclasses", "pathlib", "typing", "hashlib",
                "hmac", "time", "enum", "collections", "functools", "secrets"}, (m, third)


def test_no_module_over_600_lines():
    long = {m: n for m, p in MODULES.items() if (n := len(p.read_text().splitlines())) > MAX_LINES}
    assert long == {}
