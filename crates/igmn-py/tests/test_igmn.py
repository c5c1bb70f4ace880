"""The igmn package: the core object, its errors, persistence (with the `igmn` command when
IGMN_CLI names it), pickling, batch against row-by-row, and the scikit-learn and river
adapters."""

import copy
import json
import os
import pickle
import subprocess

import numpy as np
import pytest

import igmn


def sine(n=400, seed=0):
    rng = np.random.default_rng(seed)
    x = rng.uniform(-3, 3, n)
    return np.column_stack([x, np.sin(x) + rng.normal(0, 0.05, n)])


def net_xy(**kw):
    return igmn.Igmn([("x", 1, -3, 3), ("y", 1, -1.2, 1.2)], **kw)


def test_learns_and_recalls_a_sine_with_its_uncertainty():
    z = sine()
    net = net_xy(delta=0.05)
    created = net.learn_many(z)
    assert created == net.stats[1] == len(net) + net.stats[2]
    assert net.dim == 2 and net.stats[0] == len(z)
    xs = np.linspace(-2.5, 2.5, 50)[:, None]
    mean, cov = net.recall(["x"], xs, ["y"])
    assert mean.shape == (50, 1) and cov.shape == (50, 1, 1)
    assert np.sqrt(np.mean((mean[:, 0] - np.sin(xs[:, 0])) ** 2)) < 0.1
    assert (cov > 0).all()
    m1, c1 = net.recall(["x"], np.array([1.0]), ["y"])
    assert m1.shape == (1,) and c1.shape == (1, 1)


def test_learn_many_is_bit_identical_to_row_by_row_learning():
    z = sine(300, 1)
    a, b = net_xy(delta=0.05), net_xy(delta=0.05)
    a.learn_many(z)
    ids = [b.learn(row) for row in z]
    assert sum(i is not None for i in ids) == a.stats[1]
    assert a.to_bytes() == b.to_bytes()
    assert np.array_equal(a.means, b.means) and np.array_equal(a.covariances, b.covariances)


def test_batch_recall_and_queries_equal_single_rows_exactly():
    net = net_xy(delta=0.05)
    net.learn_many(sine())
    xs = np.array([[-1.0], [0.2], [2.0]])
    mean, cov = net.recall(["x"], xs, ["y"])
    for i, x in enumerate(xs):
        m, c = net.recall(["x"], x, ["y"])
        assert np.array_equal(m, mean[i]) and np.array_equal(c, cov[i])
    z = sine(5, 3)
    post = net.posterior(z)
    assert post.shape == (5, len(net))
    assert np.allclose(post.sum(axis=1), 1.0)
    for i, row in enumerate(z):
        assert np.array_equal(net.posterior(row), post[i])
        assert net.log_likelihood(row) == net.log_likelihood(z)[i]
        j, p = net.most_likely(row)
        assert net.ids[int(np.argmax(post[i]))] == j and p == post[i].max()


def test_components_are_exposed_as_arrays():
    net = net_xy(delta=0.05)
    net.learn_many(sine())
    k = len(net)
    assert net.means.shape == (k, 2) and net.covariances.shape == (k, 2, 2)
    assert net.sp.shape == net.age.shape == net.prior.shape == net.ids.shape == (k,)
    assert np.isclose(net.prior.sum(), 1.0)
    assert np.allclose(net.covariances, np.transpose(net.covariances, (0, 2, 1)))
    assert all(np.linalg.eigvalsh(c).min() > 0 for c in net.covariances)
    assert net.regions == [("x", 1, [-3.0], [3.0]), ("y", 1, [-1.2], [1.2])]


def test_options_reach_the_network_and_bad_options_raise_value_error():
    z = sine()
    few, many = net_xy(delta=0.05, eps_max=0.3), net_xy(delta=0.05, eps_max=0.02)
    few.learn_many(z)
    many.learn_many(z)
    assert len(few) < len(many)
    chi = net_xy(delta=0.05, beta=0.1, removal="off", variance_floor=0.5, engine="naive")
    chi.learn_many(z)
    assert chi.stats[2] == 0
    for kw in [dict(eps_max=0.1, tau=0.5), dict(removal="sometimes"), dict(engine="gpu"),
               dict(delta=-1.0), dict(variance_floor=2.0), dict(update="other")]:
        with pytest.raises(ValueError):
            net_xy(**kw)
    for regions in [[("x", 1, 0.0, 0.0)], [("x", 2, [0.0], [1.0, 2.0])], [("x", 1, 0.0)],
                    [("x", 1, 0, 1), ("x", 1, 0, 1)], []]:
        with pytest.raises(ValueError):
            igmn.Igmn(regions)


