"""The README's generated tables equal what the code computes now (regenerate with
`python scripts/readme_tables.py --write`)."""

from __future__ import annotations

import re

from conftest import ROOT
from mehpp_cad.report.readme_tables import render


def test_readme_tables_are_current():
    text = (ROOT / "README.md").read_text()
    for name, body in render().items():
        m = re.search(rf"<!-- {re.escape(name)}:start -->\n(.*?)<!-- {re.escape(name)}:end -->", text, flags=re.S)
        assert m, f"README.md has no {name} block"
        assert m.group(1) == body, f"README.md's {name} table is stale: run python scripts/readme_tables.py --write"
