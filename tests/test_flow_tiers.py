"""bench flow_tiers' statistics against hand-worked numbers, and its error bars' round trip."""

from __future__ import annotations

import pytest

from mehpp_cad.bench.flow_tiers import tier_statistics
from mehpp_cad.flow import tier_errors


def test_tier_statistics_by_hand():
    # reference net volumes 100, -50, 10 with strokes 1000, 500, 400; the tier gives 120, 50, 0
    st = tier_statistics([100.0, -50.0, 10.0], [1000.0, 500.0, 400.0], [120.0, 50.0, 0.0])
    # |V - V_ref| / S = 0.02, 0.2, 0.025
    assert st["median"] == pytest.approx(0.025) and st["max"] == pytest.approx(0.2)
    # direction judged where |V_ref| >= 5 % of S: the first two; the tier gets the first right
    assert (st["direction_right"], st["direction_judged"]) == (1, 2) and st["designs"] == 3
    # Spearman: ranks (3, 2, 1) against (3, 1, 2), rho = 1 - 6 * 2 / (3 * 8) = 0.5
    assert st["rank_correlation"] == pytest.approx(0.5)


def test_error_bars_round_trip_and_describe(tmp_path, monkeypatch):
    monkeypatch.setattr(tier_errors, "ERRORS_FILE", tmp_path / "tier_errors.json")
    tier_errors._table.cache_clear()
    try:
        assert tier_errors.tier_error("lumped") is None
        assert "not measured" in tier_errors.describe_tier_error("lumped")
        st = tier_statistics([100.0, -50.0, 10.0], [1000.0, 500.0, 400.0], [120.0, 50.0, 0.0])
        tier_errors.write_tier_errors({"lumped": st}, [], "test point", quick=True)
        bar = tier_errors.tier_error("lumped")
        assert bar.median == pytest.approx(0.025) and bar.rank_correlation == pytest.approx(0.5)
        line = tier_errors.describe_tier_error("lumped")
        assert "3 designs" in line and "2 % of the stroke" in line and "1/2" in line and "0.50" in line
        assert "reference" in tier_errors.describe_tier_error("cells")
        # the section laws' error bar: absent until written, then read back under the model's name
        assert tier_errors.section_law_error("frame") is None
        assert "not measured" in tier_errors.describe_section_law_error("frame")
        one = tier_statistics([100.0], [1000.0], [120.0])
        tier_errors.write_tier_errors({"lumped": st}, [], "test point", quick=True,
                                      section_laws={"frame": {**st, "domains": {"short_wall": one}}})
        laws = tier_errors.section_law_error("frame")
        assert laws is not None and laws.max == pytest.approx(0.2)
        text = tier_errors.describe_section_law_error("frame")
        assert "3 designs" in text and "max 20 %" in text and "--section fe" in text
        # a domain the bench measured gets its own spread; one it did not, the whole set's
        assert tier_errors.section_law_error("frame", "short_wall").max == pytest.approx(0.02)
        assert "1 design whose wall beside the magnet is under" in tier_errors.describe_section_law_error(
            "frame", "short_wall")
        assert tier_errors.section_law_error("frame", "beam").max == pytest.approx(0.2)
        assert "reference" in tier_errors.describe_section_law_error("fe")
    finally:
        tier_errors._table.cache_clear()


def test_flow_section_model_takes_the_fe_where_the_frame_is_no_beam():
    """auto resolves by the frame's domain for one design's flow (the FE itself is not run here)."""
    from conftest import DESIGNS, load_raw, set_dotted
    from mehpp_cad.design import design_from_dict, load_design
    from mehpp_cad.flow.api import flow_section_model

    base, strong = load_design(DESIGNS / "baseline.toml"), load_design(DESIGNS / "too_strong.toml")
    assert flow_section_model(base) == "auto"            # a 4.1 t wall beside the magnet: the frame
    assert flow_section_model(strong) == "fe"            # 1.2 t: the FE
    assert flow_section_model(strong, "frame") == "frame"  # asked for: kept
    pinned = design_from_dict(set_dotted(load_raw("too_strong"), "section.model", "linear"))
    assert flow_section_model(pinned) == "linear"        # the design's own choice: kept
