"""Reports: self-contained HTML and Markdown for a sweep folder or a single design.

- `sweep_report.write_sweep_report(dir)`: the sweep's best designs and plots;
- `design_report.write_design_report(dir, screen_result, manifest)`: one design's
  screen, part previews, 3-D view and build manifest;
- `html.Report`: the shared writer (images embedded as base64, no network).
"""

from __future__ import annotations

__all__ = ["html", "sweep_report", "design_report"]
