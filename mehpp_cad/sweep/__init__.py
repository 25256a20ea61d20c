"""Design-space sweeps: a spec (TOML) -> points -> screened rows in SQLite -> CSV and report.

- `spec`: load and validate a sweep spec, expand it into points (design dicts);
- `batch`: screen a chunk of designs at once, vectorised across designs;
- `store`: the SQLite results table (WAL, one transaction per chunk, resumable);
- `runner`: run the points on a local process pool or a Dask cluster;
- `flow_columns`: the optional [flow] table and its columns (`mehpp simulate` of the points that pump).
"""

from __future__ import annotations

__all__ = ["spec", "batch", "store", "runner", "flow_columns"]
