"""Print the design-key reference table (Markdown) from the schema.

Used to refresh the table in designs/README.md between the markers
<!-- keys:start --> and <!-- keys:end -->:  python scripts/design_keys_table.py --write
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

from mehpp_cad.design_schema import REQUIRED, SCHEMA


def _unit(name: str) -> str:
    for suffix, unit in (("_mm", "mm"), ("_kpa_per_mm", "kPa/mm"), ("_kpa", "kPa"),
                         ("_mpa", "MPa"), ("_t", "T")):
        if name.endswith(suffix):
            return unit
    return ""


def table() -> str:
    rows = ["| key | unit | default | meaning |", "|---|---|---|---|"]
    for tbl, specs in SCHEMA.items():
        for s in specs:
            key = f"{tbl}.{s.name}" if tbl else s.name
            default = ("**required**" if s.default is REQUIRED else
                       "—" if s.default is None else f"`{s.default!r}`".replace("'", '"'))
            doc = s.doc + (f" One of: {', '.join(s.choices)}." if s.choices else "")
            if s.maximum is not None:
                doc += f" At most {s.maximum:g}."
            rows.append(f"| `{key}` | {_unit(s.name)} | {default} | {doc} |")
    return "\n".join(rows) + "\n"


if __name__ == "__main__":
    if "--write" in sys.argv:
        path = Path(__file__).resolve().parents[1] / "designs" / "README.md"
        text = path.read_text()
        new = re.sub(r"(<!-- keys:start -->\n).*(<!-- keys:end -->)",
                     lambda m: m.group(1) + table() + m.group(2), text, flags=re.S)
        path.write_text(new)
    else:
        print(table())
