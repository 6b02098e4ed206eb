"""Plant-derivative helpers shared by the per-hub aerodynamics tests (no tests here)."""

from __future__ import annotations

import numpy as np

from l1track.dynamics import plant as pl
from l1track.dynamics.disturbances import Disturbances
from l1track.engine.pack import vehicle_vector
from l1track.vehicle.params import Vehicle


def env_row(**kw: object) -> np.ndarray:
    return Disturbances.constant(**kw).table()[1][0].copy()


def derivative(vehicle: Vehicle, x: np.ndarray, env: np.ndarray | None = None) -> np.ndarray:
    dx = np.empty(pl.X_SIZE)
    e = env_row() if env is None else env
    pl.plant_derivative(x, x[pl.X_ROTOR :].copy(), vehicle_vector(vehicle), e, dx)
    return dx


def random_state(rng: np.random.Generator, w_h: float) -> np.ndarray:
    x = np.zeros(pl.X_SIZE)
    x[pl.X_POS + 2] = 10.0
    x[pl.X_VEL : pl.X_VEL + 3] = rng.normal(scale=3.0, size=3)
    q = rng.normal(size=4)
    x[pl.X_QUAT : pl.X_QUAT + 4] = q / np.linalg.norm(q)
    x[pl.X_OMEGA : pl.X_OMEGA + 3] = rng.normal(scale=2.0, size=3)
    x[pl.X_ROTOR : pl.X_ROTOR + 4] = w_h * rng.uniform(0.5, 1.5, size=4)
    return x
