"""A quadratic response surface over the standardized tolerance variables, with its own error.

Inputs: points u in the unit cube (the tolerance model's axes), standardized as
x = 2u - 1 on the axes that vary (a zero half width is no variable); features 1,
x_i and x_i x_j (i <= j): F = 1 + d + d (d + 1) / 2 for d varying axes. Outputs:
any number of columns (here a sample's switching pressures, Pa), fitted by least
squares (numpy's lstsq). Its error is the leave-one-out residual of every training
point, exact for a linear least-squares fit without refitting (the PRESS residual
e_i / (1 - h_ii), h the hat matrix's diagonal), so any linear combination of the
outputs (a margin between two pressures) has its own leave-one-out residuals, the
same combination of the columns'. The surface represents only the box the training
points span per axis (`inside`); outside it a caller must not trust it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import BadInput

__all__ = ["QuadraticSurface", "fit_quadratic", "quadratic_features", "feature_count"]

def _one_blas_thread():
    """BLAS on one thread for these small dense products and the QR: on a loaded machine a
    threaded OpenBLAS spins (measured: a 219 x 105 QR 0.9 s of CPU instead of 1 ms at a load of
    5 on 2 cores; the FE symmetry check does the same)."""
    from threadpoolctl import threadpool_limits

    return threadpool_limits(limits=1, user_api="blas")


#: the fit needs this many training points per feature at least (an interpolating fit has no
#: leave-one-out error worth the name)
MIN_POINTS_PER_FEATURE = 1.5


def feature_count(d: int) -> int:
    """The quadratic's features in d variables: constant, linear, squares and products."""
    return 1 + d + d * (d + 1) // 2


def quadratic_features(u: np.ndarray, axes: np.ndarray) -> np.ndarray:
    """(N, F) features of points u (N, D) in the unit cube on the given axes (x = 2u - 1)."""
    x = 2.0 * np.asarray(u, float)[:, axes] - 1.0
    n, d = x.shape
    iu, ju = np.triu_indices(d)
    return np.concatenate([np.ones((n, 1)), x, x[:, iu] * x[:, ju]], axis=1)


@dataclass(frozen=True)
class QuadraticSurface:
    """A fitted quadratic (see the module docstring).

    axes: the input axes it depends on; coef (F, M); box (2, d): the training points' per-axis
    range on those axes; loo (N, M): each training point's leave-one-out residual (exact minus
    predicted without that point); points: the training count.
    """

    axes: np.ndarray
    coef: np.ndarray
    box: np.ndarray
    loo: np.ndarray

    @property
    def points(self) -> int:
        return int(self.loo.shape[0])

    def predict(self, u: np.ndarray) -> np.ndarray:
        """(N, M) predicted outputs at u (N, D)."""
        with _one_blas_thread():
            return quadratic_features(u, self.axes) @ self.coef

    def inside(self, u: np.ndarray) -> np.ndarray:
        """(N,) True where u lies in the training box on every axis the surface depends on."""
        x = np.asarray(u, float)[:, self.axes]
        return np.all((x >= self.box[0]) & (x <= self.box[1]), axis=1)

    def loo_rms(self, weights: np.ndarray | None = None) -> np.ndarray | float:
        """Root mean square leave-one-out residual per output (M,), or of the combination
        loo @ weights (a margin) when weights (M,) are given."""
        r = self.loo if weights is None else self.loo @ np.asarray(weights, float)
        return np.sqrt(np.mean(np.square(r), axis=0))

    def loo_max(self, weights: np.ndarray | None = None) -> np.ndarray | float:
        """The largest absolute leave-one-out residual, as `loo_rms`."""
        r = self.loo if weights is None else self.loo @ np.asarray(weights, float)
        return np.max(np.abs(r), axis=0)


def fit_quadratic(u: np.ndarray, y: np.ndarray, axes: np.ndarray) -> QuadraticSurface:
    """Least-squares quadratic of y (N, M) over u (N, D) on `axes`, with its leave-one-out residuals.

    Raises BadInput when there are too few points for the features (MIN_POINTS_PER_FEATURE
    per feature), when y is not finite, or when a training point has leverage 1 (its
    leave-one-out residual is undefined: the points do not determine the quadratic).
    """
    u = np.asarray(u, float)
    y = np.asarray(y, float)
    axes = np.asarray(axes, int)
    if y.ndim != 2 or y.shape[0] != u.shape[0]:
        raise BadInput("y", y.shape, f"must have shape ({u.shape[0]}, M)")
    if not np.all(np.isfinite(y)) or not np.all(np.isfinite(u)):
        raise BadInput("y", "non-finite", "the training outputs and points must be finite")
    a = quadratic_features(u, axes)
    n, f = a.shape
    if n < MIN_POINTS_PER_FEATURE * f:
        raise BadInput("training", n, f"needs at least {MIN_POINTS_PER_FEATURE} x {f} features points")
    # thin QR: the hat matrix's diagonal is the row norms of Q, the fit the triangular solve
    with _one_blas_thread():
        q, r = np.linalg.qr(a)
        if np.min(np.abs(np.diag(r))) <= 1e-10 * np.max(np.abs(np.diag(r))):
            raise BadInput("training", n, "the training points do not determine a quadratic (rank deficient)")
        coef = np.linalg.solve(r, q.T @ y)
        fitted = a @ coef
    h = np.sum(q * q, axis=1)
    if np.max(h) > 1 - 1e-9:
        raise BadInput("training", n, "a training point has leverage 1: no leave-one-out error")
    loo = (y - fitted) / (1.0 - h)[:, None]
    x = u[:, axes]
    return QuadraticSurface(axes=axes, coef=coef, box=np.stack([x.min(axis=0), x.max(axis=0)]), loo=loo)
