"""scikit-learn estimators on top of ``igmn.Igmn``.

- ``IGMNRegressor``: one region for X, one for y; ``predict`` recalls y from X
  (``return_std=True`` adds the recalled standard deviation).
- ``IGMNDensity``: a density / clusterer over X; ``predict`` is the most likely component,
  ``predict_proba`` the posteriors, ``score_samples`` log p(x).

Both learn in one pass: ``fit`` starts a new network (domains from the data, widened by
``margin``) and learns the rows in order; ``partial_fit`` continues it (the first call takes
the domains from its batch). The network's options (``delta``, ``eps_max``, ``tau``, ``beta``,
``removal``, ``variance_floor``, …) are constructor parameters; ``None`` means the library's
default.
"""

from __future__ import annotations

import numpy as np
from sklearn.base import BaseEstimator, ClusterMixin, DensityMixin, RegressorMixin
from sklearn.utils.validation import check_is_fitted, validate_data

from . import _data
from ._igmn import Igmn

_OPTIONS = ("delta", "eps_max", "tau", "beta", "removal", "rho", "variance_floor")


class _Base(BaseEstimator):
    # The network's options (None: the library's default) and the domains' margin, shared by
    # both estimators (scikit-learn reads the parameters from this signature).
    def __init__(self, delta=0.1, eps_max=None, tau=None, beta=None, removal=None, rho=None,
                 variance_floor=None, margin=0.1):
        self.delta = delta
        self.eps_max = eps_max
        self.tau = tau
        self.beta = beta
        self.removal = removal
        self.rho = rho
        self.variance_floor = variance_floor
        self.margin = margin

    def _options(self):
        return {k: getattr(self, k) for k in _OPTIONS if getattr(self, k) is not None}

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.non_deterministic = False
        return tags


class IGMNRegressor(RegressorMixin, _Base):
    """Regression by recall: learn the joint mixture over (X, y), predict E[y | X]."""


    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.target_tags.multi_output = True
        return tags

    def _stack(self, X, y, reset):
        X, y = validate_data(self, X, y, reset=reset, multi_output=True, y_numeric=True,
                             dtype=np.float64)
        y = np.asarray(y, dtype=np.float64)
        self._y_1d = y.ndim == 1
        return X, y.reshape(len(y), -1)

    def _start(self, X, Y):
        Z = np.hstack([X, Y])
        self.net_ = _data.from_data(Z, [("x", X.shape[1]), ("y", Y.shape[1])], self.margin,
                                    **self._options())
        self.n_outputs_ = Y.shape[1]

    def fit(self, X, y):
        """Starts a new network and learns every (x, y) in order."""
        X, Y = self._stack(X, y, reset=True)
        self._start(X, Y)
        self.net_.learn_many(np.ascontiguousarray(np.hstack([X, Y])))
        return self

    def partial_fit(self, X, y):
        """Learns (x, y) rows into the network (starting one on the first call)."""
        first = not hasattr(self, "net_")
        X, Y = self._stack(X, y, reset=first)
        if first:
            self._start(X, Y)
        self.net_.learn_many(np.ascontiguousarray(np.hstack([X, Y])))
        return self

    def predict(self, X, return_std=False):
        """E[y | x] for each row; with ``return_std``, also the recalled standard deviation."""
        check_is_fitted(self, "net_")
        X = validate_data(self, X, reset=False, dtype=np.float64)
        mean, cov = self.net_.recall(["x"], np.ascontiguousarray(X), ["y"])
        std = np.sqrt(np.maximum(np.diagonal(cov, axis1=1, axis2=2), 0.0))
        if self._y_1d:
            mean, std = mean[:, 0], std[:, 0]
        return (mean, std) if return_std else mean


class IGMNDensity(ClusterMixin, DensityMixin, _Base):
    """A one-pass Gaussian mixture over X: clusters, posteriors and log-densities."""


    def _learn(self, X, reset):
        X = validate_data(self, X, reset=reset, dtype=np.float64)
        if reset:
            self.net_ = _data.from_data(X, [("x", X.shape[1])], self.margin, **self._options())
        self.net_.learn_many(np.ascontiguousarray(X))
        self.labels_ = self.predict(X)
        return self

    def fit(self, X, y=None):
        """Starts a new network and learns every row in order."""
        return self._learn(X, reset=True)

    def partial_fit(self, X, y=None):
        """Learns rows into the network (starting one on the first call)."""
        return self._learn(X, reset=not hasattr(self, "net_"))

    def predict_proba(self, X):
        """Posterior p(j | x) of every component, shape (n, K)."""
        check_is_fitted(self, "net_")
        X = validate_data(self, X, reset=False, dtype=np.float64)
        return np.atleast_2d(self.net_.posterior(np.ascontiguousarray(X)))

    def predict(self, X):
        """Index (0 … K − 1, component order) of the most likely component of each row."""
        return np.argmax(self.predict_proba(X), axis=1)

    def score_samples(self, X):
        """log p(x) of each row under the mixture."""
        check_is_fitted(self, "net_")
        X = validate_data(self, X, reset=False, dtype=np.float64)
        return np.atleast_1d(self.net_.log_likelihood(np.ascontiguousarray(X)))

    def score(self, X, y=None):
        """Mean log-likelihood of the rows."""
        return float(np.mean(self.score_samples(X)))

    @property
    def n_components_(self):
        check_is_fitted(self, "net_")
        return len(self.net_)
