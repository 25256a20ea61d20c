"""The compiled branch walk of the quasi-static tier against the Python rule it replaces."""

from __future__ import annotations

import numpy as np

from mehpp_cad.flow.branch_kernel import walk_branches
from mehpp_cad.flow.quasistatic import follow_branch

from test_flow_volume import chain


def test_walk_branches_is_follow_branch_step_by_step():
    """A bistable and a monotone law, a random pressure path with reversals: the same heights to
    the last bit as follow_branch applied sample by sample (the snaps included)."""
    m = chain(2, 3, False)
    tables = [law.fine_table() for law in m.laws]
    zt, pt = np.array([t[0] for t in tables]), np.array([t[1] for t in tables])
    z_in = np.array([law.z_in for law in m.laws])
    z_out = np.array([law.z_out for law in m.laws])
    law_of = np.asarray(m.cell_law, np.int64)
    rng = np.random.default_rng(3)
    path = np.cumsum(rng.normal(0.0, 900.0, 600)) + 2e3
    z0 = np.array([law.z_out for law in (m.laws[k] for k in law_of)])
    got = walk_branches(zt, pt, z_in, z_out, law_of, z0, path)
    ref = np.empty_like(got)
    ref[:, 0] = z0
    for k in range(1, path.size):
        for c in range(law_of.size):
            ref[c, k] = follow_branch(m.laws[law_of[c]], ref[c, k - 1], path[k])
    np.testing.assert_array_equal(got, ref)
    # the path does snap: some step moves a bistable cell by a good part of its travel
    assert np.max(np.abs(np.diff(got[law_of == 1], axis=1))) > 0.2 * (z_out[1] - z_in[1])
