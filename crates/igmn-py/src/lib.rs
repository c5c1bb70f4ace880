//! Python bindings of igmn-core: the `igmn._igmn` extension module of the `igmn` package.
//!
//! One class, `Igmn`, over [`igmn_core::Igmn`], with numpy arrays in and out; errors become
//! `ValueError` (bad input), `OSError` (files) or the `IgmnError` hierarchy (the rest), and a
//! failed call leaves the model as it was.

use igmn_core::{
    AfterCreate, Engine, Igmn, IgmnConfig, IgmnError, Novelty, Parallelism, PdLoss, PosteriorForm,
    Reconstruction, Region, Removal, UpdateForm,
};
use numpy::{
    PyArray1, PyArray2, PyArray3, PyArrayMethods, PyReadonlyArrayDyn, PyUntypedArrayMethods,
};
use pyo3::create_exception;
use pyo3::exceptions::{PyException, PyOSError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyTuple};

mod rl;

create_exception!(
    _igmn,
    IgmnError_,
    PyException,
    "Base class of the errors of igmn that are not bad input."
);
create_exception!(
    _igmn,
    EmptyModelError,
    IgmnError_,
    "The model has no component yet."
);
create_exception!(
    _igmn,
    NumericalError,
    IgmnError_,
    "A numerical failure (a covariance lost positive definiteness)."
);
create_exception!(
    _igmn,
    CorruptModelError,
    IgmnError_,
    "A model file or byte string is corrupt or of another version."
);
create_exception!(
    _igmn,
    ModelChangedError,
    IgmnError_,
    "The model file changed since this model was loaded from it or saved to it (another process wrote it); nothing was written."
);
create_exception!(
    _igmn,
    ModelLockedError,
    IgmnError_,
    "Another process holds the model file's write lock."
);
create_exception!(
    _igmn,
    UnknownComponentError,
    IgmnError_,
    "No component has that id."
);

/// Maps a core error to the Python exception a user expects.
fn err(e: IgmnError) -> PyErr {
    let msg = e.to_string();
    match e {
        IgmnError::EmptyModel => EmptyModelError::new_err(msg),
        IgmnError::UnknownComponent(_) => UnknownComponentError::new_err(msg),
        IgmnError::NotPositiveDefinite { .. } | IgmnError::Numerical(_) => {
            NumericalError::new_err(msg)
        }
        IgmnError::CorruptModel(_) | IgmnError::Incompatible(_) => CorruptModelError::new_err(msg),
        IgmnError::Io { .. } => PyOSError::new_err(msg),
        IgmnError::StalePlan => IgmnError_::new_err(msg),
        IgmnError::Locked { .. } => ModelLockedError::new_err(msg),
        _ => PyValueError::new_err(msg),
    }
}

