"""`mjdmc list`: the shipped scenarios (the thesis' first), avoidance rules, controllers and plants (with
their capabilities), one table per group, each name with its description, in natural order (box8 before
box16; the built-in plants first)."""

from __future__ import annotations

import re
import shutil
import textwrap
from pathlib import Path

from mjdmc.errors import ConfigError

#: what each kind of generated scenario is (`mjdmc.apps.generate`)
GENERATED_KINDS = {"circle": "antipodal swap on a circle", "sphere": "antipodal swap on a sphere",
                   "box": "random starts and goals in a box", "formation": "a change of formation",
                   "forest": "across an obstacle forest", "dense": "the density of Luis et al. (2020)"}
NONE_TEXT = "no avoidance"


def natural_key(text: str) -> list:
    """Sort key that orders the digits in `text` by their value: box8 < box16 < box32."""
    return [int(part) if part.isdigit() else part for part in re.split(r"(\d+)", text)]


def table(title: str, rows: list[tuple[str, ...]], header: tuple[str, ...], width: int) -> str:
    """A titled table: the columns aligned, the last (the description) wrapped to `width` characters."""
    widths = [max(len(r[k]) for r in [header, *rows]) for k in range(len(header) - 1)]
    indent = sum(w + 2 for w in widths) + 2
    wrap = max(30, width - indent)
    lines = [title]
    for row in [header, *rows]:
        cells = "".join(f"{c:<{w}}  " for c, w in zip(row, widths))
        text = textwrap.wrap(row[-1], wrap) or [""]
        lines.append(f"  {cells}{text[0]}".rstrip())
        lines += [" " * indent + more for more in text[1:]]
    return "\n".join(lines)


def _first_line(doc: str | None) -> str:
    return " ".join((doc or "").strip().split("\n\n")[0].split())


def scenario_header(path: Path) -> tuple[dict, int]:
    """The top-level keys of a shipped scenario file (those before its first table: name, description,
    duration, ...) and its number of `[[agents]]` tables, without parsing the rest (a 64-agent adjacency
    matrix is most of a file)."""
    from mjdmc.toml_files import parse_toml

    text = path.read_text(encoding="utf-8")
    first_table = re.search(r"^\s*\[", text, re.MULTILINE)
    header = parse_toml(text[:first_table.start()] if first_table else text, "scenario", str(path))
    return header, len(re.findall(r"^\s*\[\[\s*agents\s*\]\]", text, re.MULTILINE))


def scenario_rows(folder: Path, root: Path) -> list[tuple[str, str, str, str]]:
    """(name, agents, duration, description) of each scenario file in `folder`."""
    rows = []
    for path in sorted(folder.glob("*.toml"), key=lambda f: natural_key(f.stem)):
        try:
            tree, agents = scenario_header(path)
        except (ConfigError, OSError, UnicodeDecodeError) as err:
            rows.append((str(path.relative_to(root).with_suffix("")), "?", "?", f"unreadable: {err}"))
            continue
        text = str(tree.get("description", ""))
        kind = text.split()[3] if text.startswith("generated: mjdmc generate ") else None
        if kind in GENERATED_KINDS:
            text = f"{GENERATED_KINDS[kind]} ({text.split(' (')[0].removeprefix('generated: ')})"
        duration = tree.get("duration")
        rows.append((str(path.relative_to(root).with_suffix("")), str(agents),
                     f"{duration:g} s" if isinstance(duration, (int, float)) else "?", text))
    return rows


def listing(width: int | None = None) -> str:
    """The whole listing, wrapped to `width` (default: the terminal's, 100 off a terminal)."""
    from mjdmc.control.avoidance import avoidance_rule, avoidance_rule_names
    from mjdmc.control.protocol import controller_factory, controller_names
    from mjdmc.resources import scenarios_dir
    from mjdmc.sim.plant import plant_capabilities, plant_factory, plant_names

    width = width or shutil.get_terminal_size((100, 24)).columns
    root = scenarios_dir()
    parts = []
    folders = sorted((f for f in root.iterdir() if f.is_dir()), key=lambda f: (f.name != "thesis", natural_key(f.name)))
    for folder in folders:  # the thesis' first
        rows = scenario_rows(folder, root)
        if rows:
            parts.append(table(f"Scenarios in {folder.name}/ (mjdmc run {folder.name}/NAME):", rows,
                               ("NAME", "AGENTS", "DURATION", "DESCRIPTION"), width))
    rules = [("none", NONE_TEXT)] + [(name, _first_line(avoidance_rule(name).factory.__doc__))
                                     for name in sorted(avoidance_rule_names(), key=natural_key)]
    parts.append(table("Avoidance rules (--set avoidance.method=NAME):", rules, ("NAME", "DESCRIPTION"), width))
    controllers = [(name, _first_line(controller_factory(name).__doc__))
                   for name in sorted(controller_names(), key=natural_key)]
    parts.append(table("Controllers (--set controller=NAME):", controllers, ("NAME", "DESCRIPTION"), width))
    plants = [(name, f"{_first_line(plant_factory(name).__doc__)} [{plant_capabilities(name).summary()}]".lstrip())
              for name in plant_names()]
    parts.append(table("Plants (--set plant=NAME):", plants, ("NAME", "DESCRIPTION [CAPABILITIES]"), width))
    return "\n\n".join(parts)
