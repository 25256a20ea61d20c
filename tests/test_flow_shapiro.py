"""The fluid scheme against Shapiro, Jaffrin & Weinberg (1969): mean flow of a prescribed wave."""

from __future__ import annotations

import math

from mehpp_cad.flow.shapiro import scheme_mean_flow, sjw_mean_flow


def test_mean_flow_converges_to_sjw_at_second_order():
    ref = sjw_mean_flow(1e-4, 0.5, 0.02)
    errors = [abs(scheme_mean_flow(n) / ref - 1) for n in (16, 32, 64)]
    # measured 2.43e-2, 6.10e-3, 1.53e-3: order 1.99, 2.00
    assert errors[-1] < 5e-3
    orders = [math.log2(e0 / e1) for e0, e1 in zip(errors, errors[1:])]
    assert all(1.8 < p < 2.2 for p in orders)
