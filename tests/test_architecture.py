"""The package's structure: no import cycles, the layering (docs/architecture.md), no module reading
another's private names, a declared public API, shipped data found through `mjdmc.resources`, and
comments and docstrings that state contracts, not history."""

import ast
import re
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "mjdmc"


def _modules() -> dict[str, Path]:
    mods = {}
    for f in PACKAGE.rglob("*.py"):
        rel = f.relative_to(PACKAGE.parent).with_suffix("")
        mods[".".join(rel.parts[:-1] if rel.name == "__init__" else rel.parts)] = f
    return mods


def _imports(name: str, path: Path, known: set[str]) -> set[str]:
    """Every module of the package that `name` imports (anywhere in the file, functions included)."""
    out = set()
    base = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            module = node.module or ""
            if node.level:
                module = ".".join(base[: len(base) - node.level + 1] + ([module] if module else []))
            out.add(module)
            out |= {f"{module}.{a.name}" for a in node.names}
    return {m for m in out if m in known and m != name}


def test_no_import_cycles():
    mods = _modules()
    graph = {n: _imports(n, f, set(mods)) for n, f in mods.items()}
    state: dict[str, int] = {}  # 1 visiting, 2 done

    def visit(n: str, path: list[str]) -> None:
        state[n] = 1
        for d in sorted(graph[n]):
            if state.get(d) == 1:
                pytest.fail("import cycle: " + " -> ".join(path[path.index(d):] + [d]))
            if d not in state:
                visit(d, path + [d])
        state[n] = 2

    for n in sorted(graph):
        if n not in state:
            visit(n, [n])


def test_the_cycle_check_finds_a_cycle(tmp_path, monkeypatch):
    """The walker is not vacuous: two modules importing each other are reported."""
    pkg = tmp_path / "mjdmc"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "a.py").write_text("from mjdmc import b\n")
    (pkg / "b.py").write_text("def f():\n    from mjdmc.a import x\n")
    monkeypatch.setattr(__import__(__name__), "PACKAGE", pkg)
    with pytest.raises(pytest.fail.Exception, match="import cycle"):
        test_no_import_cycles()


#: the package's layers, lowest first (docs/architecture.md, "Layers").  A module may import modules of its
#: own unit and of lower layers only.  A unit is a top-level module (`scenario`), a subpackage (`plant`, `sim`,
#: `apps`, `envs`), or inside `control` a subpackage or module (`control.dmc`, `control.protocol`); `mjdmc` is
#: the package's `__init__`: its version and the public API's names, resolved on first use.  A name a
#: package's `__init__` resolves on first use (its `_LAZY` table) counts as an import of the module that
#: defines it; names a registry resolves on first use ("module:attribute", `Registry(built_in=...)`) are
#: not imports.
LAYERS = (
    ("errors",),
    ("settings",),  # how a configuration field is declared (imports errors only)
    ("mjdmc", "bounds", "extras", "faults", "interrupt", "lazy", "registry", "resources", "toml_files"),
    ("plant",),
    ("control", "control.estimation", "control.feedback", "control.messages", "control.optimization",
     "control.protocol"),
    ("control.avoidance",),
    ("control.dmc",),
    ("control.multiagent",),
    ("control.fallback",),
    ("sim",),
    ("scenario",),
    ("realism",),
    ("flight",),
    ("run",),
    ("apps",),
    ("envs",),  # the environments draw with the applications' screens (`apps.video`, `apps.viewer`)
)


def _unit(module: str) -> str:
    parts = module.split(".")[1:]
    if not parts:
        return "mjdmc"
    return ".".join(parts[:2]) if parts[0] == "control" and len(parts) > 1 else parts[0]


def _lazy_names(path: Path) -> dict[str, str]:
    """The names a package's `__init__` resolves on first use: its literal `_LAZY = {name: module}`."""
    for node in ast.parse(path.read_text()).body:
        if isinstance(node, ast.Assign) and any(isinstance(t, ast.Name) and t.id == "_LAZY" for t in node.targets):
            return ast.literal_eval(node.value)
    return {}


def test_the_layers():
    mods = _modules()
    rank = {unit: r for r, layer in enumerate(LAYERS) for unit in layer}
    lazy = {name: _lazy_names(path) for name, path in mods.items() if path.name == "__init__.py"}
    found = []
    for name, path in sorted(mods.items()):
        me = _unit(name)
        if me not in rank:
            found.append(f"{name} is in no layer")
            continue
        deps = _imports(name, path, set(mods))
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.module in lazy:
                deps |= {lazy[node.module][a.name] for a in node.names if a.name in lazy[node.module]}
        found += [f"{name} imports {dep}" for dep in sorted(deps)
                  if _unit(dep) != me and rank.get(_unit(dep), -1) >= rank[me]]
    if found:
        pytest.fail("layering: " + "; ".join(found))