/// A number in messages: exponent form when very large or small (never hundreds of digits).
fn short(v: f64) -> String {
    let a = v.abs();
    if a != 0.0 && a.is_finite() && !(1e-5..1e16).contains(&a) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

fn bad(msg: impl Into<String>) -> PyErr {
    PyValueError::new_err(msg.into())
}

/// A bound that is one number for every value of a region, or one per value.
fn bound(v: &Bound<'_, PyAny>, dim: usize, what: &str, name: &str) -> PyResult<Vec<f64>> {
    if let Ok(x) = v.extract::<f64>() {
        return Ok(vec![x; dim]);
    }
    let xs: Vec<f64> = v.extract().map_err(|_| {
        bad(format!(
            "region `{name}`: {what} must be a number or a sequence of numbers"
        ))
    })?;
    if xs.len() != dim {
        return Err(bad(format!(
            "region `{name}`: {what} has {} values, the region {dim}",
            xs.len()
        )));
    }
    Ok(xs)
}

fn choice<T: Copy>(
    value: Option<&str>,
    default: T,
    options: &[(&str, T)],
    what: &str,
) -> PyResult<T> {
    let Some(v) = value else { return Ok(default) };
    options
        .iter()
        .find(|(n, _)| *n == v)
        .map(|(_, t)| *t)
        .ok_or_else(|| {
            let names: Vec<&str> = options.iter().map(|(n, _)| *n).collect();
            bad(format!(
                "{what} must be one of {}, not {v:?}",
                names.join(", ")
            ))
        })
}

/// A vector or a batch of rows from anything numpy reads as real numbers — a list, a tuple, an
/// array of any integer, float or bool dtype: (rows, row length, data row-major, whether it was
/// 1-D). Text and complex values are a `ValueError`.
fn rows(v: &Bound<'_, PyAny>, what: &str) -> PyResult<(usize, usize, Vec<f64>, bool)> {
    let py = v.py();
    let np = py.import("numpy")?;
    if np.call_method1("iscomplexobj", (v,))?.is_truthy()? {
        return Err(bad(format!(
            "{what} must be real numbers, not complex ones"
        )));
    }
    let arr = np.call_method1("asarray", (v, "float64")).map_err(|e| {
        bad(format!(
            "{what} must be numbers (a list, a tuple or a numpy array of a real dtype): {}",
            e.value(py)
        ))
    })?;
    let a: PyReadonlyArrayDyn<'_, f64> = arr
        .downcast::<numpy::PyArrayDyn<f64>>()
        .map_err(|_| bad(format!("{what}: numpy did not give a float64 array")))?
        .readonly();
    let shape = a.shape().to_vec();
    let data: Vec<f64> = match a.as_slice() {
        Ok(s) => s.to_vec(),
        Err(_) => a.as_array().iter().copied().collect(),
    };
    match shape.as_slice() {
        [n] => Ok((1, *n, data, true)),
        [r, n] => Ok((*r, *n, data, false)),
        _ => Err(bad(format!(
            "{what}: expected one row, shape (D,), or a batch, shape (n, D); got shape ({})",
            shape
                .iter()
                .map(|d| d.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ))),
    }
}

/// Region names: one name, or a list or tuple of names.
fn name_list(v: &Bound<'_, PyAny>, what: &str) -> PyResult<Vec<String>> {
    if let Ok(one) = v.extract::<String>() {
        return Ok(vec![one]);
    }
    v.extract::<Vec<String>>().map_err(|_| {
        bad(format!(
            "{what} must be a region name or a list of region names, not {}",
            v.get_type()
                .name()
                .map_or_else(|_| "that".to_string(), |n| n.to_string())
        ))
    })
}

fn check_rows(data: &[f64], n: usize, want: usize, what: &str) -> PyResult<()> {
    if n != want {
        return Err(bad(format!(
            "{what}: rows of {n} values, the model expects {want}: shape ({want},) for one row \
             or (n, {want}) for a batch"
        )));
    }
    if let Some(i) = data.iter().position(|v| !v.is_finite()) {
        return Err(bad(format!(
            "{what}: value {} at row {}, column {} is not finite",
            data[i],
            i / n.max(1),
            i % n.max(1)
        )));
    }
    Ok(())
}

/// An Incremental Gaussian Mixture Network.
///
/// `Igmn(regions, *, delta=…, eps_max=…, …)` with `regions` a list of `(name, dim, lo, hi)`
/// (lo and hi a number or one per value: the approximate domain of each value, the paper's eq. 2),
/// or `Igmn.from_data(Z, regions=[(name, dim), …])` to take the domains from data. The options
/// are the `igmn learn` flags with `_` for `-`; `None` means the library's default;
/// `region_delta={name: δ or [δ per value]}` gives regions (or their values) a δ of their own.
#[pyclass(module = "igmn._igmn", name = "Igmn")]
#[derive(Clone)]
struct PyIgmn {
    net: Igmn,
    /// The file this model was last loaded from or saved to, and a hash of its bytes then.
    origin: Option<(std::path::PathBuf, u64)>,
    /// Whether the far-outside-the-domain warning was given (it is given once per model).
    warned_far: bool,
}

/// A hash of a file's bytes (`None` if it cannot be read).
fn file_hash(path: &std::path::Path) -> Option<u64> {
    Some(bytes_hash(&std::fs::read(path).ok()?))
}

/// The hash `file_hash` gives a file holding `bytes`.
fn bytes_hash(bytes: &[u8]) -> u64 {
    use std::hash::{Hash, Hasher};
    let mut h = std::collections::hash_map::DefaultHasher::new();
    bytes.hash(&mut h);
    h.finish()
}

/// The same file, as far as the file system can tell.
fn same_file(a: &std::path::Path, b: &std::path::Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(x), Ok(y)) => x == y,
        _ => a == b,
    }
}

