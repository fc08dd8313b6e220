"""Write docs/cli.md's table of every scenario key from the declarations (`mjdmc.scenario.keys_markdown`).

    .venv/bin/python tools/scenario_keys.py [--check]

The table stands between the lines `<!-- scenario keys: begin -->` and `<!-- scenario keys: end -->`;
everything else in docs/cli.md is written by hand.  `--check` changes nothing and exits 1 if the
committed table is not the generated one (tests/test_settings.py checks the same).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

DOC = Path(__file__).resolve().parents[1] / "docs" / "cli.md"
BEGIN, END = "<!-- scenario keys: begin -->\n", "<!-- scenario keys: end -->\n"


def with_table(text: str, table: str) -> str:
    """`text` with the part between the markers replaced by `table`."""
    head, rest = text.split(BEGIN, 1)
    _, tail = rest.split(END, 1)
    return head + BEGIN + table + END + tail


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="exit 1 if docs/cli.md's table is not the generated one")
    args = parser.parse_args(argv)
    from mjdmc.scenario import keys_markdown

    text = DOC.read_text()
    new = with_table(text, keys_markdown())
    if args.check:
        return 0 if new == text else 1
    DOC.write_text(new)
    return 0


if __name__ == "__main__":
    sys.exit(main())