def test_the_layer_check_finds_back_edges(tmp_path, monkeypatch):
    """The check is not vacuous: the plant importing control, the DMC importing the team, a simulation
    module importing the public API's `simulate` (defined by `run`) and a module in no layer are reported."""
    pkg = tmp_path / "mjdmc"
    for folder in ("plant", "sim", "control/feedback", "control/dmc", "control/multiagent"):
        (pkg / folder).mkdir(parents=True)
        (pkg / folder / "__init__.py").write_text("")
    (pkg / "__init__.py").write_text('_LAZY = {"simulate": "mjdmc.run"}\n')
    (pkg / "run.py").write_text("")
    (pkg / "control" / "__init__.py").write_text("")
    (pkg / "control" / "feedback" / "model.py").write_text("")
    (pkg / "control" / "multiagent" / "team.py").write_text("")
    (pkg / "plant" / "quad.py").write_text("from mjdmc.control.feedback.model import AXES\n")
    (pkg / "control" / "dmc" / "step.py").write_text("def f():\n    from mjdmc.control.multiagent import team\n")
    (pkg / "sim" / "loop.py").write_text("from mjdmc import simulate\n")
    (pkg / "misc.py").write_text("")
    monkeypatch.setattr(__import__(__name__), "PACKAGE", pkg)
    with pytest.raises(pytest.fail.Exception) as failure:
        test_the_layers()
    assert str(failure.value).removeprefix("layering: ").split("; ") == [
        "mjdmc.control.dmc.step imports mjdmc.control.multiagent",
        "mjdmc.control.dmc.step imports mjdmc.control.multiagent.team", "mjdmc.misc is in no layer",
        "mjdmc.plant.quad imports mjdmc.control.feedback.model", "mjdmc.sim.loop imports mjdmc.run"]


def test_no_module_reads_another_modules_private_names():
    found = []
    for name, path in _modules().items():
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.module != "__future__":
                found += [f"{name}: from {node.module} import {a.name}" for a in node.names
                          if a.name.startswith("_") and not a.name.startswith("__")]
            elif (isinstance(node, ast.Attribute) and node.attr.startswith("_") and not node.attr.startswith("__")
                  and not (isinstance(node.value, ast.Name) and node.value.id in ("self", "cls"))):
                found.append(f"{name}:{node.lineno}: .{node.attr}")
    assert found == []


def test_public_api_is_declared_and_importable():
    import mjdmc

    for name in mjdmc.__all__:
        assert getattr(mjdmc, name) is not None, name
    assert {"load_scenario", "simulate", "Scenario", "register_avoidance_rule", "register_controller",
            "TeamController", "MjdmcError"} <= set(mjdmc.__all__)


def test_shipped_data_is_found_by_name():
    from mjdmc.resources import quad_model, resolve_scenario, thesis_scenarios

    assert quad_model().is_file()
    assert len(thesis_scenarios()) == 16
    assert resolve_scenario("thesis/case2") == resolve_scenario("thesis/case2.toml")
    assert resolve_scenario("thesis/case2").name == "case2.toml"


#: what tells the code's history instead of its contract: issue numbers, and phrases that compare the code
#: with an earlier version of it (the history belongs in git, the rationale in docs/)
HISTORY = re.compile(r"\bissues? ?#?\d+|(?<![\w&])#\d+\b|\bas before\b|\bno longer\b|\bused to be\b|\bpreviously\b"
                     r"|\bformerly\b|\bthe default since\b|\bany ?more\b|\buntil now\b", re.IGNORECASE)


def _history(package: Path) -> list[str]:
    return [f"{path.relative_to(package.parent)}:{number}: {line.strip()}"
            for path in sorted(package.rglob("*.py"))
            for number, line in enumerate(path.read_text().splitlines(), 1) if HISTORY.search(line)]


def test_comments_and_docstrings_state_contracts_not_history():
    assert _history(PACKAGE) == []


def test_the_history_check_finds_issue_numbers_and_history_phrases(tmp_path):
    pkg = tmp_path / "mjdmc"
    pkg.mkdir()
    (pkg / "a.py").write_text('"""Solves it (issue 12)."""\nx = 1  # flies exactly as before\ny = 2  # see #7\n'
                              'z = 3  # the rate, measured so far\ncolor = "&#39;"\n')
    assert [line.split(": ", 1)[0] for line in _history(pkg)] == ["mjdmc/a.py:1", "mjdmc/a.py:2", "mjdmc/a.py:3"]

