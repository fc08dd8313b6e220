"""Plug-ins: modules whose import registers avoidance rules, controllers or plants.

    mjdmc run thesis/case2 --plugin examples/custom_avoidance.py --set avoidance.method=midplane
    mjdmc campaign thesis/case2 --seeds 1-20 --plugin my_pkg.rules --set avoidance.method=mine --out out/c

A plug-in is named by a path to a `.py` file (any value that ends in `.py` or
holds a path separator) or by an importable module name (`my_pkg.rules`).
Importing it runs its registrations (`register_avoidance_rule`,
`register_controller`, `register_plant`); nothing else is asked of it.  A
file is imported as the module of its stem (another name if that one is
taken), and a file already imported under any name is not imported again;
each plug-in is imported once per process.

Installed packages may declare plug-ins as entry points of the group
`mjdmc.plugins` (ENTRY_POINT_GROUP; `[project.entry-points."mjdmc.plugins"]
rules = "my_pkg.rules"` in their pyproject.toml): the commands that fly or
list load every one of them at start-up, before the `--plugin` values
(`activate`).  Where a campaign or the reproduction flies in other processes
(local workers, Ray tasks), each worker activates the same plug-ins before
its first run: a module must be importable there and a file must exist at
the same absolute path (which it does on this machine).

Every failure is a one-line ConfigError naming `--plugin VALUE` or the entry
point, and what was expected: the file does not exist, the module cannot be
imported, or the plug-in raised (its exception's type and message).
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.util
import os
import re
import sys
from collections.abc import Iterable
from pathlib import Path
from types import ModuleType

from mjdmc.errors import ConfigError

ENTRY_POINT_GROUP = "mjdmc.plugins"
OPTION = "--plugin"
_MODULE_NAME = re.compile(r"[A-Za-z_]\w*(\.[A-Za-z_]\w*)*")

_loaded: dict[str, ModuleType] = {}  # plug-in (as `plugin_id` names it) -> its module, in this process
_entry_points_loaded: list[str] | None = None  # `name = value` of the entry points loaded, once loaded


def _one_line(text: object) -> str:
    return " ".join(str(text).split())


def is_file(value: str) -> bool:
    """Whether the plug-in `value` names a file (it ends in .py or holds a path separator), else a module."""
    return value.endswith(".py") or "/" in value or os.sep in value


def plugin_id(value: str) -> str:
    """How a plug-in is recorded and compared: a file's absolute, resolved path; a module's name as given."""
    if not isinstance(value, str) or not value.strip():
        raise ConfigError(f"{OPTION}: expected a .py file or an importable module name (e.g. my_pkg.rules), "
                          f"got {value!r}")
    return str(Path(value).expanduser().resolve()) if is_file(value) else value.strip()


def plugin_ids(values: Iterable[str]) -> tuple[str, ...]:
    """`plugin_id` of each value, each once, in order."""
    return tuple(dict.fromkeys(plugin_id(v) for v in values))


def _raised(where: str, err: BaseException) -> ConfigError:
    return ConfigError(f"{where}: the plug-in raised {type(err).__name__}: {_one_line(err)[:300]}")


def _file_module(path: Path, where: str) -> ModuleType:
    """The module of the .py file `path`, imported (or the one that already holds it)."""
    if not path.is_file():
        got = "a folder" if path.is_dir() else "no such file"
        raise ConfigError(f"{where}: expected an existing .py file or an importable module name, got {got} "
                          f"({path})")
    for module in list(sys.modules.values()):  # imported already, e.g. as `import custom_avoidance`
        file = getattr(module, "__file__", None)
        if file and file.endswith(path.name) and Path(file).resolve() == path:
            return module
    name = path.stem
    if not name.isidentifier() or name in sys.modules:
        digest = hashlib.sha256(str(path).encode()).hexdigest()[:8]
        name = f"mjdmc_plugin_{re.sub(r'[^0-9A-Za-z_]', '_', name)}_{digest}"
    spec = importlib.util.spec_from_file_location(name, path)
    if spec is None or spec.loader is None:
        raise ConfigError(f"{where}: expected a Python file (.py), got one Python cannot import")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    try:
        spec.loader.exec_module(module)
    except (Exception, SystemExit) as err:  # noqa: BLE001 - whatever the plug-in raises is reported in one line
        sys.modules.pop(name, None)
        raise _raised(where, err) from None
    return module


def _named_module(name: str, where: str) -> ModuleType:
    """The module `name`, imported."""
    if not _MODULE_NAME.fullmatch(name):
        raise ConfigError(f"{where}: expected a .py file or an importable module name (e.g. my_pkg.rules), got "
                          f"{name!r}")
    try:
        return importlib.import_module(name)
    except ModuleNotFoundError as err:
        if err.name is not None and (name == err.name or name.startswith(err.name + ".")):
            raise ConfigError(f"{where}: expected an importable module name or a .py file, got a module Python "
                              f"cannot find ({_one_line(err)})") from None
        raise _raised(where, err) from None
    except (Exception, SystemExit) as err:  # noqa: BLE001
        raise _raised(where, err) from None


def load_plugin(value: str) -> ModuleType:
    """Import the plug-in `value` (a .py file or a module name) once in this process; its module."""
    key = plugin_id(value)
    if key not in _loaded:
        where = f"{OPTION} {value}"
        _loaded[key] = _file_module(Path(key), where) if is_file(value) else _named_module(key, where)
    return _loaded[key]


def load_entry_points() -> list[str]:
    """Load every entry point of ENTRY_POINT_GROUP once in this process; `name = value` of each."""
    global _entry_points_loaded
    if _entry_points_loaded is not None:
        return _entry_points_loaded
    from importlib.metadata import entry_points

    loaded = []
    for point in sorted(entry_points(group=ENTRY_POINT_GROUP), key=lambda p: p.name):
        where = f"entry point {point.name} = {point.value} (group {ENTRY_POINT_GROUP})"
        try:
            point.load()
        except (Exception, SystemExit) as err:  # noqa: BLE001
            raise _raised(where, err) from None
        loaded.append(f"{point.name} = {point.value}")
    _entry_points_loaded = loaded
    return loaded


def activate(plugins: Iterable[str] = ()) -> tuple[str, ...]:
    """What the commands that fly or list do first, and every worker before its first run: the entry points
    of ENTRY_POINT_GROUP, then each plug-in of `plugins`; returns their `plugin_id`s."""
    ids = plugin_ids(plugins)
    load_entry_points()
    for value in plugins:
        load_plugin(value)
    return ids
