"""The compiled dynamic stepper (`flow.kernel`): its Jacobian, its line friction, its volume budget."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from mehpp_cad.flow import kernel as K
from mehpp_cad.flow.drive import Drive
from mehpp_cad.flow.integrate import (_params, _stroke_scale, consistent_pressures, integrate_cycles,
                                      kernel_arrays, rest_state)

from test_flow_volume import chain


def _off_equilibrium(m, seed):
    """The kernel's arrays of model m and a stage state off equilibrium: volumes perturbed by
    10 % (some cells partly closed), pressures by 300 Pa, flows in both lines."""
    cell, laws, kmat = kernel_arrays(m)
    n = m.n_cells
    prm = _params(m, 1e-4, _stroke_scale(m), 0.05)
    y = rest_state(m)
    p = consistent_pressures(m, y)
    rng = np.random.default_rng(seed)
    u = np.concatenate([y[:n] * (1 + 0.1 * rng.standard_normal(n)), p + 300 * rng.standard_normal(n),
                        [3e-5, -2e-5]])
    return cell, laws, kmat, prm, u


def tabulated(m):
    """m with each law's conductance a table (a lumen still open at touchdown: G falls 20-fold
    over the travel, as the frame's deformed lumen does), so the kernel's table branch runs."""
    def law(w):
        z = np.linspace(w.z_in + 0.1 * (w.z_out - w.z_in), w.z_out, 23)
        g_mu = 1e-12 * np.exp(3.0 * (z - w.z_in) / (w.z_out - w.z_in)) * (1 + 0.1 * np.sin(40 * z / w.z_out))
        return replace(w, conductance_table=(z, g_mu))
    return replace(m, laws=tuple(law(w) for w in m.laws), _cache={})


@pytest.mark.parametrize("cells, coupled, table", [((1, 1), False, False), ((3, 4), True, False),
                                                   ((3, 4), True, True)])
def test_analytic_jacobian_against_central_differences(cells, coupled, table):
    m = chain(*cells, coupled)
    if table:
        m = tabulated(m)
    m = replace(m, inlet=replace(m.inlet, reynolds_per_flow=3e8), outlet=replace(m.outlet, reynolds_per_flow=3e8),
                _cache={})
    cell, laws, kmat, prm, u = _off_equilibrium(m, 1)
    n = m.n_cells
    base = 0.99 * u
    nu = 2 * n + 2
    res, jac, kv, kq, wk = np.empty(nu), np.empty((nu, nu)), np.empty(n), np.empty(2), np.empty((6, n))
    K.stage_system(cell, laws, kmat, prm, 0.3, 1e-3, u, base, res, jac, kv, kq, wk)
    j_an = jac.copy()
    j_fd = np.empty_like(j_an)
    for k in range(nu):
        du = 1e-6 * (abs(u[k]) if k < n else 1.0 if k < 2 * n else 1e-6)
        up, um = u.copy(), u.copy()
        up[k] += du
        um[k] -= du
        K.stage_system(cell, laws, kmat, prm, 0.3, 1e-3, up, base, res, jac, kv, kq, wk)
        r_p = res.copy()
        K.stage_system(cell, laws, kmat, prm, 0.3, 1e-3, um, base, res, jac, kv, kq, wk)
        j_fd[:, k] = (r_p - res) / (2 * du)
    scale = np.abs(j_fd).max(axis=1, keepdims=True)
    # measured: 1e-8 of each row's largest entry (central differences' truncation)
    assert np.max(np.abs(j_an - j_fd) / scale) < 1e-5


def test_kernel_conductance_is_the_laws():
    """The compiled G(z) (table and duct branches) is `SectionLaw.conductance` (+ the leak floor
    for the duct), inside the table, beyond its ends and past the contacts."""
    for m in (chain(3, 4, True), tabulated(chain(3, 4, True))):
        cell, laws, kmat = kernel_arrays(m)
        lx, lc, ln, lzin, lzout, lkc, lb, lgr, gx, gc, gn = laws
        mu, leak = m.fluid.viscosity, m.leak
        for k, law in enumerate(m.laws):
            for z in np.linspace(law.z_in - 2e-4, law.z_out + 2e-4, 57):
                got = K.conductance(gx, gc, gn, lb, lzin, lgr, k, mu, leak, z)[0]
                want = float(law.conductance(np.array(z), mu)) + (0.0 if law.tabulated_conductance else leak)
                assert got == pytest.approx(want, rel=1e-12)


def test_friction_factor_ratio_limits():
    """Laminar far below transition, Blasius' 0.316 Re^-1/4 over 64/Re far above it."""
    phi, _ = K.friction_factor_ratio(100.0)
    assert phi == pytest.approx(1.0, abs=1e-3)     # the smooth maximum's excess, measured 1.5e-4

    for re in (1e4, 5e4):
        phi, dphi = K.friction_factor_ratio(re)
        assert phi == pytest.approx(0.316 * re**-0.25 / (64.0 / re), rel=2e-3)   # measured 4e-4 at 1e4
        # d(phi Re)/dRe against a central difference (measured 3e-10)
        h = 1e-4 * re
        num = ((re + h) * K.friction_factor_ratio(re + h)[0] - (re - h) * K.friction_factor_ratio(re - h)[0]) / (2 * h)
        assert dphi == pytest.approx(num, rel=3e-9)