def test_a_regions_own_delta_sets_its_initial_spread():
    regions = [("a", 1, 0.0, 10.0), ("b", 2, 0.0, 1.0)]
    net = igmn.Igmn(regions, delta=0.1, region_delta={"a": 0.01, "b": [0.2, 0.05]})
    net.learn([5.0, 0.5, 0.5])
    # One component at the vector with C = diag(σ_ini²), σ_ini = δ·range per value.
    assert np.allclose(np.diag(net.covariances[0]), [0.1**2, 0.2**2, 0.05**2])
    for bad in [{"c": 0.1}, {"b": [0.1]}, {"a": "fine"}, {"a": -0.1}]:
        with pytest.raises(ValueError):
            igmn.Igmn(regions, region_delta=bad)


def test_bad_input_raises_and_leaves_the_model_unchanged():
    net = net_xy(delta=0.05)
    net.learn_many(sine(100))
    before = net.to_bytes()
    bad_rows = [np.array([np.nan, 0.0]), np.array([1.0]), np.array([np.inf, 0.0])]
    for row in bad_rows:
        with pytest.raises(ValueError):
            net.learn(row)
    batch = sine(10)
    batch[7, 1] = np.nan
    with pytest.raises(ValueError, match="row 7"):
        net.learn_many(batch)
    with pytest.raises(ValueError):
        net.learn_many(np.zeros((3, 3)))
    with pytest.raises(ValueError):
        net.learn(np.zeros((2, 2)))
    with pytest.raises(ValueError):
        net.recall(["x"], np.array([np.nan]), ["y"])
    with pytest.raises(ValueError):
        net.recall(["nope"], np.array([0.0]), ["y"])
    with pytest.raises(ValueError):
        net.recall(["x"], np.array([0.0, 1.0]), ["y"])
    with pytest.raises(ValueError):
        net.recall(["x"], np.array([0.0]), ["x"])
    assert net.to_bytes() == before


