"""Refresh the README's generated tables of the shipped designs (a test keeps them equal).

    python scripts/readme_tables.py --write
"""

from __future__ import annotations

import sys
from pathlib import Path

from mehpp_cad.report.readme_tables import render, replace_blocks

if __name__ == "__main__":
    blocks = render()
    if "--write" in sys.argv:
        path = Path(__file__).resolve().parents[1] / "README.md"
        path.write_text(replace_blocks(path.read_text(), blocks))
    else:
        for name, body in blocks.items():
            print(f"<!-- {name} -->\n{body}")