def test_volume_budget_over_1000_cycles():
    """Inlet minus outlet volume equals the lumen's change to rounding over 1,000 cycles, no drift."""
    m = replace(chain(1, 1, False), drive=Drive(3e3, 1e3, 1.0, 0.1), _cache={})
    run = integrate_cycles(m, max_cycles=1000, rtol=1e-2, fixed=True)
    n = m.n_cells
    dv = run.y_end[:n].sum() - run.y0[:n].sum()
    q_in, q_out = run.y_end[n + 2] - run.y0[n + 2], run.y_end[n + 3] - run.y0[n + 3]
    stroke = _stroke_scale(m)
    # measured 4e-14 of a stroke after 1,000 cycles (each line total has moved ~9 strokes)
    assert abs(q_in - q_out - dv) < 1e-12 * stroke
    assert np.all(np.isfinite(run.y_end))
    nets = np.array([c.net_out for c in run.cycles])
    # no divergence: the last 500 cycles stay on one periodic state (spread measured 6e-13 of a stroke)
    assert np.ptp(nets[500:]) < 1e-9 * stroke
    assert run.cycles[-1].fwd_out > 0.1 * stroke


def test_slow_drive_split_is_the_quasi_static_network_split():
    """In slow drive the dynamic tier's outlet share of each step's volume change is the resistive
    network's (`quasistatic.outlet_volumes`, a separate linear solve), for walls that do not snap.

    The dynamic tier blends the upwind face rule over `upwind_width` (Pa); slow-drive fluid pressures
    are ~1 Pa here, so the blend must be narrower than that for the two to agree (with the default
    10 Pa the faces take the mean of the two cells' conductances instead).
    """
    from mehpp_cad.flow.fluids import fluid
    from mehpp_cad.flow.network import Line, PumpModel
    from mehpp_cad.flow.quasistatic import outlet_volumes
    from mehpp_cad.flow.wall import SectionLaw

    z0, z_in, z_out, b, h = 4e-3, 1e-3, 5e-3, 16e-3, 3e-3
    z = np.linspace(z_in, z_out, 41)
    left = SectionLaw(z, 1.9e6 * (z0 - z), z0, z_in, z_out, b, h)
    right = SectionLaw(z, 1.2e6 * (z0 - z), z0, z_in, z_out, b, h)
    m = PumpModel(laws=(left, right), cell_law=np.array([0, 1]), dx=np.array([0.02, 0.03]), fluid=fluid("water"),
                  inlet=Line(4e6, 1e2), outlet=Line(6e6, 1e2), drive=Drive(3e3, 1e3, 0.125, 3.2), leak=1e-16,
                  section_names=("left", "right"), upwind_width=0.01)
    run = integrate_cycles(m, max_cycles=2, rtol=1e-6, fixed=True)
    t, y = run.t, run.y
    for frac in (0.1, 0.2, 0.3, 0.6, 0.7, 0.8):          # ramps up and down, away from the corners
        j = int(np.argmin(np.abs(t - frac / 0.125)))
        dv = y[:2, j + 1] - y[:2, j]
        share = outlet_volumes(m, m.heights(y[:2, j:j + 1]).T, dv[None, :])[0]
        # measured |deviation| <= 1.8e-3 (2e-6 to 1.8e-3 over these instants; 8.6e-4 at 0.5 Hz)
        assert (y[5, j + 1] - y[5, j]) / share == pytest.approx(1.0, abs=1e-2)


