"""Many-cycle pump and flow model: volume per cycle, mean flow, frequency and pump curves.

Modules, one job each: `fluids` (presets), `duct` (conductances, line R and
I), `drive` (the square wave), `wall` (a section's tabulated law, contacts,
lumen shape), `network` (the cell chain's state equations and the axial
coupling), `integrate` (BDF between switches to the periodic state),
`quasistatic` (the closed-form quasi-static limit), `setup` (a pump model from
a design and its section verdict), `metrics` (the per-cycle outputs), `api`
(`simulate` by tier),
`curves` (frequency sweep, pump curve), `shapiro` (the fluid scheme's check
against Shapiro, Jaffrin & Weinberg 1969).
"""
