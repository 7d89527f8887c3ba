"""Training small MLPs with torch on the CPU (the only module that imports torch).

Full-batch Adam in float64 on normalised inputs and targets, a held-out validation split,
early stopping on the validation loss with the best weights restored, fixed seeds.
"""

from __future__ import annotations

import time
from typing import NamedTuple

import numpy as np
import torch

from mgtui.core.mlp import MLP


class Trained(NamedTuple):
    net: MLP
    epochs: int
    train_rms: float
    val_rms: float
    """In the targets' units (mm or degrees)."""
    seconds: float


def train_mlp(x: np.ndarray, y: np.ndarray, hidden: tuple[int, ...] = (16, 16), seed: int = 0,
              val_fraction: float = 0.2, max_epochs: int = 4000, patience: int = 300, lr: float = 0.01) -> Trained:
    start = time.perf_counter()
    torch.manual_seed(seed)
    torch.set_num_threads(1)
    rng = np.random.default_rng(seed)
    n = len(x)
    order = rng.permutation(n)
    n_val = max(1, int(round(val_fraction * n))) if n >= 10 else 0
    val, train = order[:n_val], order[n_val:]
    x_mean, x_std = x[train].mean(0), x[train].std(0) + 1e-12
    y_mean, y_std = y[train].mean(0), y[train].std(0) + 1e-12
    X = torch.tensor((x - x_mean) / x_std, dtype=torch.float64)
    Y = torch.tensor((y - y_mean) / y_std, dtype=torch.float64)
    layers: list[torch.nn.Module] = []
    width = x.shape[1]
    for h in hidden:
        layers += [torch.nn.Linear(width, h, dtype=torch.float64), torch.nn.Tanh()]
        width = h
    layers.append(torch.nn.Linear(width, y.shape[1], dtype=torch.float64))
    model = torch.nn.Sequential(*layers)
    opt = torch.optim.Adam(model.parameters(), lr=lr)
    tr, va = torch.as_tensor(train), torch.as_tensor(val)
    best, best_state, since, epoch = float("inf"), None, 0, 0
    for epoch in range(1, max_epochs + 1):
        opt.zero_grad()
        loss = torch.mean((model(X[tr]) - Y[tr]) ** 2)
        loss.backward()
        opt.step()
        with torch.no_grad():
            v = float(torch.mean((model(X[va]) - Y[va]) ** 2)) if n_val else float(loss)
        if v < best * (1 - 1e-4):
            best, since = v, 0
            best_state = [p.detach().clone() for p in model.parameters()]
        else:
            since += 1
            if since > patience:
                break
    with torch.no_grad():
        for p, b in zip(model.parameters(), best_state, strict=True):
            p.copy_(b)
        linear = [m for m in model if isinstance(m, torch.nn.Linear)]
        net = MLP(tuple(m.weight.numpy().copy() for m in linear), tuple(m.bias.numpy().copy() for m in linear),
                  x_mean, x_std, y_mean, y_std)
        pred = net(x)
    err = np.linalg.norm(pred - y, axis=1)
    return Trained(net, epoch, float(np.sqrt(np.mean(err[train] ** 2))),
                   float(np.sqrt(np.mean(err[val] ** 2))) if n_val else float("nan"),
                   time.perf_counter() - start)


def torch_forward(net: MLP, x: np.ndarray) -> np.ndarray:
    """The same network evaluated by torch, to check the numpy runtime against it."""
    h = torch.tensor((x - net.x_mean) / net.x_std, dtype=torch.float64)
    for k, (W, b) in enumerate(zip(net.weights, net.biases, strict=True)):
        h = torch.nn.functional.linear(h, torch.tensor(W), torch.tensor(b))
        if k < len(net.weights) - 1:
            h = torch.tanh(h)
    return h.numpy() * net.y_std + net.y_mean