impl PyIgmn {
    /// A Python model over `net` (from no file).
    pub(crate) fn wrap(net: Igmn) -> Self {
        PyIgmn {
            net,
            origin: None,
            warned_far: false,
        }
    }

    fn names(&self, regions: &[String]) -> PyResult<Vec<usize>> {
        regions
            .iter()
            .map(|r| self.net.region_index(r).map_err(err))
            .collect()
    }
    fn width(&self, idx: &[usize]) -> usize {
        idx.iter()
            .map(|&i| self.net.config().regions()[i].dim())
            .sum()
    }
    /// One `RuntimeWarning`, the first time rows learned by this model hold values far outside
    /// their domain ([`Igmn::far_outside`], the rule `igmn learn` warns by): how many in this
    /// call and the first one. Once per model, so a stream does not repeat it at every row.
    fn warn_far(&mut self, py: Python<'_>, data: &[f64], n: usize) -> PyResult<()> {
        if self.warned_far {
            return Ok(());
        }
        let mut far = (0usize, None);
        for (i, z) in data.chunks_exact(n.max(1)).enumerate() {
            if let Some(c) = self.net.far_outside(z) {
                far.0 += 1;
                far.1.get_or_insert((i, c, z[c]));
            }
        }
        let (count, Some((row, col, v))) = far else {
            return Ok(());
        };
        self.warned_far = true;
        let msg = format!(
            "{count} row{} held values more than {} ranges outside their domain (first: row \
             {row}, value {col} = {v:e}); they were learned. Check the data (units, a parse \
             error, a sentinel such as 1e308) or the regions' domains. (Said once per model.)",
            if count == 1 { "" } else { "s" },
            igmn_core::FAR_OUTSIDE_RANGES
        );
        let msg = std::ffi::CString::new(msg).map_err(|e| bad(e.to_string()))?;
        PyErr::warn(
            py,
            &py.get_type::<pyo3::exceptions::PyRuntimeWarning>(),
            &msg,
            1,
        )
    }
    fn full_rows(&self, z: &Bound<'_, PyAny>) -> PyResult<(usize, usize, Vec<f64>, bool)> {
        let r = rows(z, "z")?;
        check_rows(&r.2, r.1, self.net.dim(), "z")?;
        Ok(r)
    }
}

