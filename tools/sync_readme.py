#!/usr/bin/env python3
"""Copy the per-area sections of docs/README_*.md into README.md between their markers.

README.md holds, for each section, the lines ``<!-- BEGIN docs/README_x.md -->`` and
``<!-- END docs/README_x.md -->``; everything between them is replaced by that file, with its
relative links (``figures/...``) rewritten to ``docs/figures/...``. ``--check`` exits 1 when
README.md is out of date (run by `make test`).
"""

from __future__ import annotations

import re
import sys
from pathlib import Path
from typing import List, Match

ROOT = Path(__file__).resolve().parent.parent
MARK = re.compile(r"^<!-- BEGIN (docs/README_[a-z_]+\.md) -->\n.*?^<!-- END \1 -->\n", re.M | re.S)


def render(text: str) -> str:
    """Return README text with every marked section refreshed from its file."""

    def repl(match: Match[str]) -> str:
        name = match.group(1)
        body = (ROOT / name).read_text(encoding="utf-8").rstrip("\n") + "\n"
        body = re.sub(r"\]\((figures/)", r"](docs/\1", body)
        body = re.sub(r'src="figures/', 'src="docs/figures/', body)
        return f"<!-- BEGIN {name} -->\n{body}<!-- END {name} -->\n"

    return MARK.sub(repl, text)


def main(argv: List[str]) -> int:
    """Entry point: rewrite README.md, or with ``--check`` only compare."""
    readme = ROOT / "README.md"
    old = readme.read_text(encoding="utf-8")
    new = render(old)
    if "--check" in argv:
        if new != old:
            print("README.md is out of date with docs/README_*.md: run python3 tools/sync_readme.py")
            return 1
        print("README.md is in sync with docs/README_*.md")
        return 0
    readme.write_text(new, encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
