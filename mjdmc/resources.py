"""The files that ship with mjdmc: the robot model and the scenario files.

They live at the top of a checkout, where users know them (`models/quad.xml`,
`scenarios/thesis/*.toml`), and the package reaches them through the links
`mjdmc/models` and `mjdmc/scenarios`; a wheel carries them as package data at
the same place.  So `mjdmc run thesis/case2` works from any folder, from a
checkout or from an installed wheel (`importlib.resources`).
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from mjdmc.errors import ConfigError


def _package_dir(name: str) -> Path:
    return Path(str(resources.files("mjdmc") / name))


def quad_model() -> Path:
    """The robot file `models/quad.xml`."""
    return _package_dir("models") / "quad.xml"


def scenarios_dir() -> Path:
    """The folder of the shipped scenarios (`scenarios/`)."""
    return _package_dir("scenarios")


def thesis_scenario(name: str) -> Path:
    """The shipped thesis scenario `name` (`scenarios/thesis/<name>.toml`)."""
    return scenarios_dir() / "thesis" / f"{name}.toml"


def thesis_scenarios() -> list[Path]:
    """Every shipped thesis scenario file, sorted by name."""
    return sorted((scenarios_dir() / "thesis").glob("*.toml"))


def resolve_scenario(text: str | Path) -> Path:
    """A scenario argument as a file: an existing path, else a shipped scenario named like
    `thesis/case2` (with or without `.toml`)."""
    path = Path(text)
    try:
        if path.exists():
            return path
        name = str(text)
        shipped = scenarios_dir() / (name if name.endswith(".toml") else f"{name}.toml")
        if ".." not in path.parts and not path.is_absolute() and shipped.is_file():
            return shipped
    except (OSError, ValueError):  # e.g. a NUL byte in the path: not a file of ours either
        return path
    raise ConfigError(f"scenario: file not found: {text} (nor a shipped scenario of that name, "
                      f"such as thesis/case2: `mjdmc list`)")
