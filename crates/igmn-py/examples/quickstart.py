"""A one-pass regression with uncertainty, then the same through scikit-learn.

Run: python examples/quickstart.py (after `pip install ./crates/igmn-py`).
"""

import numpy as np

import igmn
from igmn.sklearn import IGMNRegressor

rng = np.random.default_rng(0)
x = rng.uniform(-3, 3, 2000)
z = np.column_stack([x, np.sin(x) + rng.normal(0, 0.05, x.size)])

net = igmn.Igmn([("x", 1, -3, 3), ("y", 1, -1.2, 1.2)], delta=0.05)
net.learn_many(z)
grid = np.linspace(-2.5, 2.5, 6)[:, None]
mean, cov = net.recall(["x"], grid, ["y"])
print(f"{len(net)} components after one pass over {len(z)} rows")
for g, m, c in zip(grid[:, 0], mean[:, 0], cov[:, 0, 0]):
    print(f"  x = {g:+.1f}: y = {m:+.3f} ± {2 * np.sqrt(c):.3f} (sin x = {np.sin(g):+.3f})")

reg = IGMNRegressor(delta=0.05).fit(z[:, :1], z[:, 1])
print(f"scikit-learn R² on the training rows: {reg.score(z[:, :1], z[:, 1]):.3f}")
