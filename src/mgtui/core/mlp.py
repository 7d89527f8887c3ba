"""A small multilayer perceptron evaluated with numpy (tanh hidden layers, linear output).

The same arithmetic as the torch module it was trained as (float64), so the runtime
agrees with training to rounding.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np


class MLP(NamedTuple):
    weights: tuple[np.ndarray, ...]
    """Per layer, (out, in) matrices."""
    biases: tuple[np.ndarray, ...]
    x_mean: np.ndarray
    x_std: np.ndarray
    y_mean: np.ndarray
    y_std: np.ndarray

    def __call__(self, x: np.ndarray) -> np.ndarray:
        h = (np.asarray(x, dtype=float) - self.x_mean) / self.x_std
        last = len(self.weights) - 1
        for n, (W, b) in enumerate(zip(self.weights, self.biases, strict=True)):
            h = h @ W.T + b
            if n < last:
                h = np.tanh(h)
        return h * self.y_std + self.y_mean
