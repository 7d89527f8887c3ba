"""The hybrid's residual keeps what carries to held-out rows and leaves scatter out."""

import numpy as np

from mgtui.correction.residual import smooth

PITCH_MM = 15.0


def board(cols=26, rows=11):
    c, r = np.meshgrid(np.arange(cols), np.arange(rows))
    where = np.column_stack([c.ravel() * PITCH_MM, r.ravel() * PITCH_MM, np.zeros(c.size)])
    return where, r.ravel()


def test_a_smooth_error_of_the_arm_is_kept_and_the_scatter_over_it_left_out():
    where, rows = board()
    rng = np.random.default_rng(0)
    field = np.column_stack([0.08 * np.sin(where[:, 0] / 60.0), 0.05 * np.cos(where[:, 1] / 40.0),
                             0.06 * np.sin((where[:, 0] + where[:, 1]) / 90.0)])
    scatter = 0.03 * rng.standard_normal(field.shape)
    kept, chosen = smooth(where, rows, field + scatter, PITCH_MM)
    assert all(c.length_mm > 0 for c in chosen)
    assert np.sqrt(np.mean((kept - field) ** 2)) < 0.4 * np.sqrt(np.mean(scatter ** 2))


def test_scatter_alone_is_not_kept():
    where, rows = board()
    scatter = 0.03 * np.random.default_rng(1).standard_normal((len(rows), 3))
    kept, _ = smooth(where, rows, scatter, PITCH_MM)
    assert np.sqrt(np.mean(kept ** 2)) < 0.25 * np.sqrt(np.mean(scatter ** 2))


def test_scatter_shared_along_a_row_is_not_taken_for_the_arms():
    """A gathering runs along the rows and the scatter persists over short moves: each row's points
    share a wandering offset, which held-out rows do not bear out."""
    where, rows = board()
    rng = np.random.default_rng(2)
    walk = np.zeros((len(rows), 3))
    for k in range(1, len(rows)):
        walk[k] = 0.6 * walk[k - 1] + 0.8 * 0.03 * rng.standard_normal(3)
    kept, _ = smooth(where, rows, walk, PITCH_MM)
    assert np.sqrt(np.mean(kept ** 2)) < 0.5 * np.sqrt(np.mean(walk ** 2))          # a grid through them: 1


def test_one_row_keeps_no_residual():
    where, rows = board(rows=1)
    kept, chosen = smooth(where, rows, np.ones((len(rows), 3)), PITCH_MM)
    assert not kept.any() and all(c.length_mm == 0 for c in chosen)
