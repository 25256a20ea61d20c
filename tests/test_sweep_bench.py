"""The sweep bench suite (quick) runs and reports throughput and memory rows."""

from __future__ import annotations

from mehpp_cad.bench import load_suite


def test_sweep_suite_quick_rows_and_notes():
    suite = load_suite("sweep")
    assert suite.NAME == "sweep"
    res = suite.run(quick=True)
    assert res.columns == suite.COLUMNS
    cases = [r["case"] for r in res.rows]
    assert cases[0].startswith("throughput.toml")
    assert cases[1].startswith("grid") and cases[2].startswith("grid")
    assert any(c.startswith("sobol") for c in cases) and any(c.startswith("screen()") for c in cases)
    linear = next(r for r in res.rows if r["case"] == "grid, section.model linear")   # issue 9's line
    assert linear["designs"] == res.rows[2]["designs"]
    for r in res.rows:
        assert set(r) == set(res.columns)
        assert r["designs_per_s"] > 0 and r["wall_s"] > 0
    assert res.rows[2]["designs"] > res.rows[1]["designs"]
    assert res.rows[1]["peak_rss_mb"] > 0
    assert res.notes and any("designs/s" in n for n in res.notes)
    assert res.readme is not None and "throughput.toml" in res.readme
