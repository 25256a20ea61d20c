"""A bounded least-recently-used cache with hit and miss counts.

The force engine (pair curves) and the sweep batch (curves per magnet
geometry) both keep one per process.
"""

from __future__ import annotations

from collections import OrderedDict
from typing import Any, Hashable

__all__ = ["BoundedCache"]


class BoundedCache:
    """At most `maxsize` entries; the least recently used one is dropped first."""

    def __init__(self, maxsize: int):
        self.maxsize = int(maxsize)
        self._data: OrderedDict[Hashable, Any] = OrderedDict()
        self.hits = 0
        self.misses = 0

    def get(self, key: Hashable) -> Any | None:
        """The value stored under key (counted as a hit), or None (a miss)."""
        value = self._data.get(key)
        if value is None:
            self.misses += 1
            return None
        self._data.move_to_end(key)
        self.hits += 1
        return value

    def put(self, key: Hashable, value: Any) -> Any:
        """Store value (not None) under key, evicting the oldest beyond maxsize; returns value."""
        self._data[key] = value
        while len(self._data) > self.maxsize:
            self._data.popitem(last=False)
        return value

    def clear(self) -> None:
        """Drop every entry and reset the counters."""
        self._data.clear()
        self.hits = self.misses = 0

    def info(self) -> dict[str, int]:
        """{'hits', 'misses', 'size', 'maxsize'}."""
        return {"hits": self.hits, "misses": self.misses, "size": len(self._data),
                "maxsize": self.maxsize}

    def __contains__(self, key: Hashable) -> bool:
        return key in self._data

    def __len__(self) -> int:
        return len(self._data)
