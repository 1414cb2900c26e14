"""Layers point one way (docs/architecture.md): every module of psl_repro, analysis/ and
paper_figures/ is in exactly one layer and imports only from its own layer or lower ones,
and no group of modules imports itself in a circle (lazy imports inside functions count)."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

#: Layers from the bottom; a module is matched by its longest prefix (docs/architecture.md).
LAYERS = [
    ("base", ["psl_repro.errors", "psl_repro.events", "psl_repro.settings", "psl_repro.seeding",
              "psl_repro.paths", "psl_repro.workers", "psl_repro.__init__", "psl_repro.atomic", "psl_repro.crash",
              "psl_repro.provenance", "psl_repro._version", "psl_repro.outcomes",
              "psl_repro.progress", "psl_repro.tomlfile", "psl_repro.kernels"]),
    ("engine", ["psl_repro.psl", "psl_repro.world", "psl_repro.demos", "psl_repro.trials", "psl_repro.eventlog",
                "psl_repro.learner", "psl_repro.learners", "psl_repro.baselines", "psl_repro.config",
                "psl_repro.verification", "psl_repro.single", "psl_repro.recognition", "psl_repro.envs"]),
    ("analysis", ["analysis"]),
    ("figures", ["paper_figures"]),
    ("composition", ["psl_repro.report", "psl_repro.report.figures", "psl_repro.report.render",
                     "psl_repro.report.inputs", "psl_repro.report.sections", "psl_repro.replay", "psl_repro.sweep", "psl_repro.experiment",
                     "psl_repro.benches", "psl_repro.explore", "psl_repro.simulate"]),
    ("api", ["psl_repro.api"]),  # what the command line does, callable from Python (a notebook)
    ("command line", ["psl_repro.cli", "psl_repro.__main__", "psl_repro.envs_cli"]),
]
RANK = {name: i for i, (name, _) in enumerate(LAYERS)}

#: Inside the engine, each package may import only these engine packages (besides base).
ENGINE_PACKAGES = {
    "psl_repro.psl": set(),
    "psl_repro.world": set(),
    "psl_repro.demos": {"psl_repro.world", "psl_repro.eventlog"},  # demos/record.py writes the demos tables
    "psl_repro.trials": {"psl_repro.psl", "psl_repro.world", "psl_repro.learner"},
    "psl_repro.eventlog": set(),
    "psl_repro.learner": set(),
    # the Gymnasium env, evaluate and the Minari datasets compose the world and the trial rules
    # (trials/episode.py, the runner), with the demonstrations and the log they judge and write
    "psl_repro.envs": {"psl_repro.world", "psl_repro.trials", "psl_repro.demos", "psl_repro.eventlog",
                       "psl_repro.learner", "psl_repro.config"},
}


def _modules() -> dict[str, Path]:
    out = {}
    for top in ("psl_repro", "analysis", "paper_figures"):
        for f in sorted((ROOT / top).rglob("*.py")):
            parts = list(f.relative_to(ROOT).with_suffix("").parts)
            if parts[-1] == "__init__" and len(parts) > 1 and parts != ["psl_repro", "__init__"]:
                parts = parts[:-1]
            out[".".join(parts)] = f
    return out


MODULES = _modules()


def _prefix(name: str, prefixes) -> str | None:
    best = None
    for p in prefixes:
        if (name == p or name.startswith(p + ".")) and (best is None or len(p) > len(best)):
            best = p
    return best


def layer_of(module: str) -> str:
    hits = [(len(p), layer) for layer, ps in LAYERS for p in ps if _prefix(module, [p])]
    assert hits, f"{module}: in no layer of docs/architecture.md"
    return max(hits)[1]


def _resolve(name: str) -> str | None:
    """The known module an imported name refers to (``psl_repro.world.floorplan.load_map`` -> the module)."""
    while name:
        if name in MODULES:
            return name
        if name == "psl_repro":
            return "psl_repro.__init__"
        name = name.rpartition(".")[0]
    return None


def imports_of(module: str) -> set[str]:
    out = set()
    for node in ast.walk(ast.parse(MODULES[module].read_text(encoding="utf-8"))):
        names = []
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names = [f"{node.module}.{a.name}" for a in node.names] + [node.module]
        elif isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        for n in names:
            if n.split(".")[0] in ("psl_repro", "analysis", "paper_figures"):
                m = _resolve(n)
                if m is not None and m != module:
                    out.add(m)
    return {m for m in out if not (m == "psl_repro.__init__" and module.startswith("psl_repro"))} | (
        {"psl_repro.__init__"} & out)


def test_every_module_is_in_a_layer():
    for m in MODULES:
        layer_of(m)


@pytest.mark.parametrize("layer", [name for name, _ in LAYERS])
def test_modules_import_only_their_own_layer_or_lower(layer):
    bad = []
    for m in MODULES:
        if layer_of(m) != layer:
            continue
        for dep in imports_of(m):
            if RANK[layer_of(dep)] > RANK[layer]:
                bad.append(f"{m} ({layer}) imports {dep} ({layer_of(dep)})")
    assert not bad, bad


@pytest.mark.parametrize("package", sorted(ENGINE_PACKAGES))
def test_engine_packages_import_only_the_packages_below_them(package):
    bad = []
    for m in MODULES:
        if _prefix(m, [package]) is None:
            continue
        for dep in imports_of(m):
            if layer_of(dep) != "engine" or _prefix(dep, [package]):
                continue
            if _prefix(dep, ENGINE_PACKAGES[package]) is None:
                bad.append(f"{m} imports {dep}")
    assert not bad, bad


def test_no_import_cycles():
    graph = {m: imports_of(m) - {"psl_repro.__init__"} for m in MODULES}
    # a package's __init__ re-exporting its own submodules is not a cycle between layers
    for m, deps in graph.items():
        graph[m] = {d for d in deps if not (d.startswith(m + ".") and MODULES[m].name == "__init__.py")}
    index, low, stack, on, cycles, counter = {}, {}, [], set(), [], [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in graph[v]:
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
                cycles.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    assert not cycles, cycles


def test_the_check_sees_a_violation(tmp_path):
    """The layering check itself can fail: an engine module importing analysis is caught."""
    assert RANK[layer_of("analysis.data")] > RANK[layer_of("psl_repro.trials.runner")]
    assert _resolve("psl_repro.world.floorplan.load_map") == "psl_repro.world.floorplan"
    assert "psl_repro.events" in imports_of("psl_repro.trials.runner")