@pytest.mark.parametrize("m", [2, 6, 22])
def test_written_out_lu_against_numpy(m):
    # the stepper's pivoting LU (factors kept for the simplified Newton) against LAPACK
    rng = np.random.default_rng(m)
    a = rng.standard_normal((m, m))
    a[0, 0] = 0.0                                  # forces a row swap
    b = rng.standard_normal(m)
    lu, piv, x = np.empty((m, m)), np.empty(m, np.int64), b.copy()
    assert K.lu_factor(a, lu, piv)
    K.lu_solve(lu, piv, x)
    # measured 3e-15 relative; rounding of a well-conditioned random matrix
    np.testing.assert_allclose(x, np.linalg.solve(a, b), rtol=1e-10, atol=1e-12)
    assert not K.lu_factor(np.zeros((m, m)), lu, piv)


@pytest.mark.parametrize("cells, damping", [((9, 12), 0.0), ((12, 18), 3e3)])
def test_banded_stage_solve_against_numpy(cells, damping):
    """Fine chains (2n + 2 >= BAND_MIN_UNKNOWNS) factor the stage matrix in the interleaved band
    ordering: a real stage matrix, damped wall included (its wall rows copy the continuity
    rows), solved against LAPACK on the dense matrix, and every entry outside the band zero."""
    m = replace(chain(*cells, True), wall_damping=damping, _cache={})
    cell, laws, kmat, prm, u = _off_equilibrium(m, 7)
    n = m.n_cells
    nu = 2 * n + 2
    assert nu >= K.BAND_MIN_UNKNOWNS
    rng = np.random.default_rng(8)
    # zeros: for fine chains stage_system writes only the entries the matrix can hold
    res, jac, kv, kq, wk = np.empty(nu), np.zeros((nu, nu)), np.empty(n), np.empty(2), np.empty((6, n))
    K.stage_system(cell, laws, kmat, prm, 0.3, 1e-3, u, 0.99 * u, res, jac, kv, kq, wk)
    piv = np.empty(2 * nu + 2, np.int64)
    K.band_layout(n, piv)
    order = piv[nu:2 * nu]
    assert sorted(order) == list(range(nu))
    kl, ku = piv[2 * nu], piv[2 * nu + 1]
    ordered = jac[np.ix_(order, order)]
    r, c = np.nonzero(ordered)
    assert np.all(c - r <= ku) and np.all(r - c <= kl)
    b = rng.standard_normal(nu)
    x, lu = b.copy(), np.full((nu + 1, nu), np.nan)     # NaN outside the band: it must not be read
    assert K.lu_factor(jac, lu, piv)
    K.lu_solve(lu, piv, x)
    # norm-wise (the matrix mixes m^3 and Pa: condition ~1e27 unscaled): measured 5e-11 banded,
    # 4e-12 for the dense factorisation of the same matrix
    ref = np.linalg.solve(jac, b)
    assert np.linalg.norm(x - ref) < 5e-10 * np.linalg.norm(ref)


def test_table_search_from_a_guess_is_the_bisection():
    """`wall_law` from any guess (right, wrong, out of range, none) finds the interval the plain
    bisection finds, so the stage residual with the knot row is the one without, bit for bit."""
    m = chain(9, 12, True)
    cell, laws, kmat, prm, u = _off_equilibrium(m, 3)
    lx, lc, ln, lzin, lzout, lkc, lb, lgr, *_ = laws
    rng = np.random.default_rng(4)
    for k in range(len(ln)):
        knots = lx[k, :ln[k]]
        zs = np.concatenate([knots, rng.uniform(lzin[k] - 1e-4, lzout[k] + 1e-4, 200)])
        for z in zs:
            ref = K.wall_law(lx, lc, ln, lzin, lzout, lkc, k, z)
            for guess in (-1, 0, 1, ln[k] - 2, ln[k] - 1, ln[k] + 5, ref[2], ref[2] + 1, ref[2] - 1):
                assert K.wall_law(lx, lc, ln, lzin, lzout, lkc, k, z, guess) == ref
    n = m.n_cells
    nu = 2 * n + 2
    out = []
    for wk in (np.empty((6, n)), K._knot_rows(n)):
        res, jac, kv, kq = np.empty(nu), np.zeros((nu, nu)), np.empty(n), np.empty(2)
        for _ in range(2):          # the second call starts from the first's intervals
            K.stage_system(cell, laws, kmat, prm, 0.3, 1e-3, u, 0.99 * u, res, jac, kv, kq, wk)
        out.append((res.copy(), jac.copy()))
    assert np.array_equal(out[0][0], out[1][0]) and np.array_equal(out[0][1], out[1][1])
