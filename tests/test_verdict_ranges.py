"""The verdict's reached range, vectorised over designs, against its definition walked sample by sample."""

from __future__ import annotations

import numpy as np

from mehpp_cad.verdict import _reached_ranges


def _walked(z: np.ndarray, reached: np.ndarray, z0: float) -> tuple[int, int, bool]:
    """The definition: from the sample nearest z0, step down and up while the next sample is reached."""
    k0 = int(np.argmin(np.abs(z - z0)))
    lo = hi = k0
    while lo > 0 and reached[lo - 1]:
        lo -= 1
    while hi < len(z) - 1 and reached[hi + 1]:
        hi += 1
    return lo, hi, bool(reached[k0]) and hi - lo + 1 >= 4


def test_reached_ranges_equal_the_walk_on_random_masks():
    rng = np.random.default_rng(7)
    D, P = 4000, 41
    z = np.sort(rng.uniform(0.0, 1.0, (D, P)), axis=1)
    z0 = rng.uniform(-0.1, 1.1, D)   # rest heights inside, at and beyond the ends
    # masks from all reached to mostly unreached, with runs of every length
    reached = rng.uniform(size=(D, P)) > rng.choice([0.0, 0.02, 0.1, 0.3, 0.6], D)[:, None]
    lo, hi, ok = _reached_ranges(z, reached, z0)
    want = np.array([_walked(z[i], reached[i], z0[i]) for i in range(D)])
    assert np.array_equal(lo, want[:, 0]) and np.array_equal(hi, want[:, 1])
    assert np.array_equal(ok, want[:, 2].astype(bool))
    assert 0 < ok.sum() < D and (lo == 0).any() and (lo > 0).any() and (hi < P - 1).any()
