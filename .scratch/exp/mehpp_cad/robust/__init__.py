"""Robust design: what printing and magnet tolerances do to a design's verdict.

`tolerances` (the tolerance model and how a sample perturbs a design),
`yield_mc` (Monte Carlo yield and the controller window for a fraction of
built pumps), `sensitivity` (Sobol indices of the switching window).
"""