def test_array_likes_are_taken_as_numpy_users_expect():
    a, b = net_xy(delta=0.05), net_xy(delta=0.05)
    rows = sine(50)
    a.learn_many(rows)
    b.learn_many(rows.tolist())  # a list of lists
    assert a.to_bytes() == b.to_bytes()
    # One row as a list, a tuple, int and float32 arrays; one name for a region list.
    for row in ([0.5, 0.4], (0.5, 0.4), np.array([1, 0], dtype=np.int32),
                np.array([0.5, 0.4], dtype=np.float32)):
        a.learn(row)
    m1, c1 = a.recall("x", [0.5], "y")
    m2, c2 = a.recall(["x"], np.array([0.5]), ("y",))
    assert np.array_equal(m1, m2) and np.array_equal(c1, c2)
    assert a.log_likelihood([0.5, 0.4]) == a.log_likelihood(np.array([0.5, 0.4]))
    before = a.to_bytes()
    with pytest.raises(ValueError, match=r"shape \(2,\) for one row or \(n, 2\)"):
        a.learn([1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match=r"got shape \(2, 2, 2\)"):
        a.learn_many(np.zeros((2, 2, 2)))
    with pytest.raises(ValueError, match="must be numbers"):
        a.learn(["a", "b"])
    with pytest.raises(ValueError, match="complex"):
        a.learn(np.array([1 + 1j, 0]))
    with pytest.raises(ValueError, match="region name or a list"):
        a.recall(3, [0.5], "y")
    assert a.to_bytes() == before


def test_a_batch_with_a_row_the_model_cannot_learn_learns_nothing():
    net = net_xy(delta=0.05)
    net.learn_many(sine(100))
    before = net.to_bytes()
    batch = sine(10)
    batch[5, 0] = 1e308  # finite, but so far out that the arithmetic overflows
    with pytest.raises(igmn.NumericalError, match="row 5.*nothing of this batch"):
        net.learn_many(batch)
    assert net.to_bytes() == before
    with pytest.raises(igmn.NumericalError):
        net.learn(batch[5])
    assert net.to_bytes() == before


def test_values_far_outside_the_domain_are_learned_with_one_warning():
    # The rule of `igmn learn`'s warning: more than 10 ranges outside the domain.
    net = net_xy(delta=0.05)
    net.learn_many(sine(50))
    batch = sine(5)
    batch[2, 0] = 1e150
    batch[4, 1] = -1e9
    with pytest.warns(RuntimeWarning, match=r"2 rows held values .* row 2, value 0 = 1e150"):
        net.learn_many(batch)
    assert net.stats[0] == 55
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        net.learn([0.5, 1e12])  # said once per model: not again
    fresh = net_xy(delta=0.05)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        fresh.learn_many(sine(5))  # nothing to say about ordinary rows
    with pytest.warns(RuntimeWarning, match="1 row held"):
        fresh.learn([0.5, 1e12])


def test_the_error_hierarchy():
    empty = net_xy()
    with pytest.raises(igmn.EmptyModelError):
        empty.recall(["x"], np.array([0.0]), ["y"])
    with pytest.raises(igmn.IgmnError):
        empty.posterior(np.array([0.0, 0.0]))
    with pytest.raises(igmn.CorruptModelError):
        igmn.Igmn.from_bytes(b"not a model")
    good = net_xy(delta=0.05)
    good.learn_many(sine(50))
    data = bytearray(good.to_bytes())
    data[len(data) // 2] ^= 0xFF
    with pytest.raises(igmn.IgmnError):
        igmn.Igmn.from_bytes(bytes(data))
    with pytest.raises(OSError):
        igmn.Igmn.load("/nonexistent/dir/model.igmn")
    assert issubclass(igmn.CorruptModelError, igmn.IgmnError)
    assert not issubclass(igmn.IgmnError, ValueError)


def test_save_load_pickle_and_copy_round_trip(tmp_path):
    net = net_xy(delta=0.05)
    net.learn_many(sine())
    path = tmp_path / "m.igmn"
    net.save(str(path))
    for other in [igmn.Igmn.load(str(path)), pickle.loads(pickle.dumps(net)),
                  copy.deepcopy(net), igmn.Igmn.from_bytes(net.to_bytes())]:
        assert other.to_bytes() == net.to_bytes()
        z = sine(20, 9)
        a, b = copy.copy(net), other
        a.learn_many(z)
        b.learn_many(z)
        assert a.to_bytes() == b.to_bytes(), "a reloaded model goes on learning bit for bit"
    assert "components=" in repr(net)


def test_from_data_takes_the_domains_from_the_columns():
    z = sine()
    net = igmn.from_data(z, [("x", 1), ("y", 1)], delta=0.05)
    (_, _, xlo, xhi), (_, _, ylo, yhi) = net.regions
    assert xlo[0] == z[:, 0].min() and yhi[0] == z[:, 1].max()
    const = np.column_stack([z[:, 0], np.ones(len(z))])
    net = igmn.from_data(const)
    net.learn_many(const)
    with pytest.raises(ValueError):
        igmn.from_data(z, [("x", 1)])


CLI = os.environ.get("IGMN_CLI")


@pytest.mark.skipif(CLI is None, reason="IGMN_CLI (the igmn binary) not given; cargo xtask test sets it")
def test_models_move_between_the_cli_and_python(tmp_path):
    z = sine(300, 4)
    csv = tmp_path / "d.csv"
    np.savetxt(csv, z, delimiter=",", header="x,y", comments="")
    model = tmp_path / "m.igmn"
    subprocess.run([CLI, "learn", str(csv), "--model", str(model), "--regions", "x:x,y:y",
                    "--range-from-data", "--delta", "0.05", "-q"], check=True)
    net = igmn.Igmn.load(str(model))
    info = json.loads(subprocess.run([CLI, "inspect", "--model", str(model), "--json"],
                                     check=True, capture_output=True, text=True).stdout)
    assert len(info["components"]) == len(net)
    assert info["stats"]["learned"] == net.stats[0] == 300
    # Python continues the CLI's model and the CLI reads it back.
    net.learn_many(sine(50, 5))
    net.save(str(model))
    info = json.loads(subprocess.run([CLI, "inspect", "--model", str(model), "--json"],
                                     check=True, capture_output=True, text=True).stdout)
    assert info["stats"]["learned"] == 350 and len(info["components"]) == len(net)
    # Both recall the same values from the same model.
    q = tmp_path / "q.csv"
    np.savetxt(q, np.array([[0.5], [1.5]]), delimiter=",", header="x", comments="")
    out = subprocess.run([CLI, "recall", str(q), "--model", str(model), "--given", "x",
                          "--predict", "y", "--only"], check=True, capture_output=True,
                         text=True).stdout.strip().splitlines()
    cli_y = [float(line.split(",")[0]) for line in out[1:]]
    py_y, _ = net.recall(["x"], np.array([[0.5], [1.5]]), ["y"])
    assert np.allclose(cli_y, py_y[:, 0], rtol=1e-6, atol=1e-6)


def _writer(path, rows):
    """A second process: load the model, learn, say so, save when told; report what happened."""
    import subprocess
    import sys

    code = (
        "import sys, numpy as np, igmn\n"
        f"m = igmn.Igmn.load({str(path)!r})\n"
        f"x = np.linspace(-3, 3, {rows})\n"
        "m.learn_many(np.column_stack([x, np.sin(x)]))\n"
        "print('loaded', flush=True)\n"
        "sys.stdin.readline()\n"
        "try:\n"
        f"    m.save({str(path)!r})\n"
        "    print('saved', flush=True)\n"
        "except igmn.ModelChangedError as e:\n"
        "    print('changed', e, flush=True)\n"
    )
    return subprocess.Popen(
        [sys.executable, "-c", code],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
    )


def test_two_processes_saving_over_one_model_lose_nothing_silently(tmp_path):
    path = tmp_path / "m.igmn"
    m = igmn.Igmn([("x", 1, -3.0, 3.0), ("y", 1, -1.0, 1.0)], removal="off")
    m.save(path)
    # Both load the same model and learn (each says so before it saves); then one saves, then
    # the other, which finds the file changed and writes nothing. The order is set by the
    # test, not by timing.
    fast = _writer(path, 200)
    slow = _writer(path, 300)
    assert fast.stdout.readline().strip() == "loaded"
    assert slow.stdout.readline().strip() == "loaded"
    out_fast, _ = fast.communicate("go\n", timeout=120)
    out_slow, _ = slow.communicate("go\n", timeout=120)
    assert out_fast.strip() == "saved"
    assert out_slow.startswith("changed") and "nothing was written" in out_slow
    assert igmn.Igmn.load(path).stats[0] == 200
    # In one process too: a model loaded before another save cannot overwrite it...
    a = igmn.Igmn.load(path)
    b = igmn.Igmn.load(path)
    a.learn(np.array([0.5, 0.4]))
    a.save(path)
    b.learn(np.array([-0.5, -0.4]))
    with pytest.raises(igmn.ModelChangedError):
        b.save(path)
    assert igmn.Igmn.load(path).stats[0] == 201
    # ...unless asked to; and saving again after one's own save is fine.
    b.save(path, overwrite=True)
    b.learn(np.array([0.1, 0.1]))
    b.save(path)
    assert igmn.Igmn.load(path).stats[0] == 202
    with pytest.raises(ValueError):
        b.save(path, wait=-1.0)


def test_messages_print_extreme_numbers_in_exponent_form():
    for kwargs, text in ((dict(delta=1e300), "1e300"), (dict(delta=-1e-300), "-1e-300")):
        with pytest.raises(ValueError) as e:
            igmn.Igmn([("x", 1, 0.0, 1.0)], **kwargs)
        assert text in str(e.value) and "0000000000" not in str(e.value), str(e.value)
    with pytest.raises(ValueError, match=r"\[1e300, 1e300\]"):
        igmn.Igmn([("x", 1, 1e300, 1e300)])



@pytest.mark.skipif(CLI is None, reason="IGMN_CLI (the igmn binary) not given; cargo xtask test sets it")
def test_a_model_made_in_python_is_read_by_the_cli_by_column_names(tmp_path):
    net = igmn.Igmn([("x", 1, -3, 3), ("y", 1, -1.2, 1.2)], delta=0.05)
    net.learn_many(sine(300))
    path = tmp_path / "py.igmn"
    net.save(path)
    data = tmp_path / "xy.csv"
    data.write_text("x,y\n0.5,0.47\n1.5,0.99\n")
    out = subprocess.run([CLI, "score", "--model", str(path), str(data), "--summary"],
                         capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    out = subprocess.run([CLI, "recall", "--model", str(path), "--predict", "y", str(data)],
                         capture_output=True, text=True)
    assert out.returncode == 0 and out.stdout.startswith("x,y,y_recalled"), out.stderr
    # Several values: NAME_0 …, or the columns given.
    multi = igmn.Igmn([("p", 2, -1, 1, ["east", "north"]), ("v", 2, -1, 1)])
    multi.learn([0.1, 0.2, 0.3, 0.4])
    multi.save(tmp_path / "m.igmn")
    info = subprocess.run([CLI, "inspect", "--model", str(tmp_path / "m.igmn")],
                          capture_output=True, text=True).stdout
    assert "[east, north]" in info and "[v_0, v_1]" in info, info
    with pytest.raises(ValueError, match="column names"):
        igmn.Igmn([("p", 2, -1, 1, ["east"])])
    with pytest.raises(igmn.CorruptModelError, match="xy.csv"):
        igmn.Igmn.load(data)
    with pytest.raises(OSError, match="no folder"):
        net.save(tmp_path / "nodir" / "x.igmn")
