"""The scikit-learn and river adapters, against the real libraries."""

import numpy as np
import pytest

sklearn = pytest.importorskip("sklearn")
river = pytest.importorskip("river")

from sklearn.utils.estimator_checks import check_estimator  # noqa: E402

from igmn.river import IGMNAnomalyDetector, IGMNClusterer  # noqa: E402
from igmn.river import IGMNRegressor as RiverRegressor  # noqa: E402
from igmn.sklearn import IGMNDensity, IGMNRegressor  # noqa: E402


@pytest.mark.parametrize("estimator", [IGMNRegressor(), IGMNDensity()], ids=type)
def test_sklearn_estimator_checks_pass(estimator):
    # Every applicable check passes; only those needing pandas or the array API are skipped
    # (by scikit-learn itself, when those are absent).
    results = check_estimator(estimator, on_fail=None)
    failed = [(r["check_name"], str(r["exception"])) for r in results if r["status"] == "failed"]
    assert not failed
    assert sum(r["status"] == "passed" for r in results) > 40


def test_regressor_fits_predicts_with_std_and_continues_with_partial_fit():
    rng = np.random.default_rng(0)
    X = rng.uniform(-3, 3, (600, 1))
    y = np.sin(X[:, 0]) + rng.normal(0, 0.05, 600)
    reg = IGMNRegressor(delta=0.05).fit(X[:300], y[:300])
    mean, std = reg.predict(X[300:], return_std=True)
    assert mean.shape == std.shape == (300,)
    assert reg.score(X[300:], y[300:]) > 0.9
    assert (std > 0).all()
    k = len(reg.net_)
    reg.partial_fit(X[300:], y[300:])
    assert reg.net_.stats[0] == 600 and len(reg.net_) >= k - reg.net_.stats[2]
    two = IGMNRegressor(delta=0.05).fit(X, np.column_stack([y, -y]))
    assert two.predict(X[:5]).shape == (5, 2)


def test_density_clusters_blobs_and_scores_them():
    rng = np.random.default_rng(1)
    centres = np.array([[0.0, 0.0], [5.0, 5.0], [0.0, 5.0]])
    X = np.vstack([c + rng.normal(0, 0.3, (200, 2)) for c in centres])
    X = X[rng.permutation(len(X))]
    d = IGMNDensity(delta=0.1, beta=0.05).fit(X)
    labels = d.predict(X)
    assert d.predict_proba(X).shape == (600, d.n_components_)
    # Points from one blob mostly share one label.
    for c in centres:
        near = np.linalg.norm(X - c, axis=1) < 0.5
        _, counts = np.unique(labels[near], return_counts=True)
        assert counts.max() / near.sum() > 0.8
    assert d.score_samples(np.array([[0.0, 0.0]]))[0] > d.score_samples(np.array([[2.5, 2.5]]))[0]


def test_river_regressor_in_progressive_validation():
    from river import datasets, evaluate, linear_model, metrics, preprocessing

    ours = evaluate.progressive_val_score(
        datasets.TrumpApproval(), RiverRegressor(delta=0.2), metrics.MAE())
    mean_only = evaluate.progressive_val_score(
        datasets.TrumpApproval(), _MeanRegressor(), metrics.MAE())
    assert ours.get() < mean_only.get()
    lin = evaluate.progressive_val_score(
        datasets.TrumpApproval(),
        preprocessing.StandardScaler() | linear_model.LinearRegression(), metrics.MAE())
    assert np.isfinite(lin.get())


class _MeanRegressor(river.base.Regressor):
    def __init__(self):
        self.n, self.m = 0, 0.0

    def learn_one(self, x, y):
        self.n += 1
        self.m += (y - self.m) / self.n

    def predict_one(self, x):
        return self.m


def test_river_clusterer_and_anomaly_detector():
    rng = np.random.default_rng(2)
    clusterer, detector = IGMNClusterer(delta=0.1, beta=0.05), IGMNAnomalyDetector(delta=0.1)
    for _ in range(400):
        c = rng.integers(2) * 5.0
        x = {"a": c + rng.normal(0, 0.3), "b": c + rng.normal(0, 0.3)}
        clusterer.learn_one(x)
        detector.learn_one(x)
    assert clusterer.predict_one({"a": 0.0, "b": 0.0}) != clusterer.predict_one({"a": 5.0, "b": 5.0})
    assert detector.score_one({"a": 2.5, "b": 2.5}) > detector.score_one({"a": 0.0, "b": 0.0})
    with pytest.raises(ValueError):
        detector.learn_one({"a": 1.0})


def test_river_ranges_skip_the_warmup():
    reg = RiverRegressor(ranges={"x": (0.0, 1.0), "__y__": (0.0, 2.0)}, delta=0.1)
    reg.learn_one({"x": 0.5}, 1.0)
    assert reg.net is not None and reg.net.stats[0] == 1
