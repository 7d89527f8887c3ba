"""A small multilayer perceptron evaluated with numpy (tanh hidden layers, linear output).

The same arithmetic as the torch module it was trained as (float64), so the runtime
agrees with training to rounding.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from mgtui.errors import FileFormatError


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

    def to_table(self) -> dict:
        return {"layers": [{"weight": W.tolist(), "bias": b.tolist()} for W, b in zip(self.weights, self.biases,
                                                                                       strict=True)],
                "x_mean": self.x_mean.tolist(), "x_std": self.x_std.tolist(),
                "y_mean": self.y_mean.tolist(), "y_std": self.y_std.tolist()}

    @classmethod
    def from_table(cls, f, key: str, in_width: int, out_width: int) -> "MLP":
        """The network at `key`, which must take `in_width` inputs and give `out_width` outputs."""
        n_layers = len(f.get(f"{key}.layers", list))
        if n_layers == 0:
            raise FileFormatError(f.path, f"{key}.layers", "no layers")
        x_mean = np.array(f.floats(f"{key}.x_mean", in_width))
        x_std = np.array(f.floats(f"{key}.x_std", in_width))
        width = in_width
        weights, biases = [], []
        for n in range(n_layers):
            out = len(f.get(f"{key}.layers[{n}].bias", list))
            if n == n_layers - 1 and out != out_width:
                raise FileFormatError(f.path, f"{key}.layers[{n}].bias",
                                      f"the last layer must give {out_width} outputs, found {out}")
            biases.append(np.array(f.floats(f"{key}.layers[{n}].bias", out)))
            weights.append(f.matrix(f"{key}.layers[{n}].weight", out, width))
            width = out
        y_mean = np.array(f.floats(f"{key}.y_mean", out_width))
        y_std = np.array(f.floats(f"{key}.y_std", out_width))
        for name, std in (("x_std", x_std), ("y_std", y_std)):
            if (std <= 0).any():
                raise FileFormatError(f.path, f"{key}.{name}", f"scales must be positive, found {std.tolist()}")
        return cls(tuple(weights), tuple(biases), x_mean, x_std, y_mean, y_std)
