"""The package's structure: no import cycles, no module reading another's private names, a declared
public API, and shipped data found through `mjdmc.resources`."""

import ast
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
