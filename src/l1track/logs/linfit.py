"""Linear least squares with parameter standard errors and a held-out segment.

Every identification from a log uses this: the segment is split in time into training rows and
held-out blocks (``segment.py``; contiguous blocks, so that correlated neighbours do not leak
across), the fit quality is reported on both parts, and on the held-out part also against
a reference model (zero drag, or a constant), so that a number says how much the fit explains.

Example:
    >>> import numpy as np
    >>> rng = np.random.default_rng(0)
    >>> x = rng.normal(size=200)
    >>> fit = fit_linear(x[:, None], 2.0 * x + 0.01 * rng.normal(size=200), names=("k",))
    >>> round(fit.values["k"], 2), fit.quality.r2_test > 0.99
    (2.0, True)
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["FitQuality", "LinearFit", "fit_linear", "r_squared", "split_index"]

FloatArray = NDArray[np.float64]


def r_squared(y: FloatArray, y_hat: FloatArray) -> float:
    """1 - SS_res / SS_tot about the mean of ``y`` (columns pooled); -inf if y is constant."""
    y, y_hat = np.asarray(y, dtype=float), np.asarray(y_hat, dtype=float)
    ss_tot = float(np.sum((y - y.mean(axis=0)) ** 2))
    ss_res = float(np.sum((y - y_hat) ** 2))
    return 1.0 - ss_res / ss_tot if ss_tot > 0.0 else -np.inf


def split_index(n: int, train_fraction: float) -> int:
    """Index of the first held-out sample (at least 5 samples on each side)."""
    return int(min(max(round(n * train_fraction), 5), n - 5))


@dataclass(frozen=True, kw_only=True)
class FitQuality:
    """Fit quality on the training and the held-out part of a segment.

    Attributes:
        r2_train, r2_test: coefficient of determination [-].
        rms_train, rms_test: residual RMS [output units].
        rms_reference_test: RMS on the held-out part of the reference model's residual
            (zero drag / constant) [output units].
        n_train, n_test: samples.
        held_out_s: the held-out time blocks [s, s].
    """

    r2_train: float
    r2_test: float
    rms_train: float
    rms_test: float
    rms_reference_test: float
    n_train: int
    n_test: int
    held_out_s: tuple[tuple[float, float], ...] = ()

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        d = dict(self.__dict__)
        d["held_out_s"] = [list(b) for b in self.held_out_s]
        return d

    def statement(self, unit: str) -> str:
        """One sentence on how well the fit predicts the held-out part."""
        return (
            f"held-out R^2 {self.r2_test:.3f} (training {self.r2_train:.3f}), residual RMS "
            f"{self.rms_test:.3g} {unit} against {self.rms_reference_test:.3g} {unit} for the "
            f"reference model, on {self.n_test} held-out samples in "
            + ", ".join(f"{a:.1f}-{b:.1f} s" for a, b in self.held_out_s)
        )


@dataclass(frozen=True, kw_only=True)
class LinearFit:
    """Result of :func:`fit_linear`: parameter values, standard errors, quality."""

    values: dict[str, float]
    std: dict[str, float]
    quality: FitQuality

    def significant(self, name: str, sigmas: float = 3.0) -> bool:
        """|value| > ``sigmas`` standard errors."""
        return abs(self.values[name]) > sigmas * self.std[name]


def fit_linear(
    a: FloatArray,
    y: FloatArray,
    *,
    names: tuple[str, ...],
    train: NDArray[np.bool_] | None = None,
    held_out_s: tuple[tuple[float, float], ...] = (),
    reference: FloatArray | None = None,
) -> LinearFit:
    """Fit ``y ~ a @ x`` on the training rows, evaluate on the held-out rows.

    Args:
        a: regressors, shape (N, p).
        y: outputs, shape (N,).
        names: p parameter names.
        train: training rows, shape (N,) (default: the first 70 % of the rows).
        held_out_s: the held-out time blocks [s, s] (for the report).
        reference: the reference model's prediction, shape (N,) (default zeros).

    Returns:
        The fit; standard errors from the residual variance of the training part (white
        residuals assumed, so they are optimistic for correlated residuals; the held-out
        quality is the honest number).
    """
    a = np.asarray(a, dtype=float)
    y = np.asarray(y, dtype=float)
    n, p = a.shape
    if train is None:
        train = np.arange(n) < split_index(n, 0.7)
    tr, te = np.asarray(train, dtype=bool), ~np.asarray(train, dtype=bool)
    x, *_ = np.linalg.lstsq(a[tr], y[tr], rcond=None)
    res = y - a @ x
    dof = max(int(tr.sum()) - p, 1)
    sigma2 = float(res[tr] @ res[tr]) / dof
    cov = sigma2 * np.linalg.pinv(a[tr].T @ a[tr])
    ref = np.zeros(n) if reference is None else np.asarray(reference, dtype=float)
    q = FitQuality(
        r2_train=r_squared(y[tr], a[tr] @ x),
        r2_test=r_squared(y[te], a[te] @ x),
        rms_train=float(np.sqrt(np.mean(res[tr] ** 2))),
        rms_test=float(np.sqrt(np.mean(res[te] ** 2))),
        rms_reference_test=float(np.sqrt(np.mean((y[te] - ref[te]) ** 2))),
        n_train=int(tr.sum()),
        n_test=int(te.sum()),
        held_out_s=held_out_s,
    )
    return LinearFit(
        values={nm: float(v) for nm, v in zip(names, x, strict=True)},
        std={nm: float(np.sqrt(max(cov[i, i], 0.0))) for i, nm in enumerate(names)},
        quality=q,
    )