#[pymethods]
impl PyIgmn {
    #[new]
    #[pyo3(signature = (regions, *, delta=None, eps_max=None, tau=None, beta=None, reconstruction=None, removal=None, rho=None, v_min=None, sp_min=None, update=None, posterior=None, after_create=None, pd_loss=None, raw_densities=false, engine=None, parallelism=None, refresh_every=None, variance_floor=None, region_delta=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        regions: Vec<Bound<'_, PyTuple>>,
        delta: Option<f64>,
        eps_max: Option<f64>,
        tau: Option<f64>,
        beta: Option<f64>,
        reconstruction: Option<&str>,
        removal: Option<&str>,
        rho: Option<f64>,
        v_min: Option<f64>,
        sp_min: Option<f64>,
        update: Option<&str>,
        posterior: Option<&str>,
        after_create: Option<&str>,
        pd_loss: Option<&str>,
        raw_densities: bool,
        engine: Option<&str>,
        parallelism: Option<&str>,
        refresh_every: Option<u32>,
        variance_floor: Option<f64>,
        region_delta: Option<std::collections::HashMap<String, Bound<'_, PyAny>>>,
    ) -> PyResult<Self> {
        let mut regions = regions
            .iter()
            .map(|t| {
                if t.len() != 4 && t.len() != 5 {
                    return Err(bad(
                        "each region is a tuple (name, dim, lo, hi) or (name, dim, lo, hi, columns)",
                    ));
                }
                let name: String = t
                    .get_item(0)?
                    .extract()
                    .map_err(|_| bad("a region's name must be a string"))?;
                let dim: usize = t
                    .get_item(1)?
                    .extract()
                    .map_err(|_| bad(format!("region `{name}`: dim must be a positive integer")))?;
                let lo = bound(&t.get_item(2)?, dim, "lo", &name)?;
                let hi = bound(&t.get_item(3)?, dim, "hi", &name)?;
                // The CSV columns of the region (what `igmn` reads by name): given, or the
                // region's name for one value and NAME_0 … NAME_{d−1} for several.
                let labels: Vec<String> = if t.len() == 5 {
                    let l: Vec<String> = t.get_item(4)?.extract().map_err(|_| {
                        bad(format!("region `{name}`: columns must be a list of names"))
                    })?;
                    if l.len() != dim {
                        return Err(bad(format!(
                            "region `{name}`: {} column names for {dim} values",
                            l.len()
                        )));
                    }
                    l
                } else if dim == 1 {
                    vec![name.clone()]
                } else {
                    (0..dim).map(|i| format!("{name}_{i}")).collect()
                };
                Ok(Region::new(name, lo, hi).with_labels(labels))
            })
            .collect::<PyResult<Vec<_>>>()?;
        // A region's own δ (a number) or one per value (a list), replacing `delta` there.
        for (name, d) in region_delta.into_iter().flatten() {
            let Some(r) = regions.iter_mut().find(|r| r.name == name) else {
                return Err(bad(format!("region_delta: no region named `{name}`")));
            };
            if let Ok(v) = d.extract::<f64>() {
                r.delta = Some(v);
            } else if let Ok(v) = d.extract::<Vec<f64>>() {
                r.deltas = v;
            } else {
                return Err(bad(format!(
                    "region_delta[`{name}`]: a number or a list of numbers (one per value)"
                )));
            }
        }
        let mut c = IgmnConfig::new(regions);
        if let Some(d) = delta {
            c.delta = d;
        }
        let given = [eps_max.is_some(), tau.is_some(), beta.is_some()];
        if given.iter().filter(|g| **g).count() > 1 {
            return Err(bad(
                "give at most one of eps_max, tau and beta (the novelty criterion)",
            ));
        }
        if let Some(e) = eps_max {
            c.novelty = Novelty::ErrorDriven { eps_max: e };
        } else if let Some(t) = tau {
            c.novelty = Novelty::Likelihood { tau: t };
        } else if let Some(b) = beta {
            c.novelty = Novelty::ChiSquare { beta: b };
        }
        c.reconstruction = choice(
            reconstruction,
            c.reconstruction,
            &[
                ("posterior-mean", Reconstruction::PosteriorMean),
                ("recall-others", Reconstruction::RecallOthers),
            ],
            "reconstruction",
        )?;
        let default_rho = match c.removal {
            Removal::Rate { rho } => rho,
            _ => 0.01,
        };
        c.removal = match removal {
            None if rho.is_none() => c.removal,
            None | Some("rate") => Removal::Rate {
                rho: rho.unwrap_or(default_rho),
            },
            Some("absolute") => Removal::Absolute,
            Some("off") => Removal::Off,
            Some(v) => {
                return Err(bad(format!(
                    "removal must be one of rate, absolute, off, not {v:?}"
                )));
            }
        };
        c.v_min = v_min.or(c.v_min);
        c.sp_min = sp_min.or(c.sp_min);
        c.update_form = choice(
            update,
            c.update_form,
            &[("exact", UpdateForm::Exact), ("paper", UpdateForm::Paper)],
            "update",
        )?;
        c.posterior = choice(
            posterior,
            c.posterior,
            &[
                ("joint", PosteriorForm::Joint),
                ("region-product", PosteriorForm::RegionProduct),
            ],
            "posterior",
        )?;
        c.after_create = choice(
            after_create,
            c.after_create,
            &[
                ("nothing", AfterCreate::Nothing),
                ("update-all", AfterCreate::UpdateAll),
            ],
            "after_create",
        )?;
        c.pd_loss = choice(
            pd_loss,
            c.pd_loss,
            &[
                ("keep-previous", PdLoss::KeepPrevious),
                ("silence", PdLoss::Silence),
            ],
            "pd_loss",
        )?;
        c.raw_densities = raw_densities;
        c.engine = choice(
            engine,
            c.engine,
            &[("fast", Engine::Fast), ("naive", Engine::Naive)],
            "engine",
        )?;
        c.parallelism = choice(
            parallelism,
            c.parallelism,
            &[
                ("auto", Parallelism::Auto),
                ("sequential", Parallelism::Sequential),
                ("parallel", Parallelism::Parallel),
            ],
            "parallelism",
        )?;
        if let Some(r) = refresh_every {
            c.refresh_every = r;
        }
        if let Some(f) = variance_floor {
            c.variance_floor = f;
        }
        Ok(PyIgmn {
            net: Igmn::new(c).map_err(err)?,
            origin: None,
            warned_far: false,
        })
    }

    /// Learns one vector z (1-D, the regions' values concatenated); returns the id of the
    /// component it created, or None.
    fn learn(&mut self, py: Python<'_>, z: &Bound<'_, PyAny>) -> PyResult<Option<u64>> {
        let (r, n, data, one) = self.full_rows(z)?;
        if !one || r != 1 {
            return Err(bad("learn takes one 1-D row; use learn_many for a batch"));
        }
        let created = self.net.learn(&data).map_err(err)?.created;
        self.warn_far(py, &data, n)?;
        Ok(created)
    }

    /// Learns every row of Z (2-D) in order, in one pass, without the GIL; returns the number of
    /// components created. Every row is checked first, and a row the model cannot learn undoes
    /// the batch: on bad input nothing is learned.
    fn learn_many(&mut self, py: Python<'_>, z: &Bound<'_, PyAny>) -> PyResult<usize> {
        let (r, n, data, _) = self.full_rows(z)?;
        // A row the model cannot learn (e.g. a value so far outside the domain that the
        // arithmetic overflows) undoes the batch: the model is left as it was before the call.
        let saved = self.net.clone();
        let net = &mut self.net;
        let created = py.allow_threads(|| -> Result<usize, (usize, IgmnError)> {
            let mut created = 0;
            for i in 0..r {
                let out = net.learn(&data[i * n..(i + 1) * n]).map_err(|e| (i, e))?;
                created += out.created.is_some() as usize;
            }
            Ok(created)
        });
        let created = match created {
            Ok(c) => c,
            Err((i, e)) => {
                self.net = saved;
                let p = err(e);
                let msg = format!(
                    "row {i}: {}; nothing of this batch was learned",
                    p.value(py)
                );
                return Err(PyErr::from_type(p.get_type(py), msg));
            }
        };
        self.warn_far(py, &data, n)?;
        Ok(created)
    }

    /// Posterior p(j | z) of every component (1-D z → 1-D array; 2-D Z → one row per row).
    fn posterior<'py>(
        &self,
        py: Python<'py>,
        z: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let (r, n, data, one) = self.full_rows(z)?;
        let k = self.net.len();
        let mut out = Vec::with_capacity(r * k);
        for i in 0..r {
            out.extend(self.net.posterior(&data[i * n..(i + 1) * n]).map_err(err)?);
        }
        if one {
            Ok(PyArray1::from_vec(py, out).into_any())
        } else {
            Ok(PyArray1::from_vec(py, out).reshape([r, k])?.into_any())
        }
    }

    /// log p(z) of the mixture (a float for a 1-D z, an array for a 2-D batch).
    fn log_likelihood<'py>(
        &self,
        py: Python<'py>,
        z: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let (r, n, data, one) = self.full_rows(z)?;
        let v: Vec<f64> = (0..r)
            .map(|i| {
                self.net
                    .log_likelihood(&data[i * n..(i + 1) * n])
                    .map_err(err)
            })
            .collect::<PyResult<_>>()?;
        if one {
            Ok(v[0].into_pyobject(py)?.into_any())
        } else {
            Ok(PyArray1::from_vec(py, v).into_any())
        }
    }

    /// The most likely component of z and its posterior: (id, p).
    fn most_likely(&self, z: &Bound<'_, PyAny>) -> PyResult<(u64, f64)> {
        let (r, _, data, one) = self.full_rows(z)?;
        if !one || r != 1 {
            return Err(bad("most_likely takes one 1-D row"));
        }
        self.net.most_likely(&data).map_err(err)
    }

    /// Estimates the `target` regions from the `given` regions' `values` (one 1-D row, or a
    /// 2-D batch): returns (mean, cov) with shapes (t,), (t, t) or (n, t), (n, t, t). Regions
    /// in neither list are marginalised out. A batch is computed without the GIL and gives
    /// exactly what row-by-row calls give.
    fn recall<'py>(
        &self,
        py: Python<'py>,
        given: &Bound<'py, PyAny>,
        values: &Bound<'py, PyAny>,
        target: &Bound<'py, PyAny>,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
        let (given, target) = (name_list(given, "given")?, name_list(target, "target")?);
        let (gi, ti) = (self.names(&given)?, self.names(&target)?);
        let (r, n, data, one) = rows(values, "values")?;
        check_rows(&data, n, self.width(&gi), "values")?;
        let t = self.width(&ti);
        let net = &self.net;
        let plan = net.prepare_recall(&gi, &ti).map_err(err)?;
        let (means, covs) = py
            .allow_threads(|| -> igmn_core::Result<(Vec<f64>, Vec<f64>)> {
                let mut means = Vec::with_capacity(r * t);
                let mut covs = Vec::with_capacity(r * t * t);
                for i in 0..r {
                    let e = plan.recall(net, &data[i * n..(i + 1) * n])?;
                    means.extend(e.mean);
                    covs.extend(e.cov);
                }
                Ok((means, covs))
            })
            .map_err(err)?;
        if one {
            Ok((
                PyArray1::from_vec(py, means).into_any(),
                PyArray1::from_vec(py, covs).reshape([t, t])?.into_any(),
            ))
        } else {
            let m: Bound<'py, PyArray2<f64>> = PyArray1::from_vec(py, means).reshape([r, t])?;
            let c: Bound<'py, PyArray3<f64>> = PyArray1::from_vec(py, covs).reshape([r, t, t])?;
            Ok((m.into_any(), c.into_any()))
        }
    }

    /// Number of components.
    fn __len__(&self) -> usize {
        self.net.len()
    }

    /// Dimension D of a full vector.
    #[getter]
    fn dim(&self) -> usize {
        self.net.dim()
    }

    /// The regions as (name, dim, lo, hi) tuples, lo and hi lists.
    #[getter]
    fn regions(&self) -> Vec<(String, usize, Vec<f64>, Vec<f64>)> {
        self.net
            .config()
            .regions()
            .iter()
            .map(|r| (r.name.clone(), r.dim(), r.min.clone(), r.max.clone()))
            .collect()
    }

    /// Component ids (stable across learning), in component order.
    #[getter]
    fn ids<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<u64>> {
        PyArray1::from_vec(py, self.net.components().map(|c| c.id()).collect())
    }

    /// Means, shape (K, D).
    #[getter]
    fn means<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let (k, d) = (self.net.len(), self.net.dim());
        let v: Vec<f64> = self
            .net
            .components()
            .flat_map(|c| c.mean().to_vec())
            .collect();
        PyArray1::from_vec(py, v).reshape([k, d])
    }

    /// Covariance matrices, shape (K, D, D).
    #[getter]
    fn covariances<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray3<f64>>> {
        let (k, d) = (self.net.len(), self.net.dim());
        let v: Vec<f64> = self.net.components().flat_map(|c| c.covariance()).collect();
        PyArray1::from_vec(py, v).reshape([k, d, d])
    }

    /// Accumulated posteriors sp_j, shape (K,).
    #[getter]
    fn sp<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_vec(py, self.net.components().map(|c| c.sp()).collect())
    }

    /// Ages v_j (vectors seen since creation), shape (K,).
    #[getter]
    fn age<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<u64>> {
        PyArray1::from_vec(py, self.net.components().map(|c| c.age()).collect())
    }

    /// Priors p(j) = sp_j / Σ sp, shape (K,).
    #[getter]
    fn prior<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_vec(py, self.net.components().map(|c| c.prior()).collect())
    }

    /// Brings in the components of `other` (a network over regions of the same dimensions,
    /// e.g. one learned on another partition of the data): inserted as they are, or with
    /// `merge_within=d` merged into the nearest component here when their Bhattacharyya distance
    /// is at most d. Returns the ids they now have here. On error nothing changes.
    #[pyo3(signature = (other, *, merge_within=None))]
    fn absorb(&mut self, other: &PyIgmn, merge_within: Option<f64>) -> PyResult<Vec<u64>> {
        let how = match merge_within {
            None => igmn_core::Absorb::Insert,
            Some(d) => igmn_core::Absorb::MergeWithin(d),
        };
        self.net.absorb(&other.net, how).map_err(err)
    }

    /// Drops components with less evidence than `min_sp`, then merges the cheapest pairs
    /// (Runnalls' bound) down to `target_k` components or while a merge costs at most
    /// `max_cost` (give one). Returns (components dropped, merges made).
    #[pyo3(signature = (*, target_k=None, max_cost=None, min_sp=0.0))]
    fn compact(
        &mut self,
        py: Python<'_>,
        target_k: Option<usize>,
        max_cost: Option<f64>,
        min_sp: f64,
    ) -> PyResult<(usize, usize)> {
        let to = match (target_k, max_cost) {
            (Some(k), None) => igmn_core::CompactTo::Count(k),
            (None, Some(c)) if c.is_finite() && c >= 0.0 => igmn_core::CompactTo::MaxCost(c),
            (None, Some(c)) => {
                return Err(bad(format!("max_cost must be a number ≥ 0, not {c}")));
            }
            _ => return Err(bad("give one of target_k and max_cost")),
        };
        if !(min_sp.is_finite() && min_sp >= 0.0) {
            return Err(bad(format!("min_sp must be a number ≥ 0, not {min_sp}")));
        }
        let net = &mut self.net;
        let out = py.allow_threads(|| net.compact(min_sp, to)).map_err(err)?;
        Ok((out.dropped, out.merges.len()))
    }

    /// The E-step of batch EM over the rows of Z (2-D), without the GIL: the statistics as
    /// bytes, which a copy of this model in the same state (loaded from the same bytes, e.g.
    /// in another process) can apply with `em_apply` — partitions accumulated where they live.
    fn em_accumulate<'py>(
        &self,
        py: Python<'py>,
        z: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyBytes>> {
        let (_, _, data, _) = self.full_rows(z)?;
        let net = &self.net;
        let bytes = py
            .allow_threads(|| {
                net.em_accumulate(&data)
                    .and_then(|acc| net.em_accumulator_to_bytes(&acc))
            })
            .map_err(err)?;
        Ok(PyBytes::new(py, &bytes))
    }

    /// The M-step from the statistics of `em_accumulate` (a list of them, one per partition,
    /// merged in order): every component moved to the rows' weighted mean and covariance.
    /// Returns the mean log-likelihood of those rows under the model before the step.
    /// Statistics of another model or state raise `IgmnError`; nothing changes then.
    fn em_apply(&mut self, py: Python<'_>, parts: Vec<Vec<u8>>) -> PyResult<f64> {
        if parts.is_empty() {
            return Err(bad(
                "em_apply needs the statistics of at least one em_accumulate",
            ));
        }
        let net = &mut self.net;
        py.allow_threads(|| -> igmn_core::Result<f64> {
            let mut acc: Option<igmn_core::EmAccumulator> = None;
            for p in &parts {
                let a = net.em_accumulator_from_bytes(p)?;
                match &mut acc {
                    Some(x) => x.merge(&a)?,
                    None => acc = Some(a),
                }
            }
            let acc = acc.ok_or(IgmnError::EmptyModel)?;
            net.em_apply(&acc)?;
            Ok(acc.mean_log_likelihood())
        })
        .map_err(err)
    }

    /// Counters: vectors learned, components created and removed.
    #[getter]
    fn stats(&self) -> (u64, u64, u64) {
        let s = self.net.stats();
        (s.learned, s.created, s.removed)
    }

    /// Writes the model to `path` in the format of `igmn learn --model` (atomically), holding
    /// the file's write lock (`PATH.lock`, as `igmn learn` does) meanwhile. If this model was
    /// loaded from `path` or last saved to it and the file has changed since — another process
    /// wrote it — nothing is written and `ModelChangedError` is raised (load it again, merge,
    /// or pass `overwrite=True`). `wait`: seconds to wait for another writer's lock
    /// (default: fail at once with `ModelLockedError`).
    #[pyo3(signature = (path, *, overwrite=false, wait=None))]
    fn save(
        &mut self,
        path: std::path::PathBuf,
        overwrite: bool,
        wait: Option<f64>,
    ) -> PyResult<()> {
        if let Some(w) = wait
            && !(w.is_finite() && w >= 0.0)
        {
            return Err(bad(format!(
                "wait must be a number of seconds ≥ 0, not {w}"
            )));
        }
        if let Some(d) = path.parent().filter(|d| !d.as_os_str().is_empty())
            && !d.is_dir()
        {
            return Err(PyOSError::new_err(format!(
                "{}: cannot be written: no folder {}",
                path.display(),
                d.display()
            )));
        }
        let _lock =
            igmn_core::ModelLock::acquire(&path, wait.map(std::time::Duration::from_secs_f64))
                .map_err(err)?;
        if !overwrite
            && let Some((from, hash)) = &self.origin
            && same_file(from, &path)
            && path.exists()
            && file_hash(&path) != Some(*hash)
        {
            return Err(ModelChangedError::new_err(format!(
                "{} changed since this model was loaded from it or saved to it (another process wrote it); nothing was written — load it again, or save(path, overwrite=True)",
                path.display()
            )));
        }
        self.net.save(&path).map_err(err)?;
        self.origin = file_hash(&path).map(|h| (path.clone(), h));
        Ok(())
    }

    /// Reads a model written by `save` or by `igmn learn --model`.
    #[staticmethod]
    fn load(path: std::path::PathBuf) -> PyResult<Self> {
        // One read: the hash is of the very bytes parsed, so a save by another process between
        // parsing and hashing cannot be mistaken for this model's own version.
        let bytes = std::fs::read(&path)
            .map_err(|e| err(IgmnError::io(format!("reading {}", path.display()), e)))?;
        let net = Igmn::from_bytes(&bytes).map_err(|e| match e {
            IgmnError::CorruptModel(m) => CorruptModelError::new_err(format!(
                "{}: corrupt or not a model file: {m}",
                path.display()
            )),
            other => err(other),
        })?;
        let origin = Some((path, bytes_hash(&bytes)));
        Ok(PyIgmn {
            net,
            origin,
            warned_far: false,
        })
    }

    /// The model as bytes (the model file's format).
    fn to_bytes<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyBytes>> {
        Ok(PyBytes::new(py, &self.net.to_bytes().map_err(err)?))
    }

    /// A model from `to_bytes`' bytes.
    #[staticmethod]
    fn from_bytes(data: &[u8]) -> PyResult<Self> {
        Ok(PyIgmn {
            net: Igmn::from_bytes(data).map_err(err)?,
            origin: None,
            warned_far: false,
        })
    }

    fn __reduce__<'py>(
        slf: &Bound<'py, Self>,
    ) -> PyResult<(Bound<'py, PyAny>, (Bound<'py, PyBytes>,))> {
        let py = slf.py();
        let ctor = slf.get_type().getattr("from_bytes")?;
        Ok((ctor, (slf.borrow().to_bytes(py)?,)))
    }

    fn __copy__(&self) -> Self {
        self.clone()
    }

    fn __deepcopy__(&self, _memo: &Bound<'_, PyAny>) -> Self {
        self.clone()
    }

    fn __repr__(&self) -> String {
        let regions: Vec<String> = self
            .net
            .config()
            .regions()
            .iter()
            .map(|r| format!("{}:{}", r.name, r.dim()))
            .collect();
        format!(
            "Igmn(regions=[{}], components={}, learned={})",
            regions.join(", "),
            self.net.len(),
            self.net.stats().learned
        )
    }
}

/// The extension module.
#[pymodule]
fn _igmn(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyIgmn>()?;
    m.add_class::<rl::PyAgent>()?;
    let py = m.py();
    m.add("IgmnError", py.get_type::<IgmnError_>())?;
    m.add("EmptyModelError", py.get_type::<EmptyModelError>())?;
    m.add("NumericalError", py.get_type::<NumericalError>())?;
    m.add("CorruptModelError", py.get_type::<CorruptModelError>())?;
    m.add("ModelChangedError", py.get_type::<ModelChangedError>())?;
    m.add("ModelLockedError", py.get_type::<ModelLockedError>())?;
    m.add(
        "UnknownComponentError",
        py.get_type::<UnknownComponentError>(),
    )?;
    Ok(())
}
