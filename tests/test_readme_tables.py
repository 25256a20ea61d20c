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


def test_every_suite_that_writes_the_readme_has_its_block():
    """`mehpp bench --readme README.md` refuses (exit 2) when a suite's markers are missing; the
    README's measured tables (wall clock) exist only as these blocks, so they must all be there."""
    from mehpp_cad.bench import SUITES, load_suite, replace_readme_block

    text = (ROOT / "README.md").read_text()
    writers = [n for n in SUITES if getattr(load_suite(n), "README_BLOCK", False)]
    assert {"forces", "screen", "build", "section"} <= set(writers)
    for name in writers:
        replace_readme_block(text, name, "")   # raises KeyError without the markers
