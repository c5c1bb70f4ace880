"""Domains from data."""

from __future__ import annotations

import numpy as np

from ._igmn import Igmn


def ranges(z, margin: float = 0.0):
    """Column-wise (lo, hi) of a 2-D array, widened by ``margin`` of the span on each side;
    a constant column gets a span of 1 around its value (a zero range is degenerate)."""
    z = np.asarray(z, dtype=np.float64)
    if z.ndim != 2 or z.shape[0] == 0:
        raise ValueError(f"expected a non-empty 2-D array, got shape {z.shape}")
    if not np.isfinite(z).all():
        raise ValueError("the data contain NaN or infinite values")
    lo, hi = z.min(axis=0), z.max(axis=0)
    span = hi - lo
    flat = span <= 0
    lo = np.where(flat, lo - 0.5, lo - margin * span)
    hi = np.where(flat, hi + 0.5, hi + margin * span)
    return lo, hi


def from_data(z, regions=None, margin: float = 0.0, **options) -> Igmn:
    """An untrained ``Igmn`` whose domains are the columns' ranges in ``z``.

    ``regions`` is a list of ``(name, dim)`` covering the columns in order (default: one
    region ``x{i}`` per column); ``options`` are those of ``Igmn``. The data are not learned:
    call ``learn_many(z)`` next.
    """
    z = np.asarray(z, dtype=np.float64)
    lo, hi = ranges(z, margin)
    if regions is None:
        regions = [(f"x{i}", 1) for i in range(z.shape[1])]
    if sum(d for _, d in regions) != z.shape[1]:
        raise ValueError(
            f"the regions cover {sum(d for _, d in regions)} columns, the data have {z.shape[1]}"
        )
    spec, at = [], 0
    for name, dim in regions:
        spec.append((name, dim, lo[at : at + dim].tolist(), hi[at : at + dim].tolist()))
        at += dim
    return Igmn(spec, **options)
