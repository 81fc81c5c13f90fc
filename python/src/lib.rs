//! `pfclab._native`: the pfclab library for Python. The public module (`pfclab/__init__.py`)
//! wraps these functions in dataclasses; the numbers come from the same library calls and
//! the same report builders as the `pfclab` command's JSON (`pfclab analyze --json`,
//! `pfclab run --json`), so they agree to the last digit.
//!
//! Every computation runs on a worker thread with the GIL released: other Python threads
//! go on, Ctrl+C is noticed within 50 ms (the call raises `KeyboardInterrupt` and the
//! computation is told to stop), and a Rust panic becomes a `pfclab.PfclabError`, never an
//! abort or a `PanicException`.

use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1, PyArray2};
use pfclab::scenario::{bundled, Linearize, Scenario};
use pfclab::{Error, Result};
use pyo3::exceptions::{PyKeyboardInterrupt, PyOSError, PyRuntimeError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{mpsc, Arc};
use std::time::Duration;

pyo3::create_exception!(
    _native,
    PfclabError,
    PyRuntimeError,
    "A computation that could not be done (a failed design, a simulation that stopped, an internal error)."
);

/// The Python exception of a library error: bad input is a `ValueError`, a file that
/// cannot be read or written an `OSError`, anything else a `PfclabError`.
fn py_err(e: Error) -> PyErr {
    let msg = pfclab::error::chain(&e);
    match e {
        Error::Usage(_)
        | Error::Invalid { .. }
        | Error::UnknownScenario { .. }
        | Error::NotAFile { .. }
        | Error::Parse { .. }
        | Error::LdDegree { .. } => PyValueError::new_err(msg),
        Error::Io { .. } | Error::Write { .. } | Error::CreateFolder { .. } | Error::MissingFolder { .. } => {
            PyOSError::new_err(msg)
        }
        #[cfg(feature = "rerun")]
        Error::RecordingCreate { .. } | Error::RecordingFlush { .. } => PyOSError::new_err(msg),
        Error::Cancelled => PyKeyboardInterrupt::new_err(msg),
        _ => PfclabError::new_err(msg),
    }
}

/// Runs `work` on a worker thread with the GIL released, and waits for it. While it runs,
/// Python's signal handlers are run every 50 ms on the calling thread: if one raises (Ctrl+C:
/// `KeyboardInterrupt`), `work`'s cancel flag is set and that exception is raised at once; the
/// worker stops at its next cancel check and its result is dropped. A panic in `work` is a
/// `PfclabError`.
fn compute<T, F>(py: Python<'_>, what: &str, work: F) -> PyResult<T>
where
    T: Send + 'static,
    F: FnOnce(&(dyn Fn() -> bool + Sync)) -> Result<T> + Send + 'static,
{
    let cancel = Arc::new(AtomicBool::new(false));
    let (tx, rx) = mpsc::channel();
    let flag = cancel.clone();
    let spawned = std::thread::Builder::new().name(format!("pfclab {what}")).spawn(move || {
        let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| work(&|| flag.load(Ordering::Relaxed))));
        let _ = tx.send(r);
    });
    if let Err(e) = spawned {
        return Err(PfclabError::new_err(format!("cannot start a thread for the {what}: {e}")));
    }
    let outcome = py.detach(move || loop {
        match rx.recv_timeout(Duration::from_millis(50)) {
            Ok(r) => return Ok(r),
            Err(mpsc::RecvTimeoutError::Disconnected) => {
                return Ok(Err(Box::new("the worker thread ended without a result") as Box<dyn std::any::Any + Send>))
            }
            Err(mpsc::RecvTimeoutError::Timeout) => {
                if let Err(e) = Python::attach(|py| py.check_signals()) {
                    cancel.store(true, Ordering::Relaxed);
                    return Err(e);
                }
            }
        }
    })?;
    match outcome {
        Ok(r) => r.map_err(py_err),
        Err(p) => {
            let msg = p
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| p.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".into());
            Err(PfclabError::new_err(format!("internal error in the {what}: {msg}")))
        }
    }
}

// ---------------------------------------------------------------------------------------
// JSON and TOML values to and from Python

/// A JSON value as Python objects (dict, list, float, int, str, bool, None).
fn json_to_py<'py>(py: Python<'py>, v: &serde_json::Value) -> PyResult<Bound<'py, PyAny>> {
    use serde_json::Value;
    Ok(match v {
        Value::Null => py.None().into_bound(py),
        Value::Bool(b) => PyBool::new(py, *b).to_owned().into_any(),
        Value::Number(n) => {
            if let Some(i) = n.as_i64() {
                i.into_pyobject(py)?.into_any()
            } else if let Some(u) = n.as_u64() {
                u.into_pyobject(py)?.into_any()
            } else {
                n.as_f64().unwrap_or(f64::NAN).into_pyobject(py)?.into_any()
            }
        }
        Value::String(s) => PyString::new(py, s).into_any(),
        Value::Array(a) => {
            PyList::new(py, a.iter().map(|x| json_to_py(py, x)).collect::<PyResult<Vec<_>>>()?)?.into_any()
        }
        Value::Object(m) => {
            let d = PyDict::new(py);
            for (k, x) in m {
                d.set_item(k, json_to_py(py, x)?)?;
            }
            d.into_any()
        }
    })
}

/// A Python value as a TOML value, for a scenario key: bool, int, float, str, and lists,
/// tuples and dicts of them. `key` names the key in the error.
fn py_to_toml(key: &str, v: &Bound<'_, PyAny>) -> PyResult<toml::Value> {
    if v.is_instance_of::<PyBool>() {
        return Ok(toml::Value::Boolean(v.extract::<bool>()?));
    }
    if v.is_instance_of::<PyInt>() {
        return v
            .extract::<i64>()
            .map(toml::Value::Integer)
            .map_err(|_| PyValueError::new_err(format!("{key}: the integer {v} is out of range")));
    }
    if v.is_instance_of::<PyFloat>() {
        return Ok(toml::Value::Float(v.extract::<f64>()?));
    }
    if v.is_instance_of::<PyString>() {
        return Ok(toml::Value::String(v.extract::<String>()?));
    }
    if let Ok(d) = v.cast::<PyDict>() {
        let mut t = toml::Table::new();
        for (k, x) in d.iter() {
            let k: String =
                k.extract().map_err(|_| PyTypeError::new_err(format!("{key}: the keys of a table must be strings")))?;
            // None: the key is unset (its default applies), as the JSON form writes it
            if !x.is_none() {
                let sub = format!("{key}.{k}");
                t.insert(k, py_to_toml(&sub, &x)?);
            }
        }
        return Ok(toml::Value::Table(t));
    }
    if v.is_instance_of::<PyList>() || v.is_instance_of::<PyTuple>() || v.hasattr("tolist")? {
        // numpy arrays and scalars: their Python equivalents
        let v = if v.hasattr("tolist")? { v.call_method0("tolist")? } else { v.clone() };
        if !(v.is_instance_of::<PyList>() || v.is_instance_of::<PyTuple>()) {
            return py_to_toml(key, &v);
        }
        let items = v
            .try_iter()?
            .enumerate()
            .map(|(i, x)| py_to_toml(&format!("{key}[{i}]"), &x?))
            .collect::<PyResult<Vec<_>>>()?;
        return Ok(toml::Value::Array(items));
    }
    if let Ok(x) = v.extract::<f64>() {
        return Ok(toml::Value::Float(x));
    }
    Err(PyTypeError::new_err(format!(
        "{key}: cannot use a {} as a scenario value (give a number, a string, a bool, or a list or dict of them)",
        v.get_type().name()?
    )))
}

// ---------------------------------------------------------------------------------------
// Scenario

/// A scenario: everything the pipeline needs (the TOML format of `pfclab scenarios`).
/// Every change is validated as the `pfclab` command validates a scenario file.
#[pyclass(module = "pfclab._native", name = "Scenario", eq)]
#[derive(Clone, PartialEq)]
struct PyScenario {
    inner: Scenario,
}

impl PyScenario {
    /// The scenario as a TOML table (every key that has a value).
    fn table(&self) -> PyResult<toml::Table> {
        toml::Table::try_from(&self.inner)
            .map_err(|e| PfclabError::new_err(format!("cannot serialize the scenario: {e}")))
    }

    /// A scenario from a TOML table, checked as a file is: the keys and types (as the TOML
    /// parser does), then the values ([`Scenario::validate`]). `key` names what was changed.
    fn from_table(t: toml::Table, key: &str) -> PyResult<Scenario> {
        let sc: Scenario = toml::Value::Table(t).try_into().map_err(|e: toml::de::Error| {
            let m = e.message().trim_end().to_string();
            PyValueError::new_err(if key.is_empty() { m } else { format!("{key}: {m}") })
        })?;
        sc.validate().map_err(py_err)?;
        Ok(sc)
    }
}

/// The table at `path` (created if missing when `create`), or an error that names it.
fn table_at<'t>(t: &'t mut toml::Table, path: &[String], create: bool) -> PyResult<&'t mut toml::Table> {
    let mut cur = t;
    for (i, k) in path.iter().enumerate() {
        if create && !cur.contains_key(k) {
            cur.insert(k.clone(), toml::Value::Table(toml::Table::new()));
        }
        cur = match cur.get_mut(k) {
            Some(toml::Value::Table(sub)) => sub,
            _ => return Err(PyValueError::new_err(format!("{}: not a table of the scenario", path[..=i].join(".")))),
        };
    }
    Ok(cur)
}

/// Applies the nested dict `changes` to `t` (a dict value of a table key merges into it;
/// anything else replaces).
fn merge(t: &mut toml::Table, changes: &Bound<'_, PyDict>, prefix: &str) -> PyResult<()> {
    for (k, v) in changes.iter() {
        let k: String = k.extract().map_err(|_| PyTypeError::new_err("scenario keys must be strings"))?;
        let key = if prefix.is_empty() { k.clone() } else { format!("{prefix}.{k}") };
        match (t.get_mut(&k), v.cast::<PyDict>()) {
            (Some(toml::Value::Table(sub)), Ok(d)) => merge(sub, d, &key)?,
            _ if v.is_none() => {
                t.remove(&k);
            }
            _ => {
                t.insert(k, py_to_toml(&key, &v)?);
            }
        }
    }
    Ok(())
}

#[pymethods]
impl PyScenario {
    /// A bundled scenario by name, or a TOML file (as `pfclab run NAME|FILE` finds it: an
    /// existing path, then ./scenarios/NAME.toml, then a bundled name).
    #[staticmethod]
    fn load(py: Python<'_>, name_or_path: PathBuf) -> PyResult<Self> {
        py.detach(|| bundled::resolve(&name_or_path)).map(|(inner, _)| Self { inner }).map_err(py_err)
    }

    /// A scenario from TOML text; `origin` names the text in errors, and gives the name if
    /// the text has no `name` key.
    #[staticmethod]
    #[pyo3(signature = (text, origin = "scenario.toml"))]
    fn from_toml(text: &str, origin: &str) -> PyResult<Self> {
        Scenario::from_toml_str(text, origin).map(|inner| Self { inner }).map_err(py_err)
    }

    /// The scenario as TOML (every key written out); `Scenario.from_toml` reads it back.
    fn to_toml(&self) -> PyResult<String> {
        self.inner.to_toml().map_err(py_err)
    }

    /// The scenario as a JSON text (every key, `null` where an optional key is unset).
    fn to_json(&self) -> PyResult<String> {
        serde_json::to_string(&self.inner)
            .map_err(|e| PfclabError::new_err(format!("cannot serialize the scenario: {e}")))
    }

    /// The value at `path` (a key of the scenario file, e.g. ("plant", "J2")): numbers,
    /// strings, lists, and dicts for tables; None for an optional key that is unset. A key
    /// the format does not have is a `KeyError`.
    fn get<'py>(&self, py: Python<'py>, path: Vec<String>) -> PyResult<Bound<'py, PyAny>> {
        let mut v = serde_json::to_value(&self.inner)
            .map_err(|e| PfclabError::new_err(format!("cannot serialize the scenario: {e}")))?;
        for k in &path {
            v = match v {
                serde_json::Value::Object(mut m) => m.remove(k).ok_or_else(|| {
                    pyo3::exceptions::PyKeyError::new_err(format!("the scenario has no key {}", path.join(".")))
                })?,
                _ => return Err(pyo3::exceptions::PyKeyError::new_err(format!("{}: not a table", path.join(".")))),
            };
        }
        json_to_py(py, &v)
    }

    /// The keys of the table at `path` (() for the top level).
    fn keys(&self, path: Vec<String>) -> PyResult<Vec<String>> {
        let mut v = serde_json::to_value(&self.inner)
            .map_err(|e| PfclabError::new_err(format!("cannot serialize the scenario: {e}")))?;
        for k in &path {
            v = v.get(k).cloned().unwrap_or(serde_json::Value::Null);
        }
        match v {
            serde_json::Value::Object(m) => Ok(m.keys().cloned().collect()),
            _ => Err(pyo3::exceptions::PyKeyError::new_err(format!("{}: not a table", path.join(".")))),
        }
    }

    /// Sets the value at `path` (None unsets an optional key). The scenario is checked as a
    /// file with that value would be; on an error (`ValueError`, naming the key) it is left
    /// unchanged.
    fn set(&mut self, path: Vec<String>, value: &Bound<'_, PyAny>) -> PyResult<()> {
        let Some((last, parents)) = path.split_last() else {
            return Err(PyValueError::new_err("give the key to set"));
        };
        let key = path.join(".");
        let mut t = self.table()?;
        let slot = table_at(&mut t, parents, true)?;
        if value.is_none() {
            slot.remove(last);
        } else {
            slot.insert(last.clone(), py_to_toml(&key, value)?);
        }
        self.inner = Self::from_table(t, &key)?;
        Ok(())
    }

    /// Unsets an optional key (its default applies), checked as `set` is.
    fn unset(&mut self, path: Vec<String>) -> PyResult<()> {
        let Some((last, parents)) = path.split_last() else {
            return Err(PyValueError::new_err("give the key to unset"));
        };
        let key = path.join(".");
        let mut t = self.table()?;
        table_at(&mut t, parents, true)?.remove(last);
        self.inner = Self::from_table(t, &key)?;
        Ok(())
    }

    /// Applies several changes at once, as a nested dict ({"plant": {"J2": 1800.0}, …}):
    /// checked together, so that keys that depend on each other can change together.
    fn update(&mut self, changes: &Bound<'_, PyDict>) -> PyResult<()> {
        let mut t = self.table()?;
        merge(&mut t, changes, "")?;
        self.inner = Self::from_table(t, "")?;
        Ok(())
    }

    /// An independent copy.
    fn copy(&self) -> Self {
        self.clone()
    }

    fn __copy__(&self) -> Self {
        self.clone()
    }

    fn __deepcopy__(&self, _memo: &Bound<'_, PyAny>) -> Self {
        self.clone()
    }

    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<(Bound<'py, PyAny>, (String, String))> {
        let f = py.get_type::<Self>().getattr("from_toml")?;
        Ok((f, (self.to_toml()?, format!("{}.toml", self.inner.name))))
    }
}

/// The scenarios on offer (the bundled ones and the files of ./scenarios/), as
/// (name, description) pairs sorted by name: what `pfclab scenarios` lists.
#[pyfunction]
fn scenarios() -> PyResult<Vec<(String, String)>> {
    bundled::catalogue(std::path::Path::new(bundled::LOCAL_DIR))
        .map(|v| v.into_iter().map(|e| (e.name, e.description)).collect())
        .map_err(py_err)
}

// ---------------------------------------------------------------------------------------
// analyze

/// The `n` override as the grid size (a Python int); one below 2 or above the largest grid
/// is refused as the validator refuses it.
fn grid_intervals(n: Option<&Bound<'_, PyAny>>) -> PyResult<Option<usize>> {
    let Some(n) = n else { return Ok(None) };
    if !n.hasattr("__index__")? {
        return Err(PyTypeError::new_err(format!("n must be an int (got {})", n.repr()?)));
    }
    let n = n.call_method0("__index__")?;
    let v: i128 = match n.extract() {
        Ok(v) => v,
        Err(_) if n.lt(0)? => i128::MIN,
        Err(_) => i128::MAX,
    };
    if v < 0 {
        return Err(PyValueError::new_err(format!("plant.n = {n}: needs at least 2 grid intervals")));
    }
    usize::try_from(v).map(Some).map_err(|_| {
        PyValueError::new_err(format!(
            "plant.n = {n}: is larger than {} grid intervals",
            pfclab::scenario::limits::MAX_N
        ))
    })
}

/// The library's analysis of one scenario, kept for `record` and `plant_ss`.
#[pyclass(module = "pfclab._native", frozen)]
struct AnalysisHandle {
    #[cfg_attr(not(feature = "rerun"), allow(dead_code))]
    sc: Scenario,
    an: Arc<pfclab::analysis::Analysis>,
}

#[pymethods]
impl AnalysisHandle {
    /// (A, B, C, D) of the linearized plant (10)-(11) in its velocity realization, as numpy
    /// arrays of shapes (2n+1, 2n+1), (2n+1, 1), (1, 2n+1), (1, 1): input the motor torque u
    /// [N m], output the motor speed φ̇₀ [rad/s]. Its eigenvalues are the analysis's poles.
    #[allow(clippy::type_complexity)]
    fn plant_ss<'py>(
        &self,
        py: Python<'py>,
    ) -> (Bound<'py, PyArray2<f64>>, Bound<'py, PyArray2<f64>>, Bound<'py, PyArray2<f64>>, Bound<'py, PyArray2<f64>>)
    {
        let p = &self.an.core.plant;
        let m = p.a.dim();
        let a = p.a.to_dense();
        let a = Array2::from_shape_fn((m, m), |(i, j)| a[(i, j)]);
        let mut b = Array2::zeros((m, 1));
        let mut c = Array2::zeros((1, m));
        if m > 0 {
            b[(0, 0)] = p.b0;
            c[(0, 0)] = 1.0;
        }
        (a.into_pyarray(py), b.into_pyarray(py), c.into_pyarray(py), Array2::zeros((1, 1)).into_pyarray(py))
    }

    /// Writes the analysis as a Rerun recording (.rrd), as `pfclab analyze --save PATH` does.
    #[pyo3(signature = (path, open_at_end = false))]
    fn record(&self, py: Python<'_>, path: PathBuf, open_at_end: bool) -> PyResult<()> {
        #[cfg(feature = "rerun")]
        {
            let (sc, an) = (self.sc.clone(), self.an.clone());
            compute(py, "recording", move |_| {
                let sink = pfclab::record::Sink::Save(path);
                pfclab::record::record_analysis(&sink, playback(open_at_end), &sc, &an)
            })
        }
        #[cfg(not(feature = "rerun"))]
        {
            let _ = (py, path, open_at_end);
            Err(no_rerun())
        }
    }
}

/// Where the viewer starts: at the end (`open_at_end`, as `--open-at-end`) or the start.
#[cfg(feature = "rerun")]
fn playback(open_at_end: bool) -> pfclab::record::Playback {
    if open_at_end {
        pfclab::record::Playback::AtEnd
    } else {
        pfclab::record::Playback::FromStart
    }
}

#[cfg(not(feature = "rerun"))]
fn no_rerun() -> PyErr {
    PfclabError::new_err(
        "this build of pfclab has no Rerun support (it was built without the `rerun` feature); \
         rebuild it with `pip install ./python` and the default features",
    )
}

/// The linear analysis of one scenario, as `pfclab analyze --json` reports it (the same
/// object), and the handle that `record` and `plant_ss` use. The overrides are those of the
/// command: `n` grid intervals, the linearization slope `kfr` [N m s], or the slope of (4) at
/// the load speed `speed` [rad/s].
#[pyfunction]
#[pyo3(signature = (scenario, n = None, kfr = None, speed = None))]
fn analyze<'py>(
    py: Python<'py>,
    scenario: &PyScenario,
    n: Option<Bound<'py, PyAny>>,
    kfr: Option<f64>,
    speed: Option<f64>,
) -> PyResult<(Bound<'py, PyAny>, AnalysisHandle)> {
    let n = grid_intervals(n.as_ref())?;
    if kfr.is_some() && speed.is_some() {
        return Err(PyValueError::new_err("give kfr or speed, not both (each sets the linearization)"));
    }
    let mut sc = scenario.inner.clone();
    if let Some(k) = kfr {
        sc.design.design_slope = k;
        sc.design.linearize = Linearize::DesignSlope;
    }
    if let Some(w) = speed {
        sc.design.operating_speed = w;
        sc.design.linearize = Linearize::OperatingSpeed;
    }
    if let Some(n) = n {
        sc.plant.n = n;
    }
    let (sc, an, json) = compute(py, "analysis", move |_| {
        sc.validate()?;
        let an = pfclab::analysis::analyze(&sc)?;
        let json = pfclab::report::analysis_json(&sc, &an);
        Ok((sc, an, json))
    })?;
    Ok((json_to_py(py, &json)?, AnalysisHandle { sc, an: Arc::new(an) }))
}

// ---------------------------------------------------------------------------------------
// run

/// The library's results of one scenario's run, kept for `record`.
#[pyclass(module = "pfclab._native", frozen)]
#[cfg_attr(not(feature = "rerun"), allow(dead_code))]
struct RunHandle {
    sc: Scenario,
    cases: Arc<Vec<pfclab::sim::CaseResult>>,
}

#[pymethods]
impl RunHandle {
    /// Writes the run as a Rerun recording (.rrd), as `pfclab run --save PATH` does (the
    /// design's pole–zero map comes from the scenario's analysis core, computed again).
    #[pyo3(signature = (path, open_at_end = false))]
    fn record(&self, py: Python<'_>, path: PathBuf, open_at_end: bool) -> PyResult<()> {
        #[cfg(feature = "rerun")]
        {
            let (sc, cases) = (self.sc.clone(), self.cases.clone());
            compute(py, "recording", move |_| {
                let sink = pfclab::record::Sink::Save(path);
                let core = pfclab::analysis::core(&sc);
                pfclab::record::record_run(&sink, playback(open_at_end), &sc, &cases, &core)
            })
        }
        #[cfg(not(feature = "rerun"))]
        {
            let _ = (py, path, open_at_end);
            Err(no_rerun())
        }
    }
}

/// The sampled signals and the field of one case, as numpy arrays.
fn case_arrays<'py>(py: Python<'py>, sc: &Scenario, c: &pfclab::sim::CaseResult) -> PyResult<Bound<'py, PyDict>> {
    use pfclab::signal::Signal;
    let d = PyDict::new(py);
    let tr = &c.trace;
    d.set_item("t", PyArray1::from_slice(py, &tr.t))?;
    for s in Signal::TRACE {
        d.set_item(s.name(), PyArray1::from_slice(py, tr.signal(s)))?;
    }
    // the field: one row per snapshot (the complete ones), over z from 0 to L
    let cols = tr.field.first().map_or(0, Vec::len);
    let rows: Vec<usize> = (0..tr.field.len().min(tr.field_t.len())).filter(|&j| tr.field[j].len() == cols).collect();
    let flat: Vec<f64> = rows.iter().flat_map(|&j| tr.field[j].iter().copied()).collect();
    let field = Array2::from_shape_vec((rows.len(), cols), flat)
        .map_err(|e| PfclabError::new_err(format!("the field's frames do not fit together: {e}")))?;
    let dz = if cols > 1 { sc.plant.l / (cols - 1) as f64 } else { 0.0 };
    let z: Vec<f64> = (0..cols).map(|i| i as f64 * dz).collect();
    let ft: Vec<f64> = rows.iter().map(|&j| tr.field_t[j]).collect();
    d.set_item("field", field.into_pyarray(py))?;
    d.set_item("field_z", PyArray1::from_vec(py, z))?;
    d.set_item("field_t", PyArray1::from_vec(py, ft))?;
    Ok(d)
}

/// The nonlinear closed loop of one scenario, as `pfclab run --json` reports it (the same
/// object), the signals and field of each case as numpy arrays, and the handle that `record`
/// uses. The overrides are those of the command: `t_end` [s], `rtol`, `atol` [rad/s], `n`.
#[pyfunction]
#[pyo3(signature = (scenario, t_end = None, rtol = None, atol = None, n = None))]
fn run<'py>(
    py: Python<'py>,
    scenario: &PyScenario,
    t_end: Option<f64>,
    rtol: Option<f64>,
    atol: Option<f64>,
    n: Option<Bound<'py, PyAny>>,
) -> PyResult<(Bound<'py, PyAny>, Vec<Bound<'py, PyDict>>, RunHandle)> {
    let n = grid_intervals(n.as_ref())?;
    let mut sc = scenario.inner.clone();
    if let Some(v) = rtol {
        sc.sim.rtol = v;
    }
    if let Some(v) = atol {
        sc.sim.atol = v;
    }
    if let Some(v) = n {
        sc.plant.n = v;
    }
    if let Some(v) = t_end {
        sc.sim.t_end = v;
    }
    let (sc, cases, json) = compute(py, "simulation", move |cancel| {
        sc.validate()?;
        let cases = pfclab::sim::run_scenario_cancellable(&sc, cancel)?;
        let json = pfclab::report::run_json(&sc, &cases);
        Ok((sc, cases, json))
    })?;
    let arrays = cases.iter().map(|c| case_arrays(py, &sc, c)).collect::<PyResult<Vec<_>>>()?;
    Ok((json_to_py(py, &json)?, arrays, RunHandle { sc, cases: Arc::new(cases) }))
}

// ---------------------------------------------------------------------------------------
// atlas

/// A robustness study, as `pfclab atlas` computes it: a full grid (`grid`: (name, from, to,
/// count) per axis, factors on the scenario's value) or a sampled design (`sample`: "sobol:N"
/// or "lhs:N", with `params`: (name, from, to) per parameter, and `seed`). Returns the CSV
/// of `pfclab atlas --csv` (one row per design and point), the JSON Lines of `--out`, and
/// the summary it prints.
#[pyfunction]
#[pyo3(signature = (scenario, grid = None, sample = None, params = None, seed = 0, jobs = None))]
fn atlas(
    py: Python<'_>,
    scenario: &PyScenario,
    grid: Option<Vec<(String, f64, f64, i64)>>,
    sample: Option<String>,
    params: Option<Vec<(String, f64, f64)>>,
    seed: u64,
    jobs: Option<usize>,
) -> PyResult<(String, String, String)> {
    use pfclab::atlas::{self, Axis, Sampling};
    let sc = scenario.inner.clone();
    sc.validate().map_err(py_err)?;
    let (sampling, axes) = match (grid, sample) {
        (Some(_), Some(_)) => return Err(PyValueError::new_err("atlas: give grid or sample, not both")),
        (None, None) => {
            return Err(PyValueError::new_err(format!(
                "atlas: give 1 to {} grid axes, or a sampled design (sample=\"sobol:N\" or \"lhs:N\" with params)",
                atlas::MAX_AXES
            )))
        }
        (Some(g), None) => {
            if params.is_some() {
                return Err(PyValueError::new_err("atlas: params are the ranges of a sampled design; a grid has none"));
            }
            if g.is_empty() || g.len() > atlas::MAX_AXES {
                return Err(PyValueError::new_err(format!(
                    "atlas: give 1 to {} grid axes (got {})",
                    atlas::MAX_AXES,
                    g.len()
                )));
            }
            let axes = g
                .iter()
                .map(|(name, from, to, count)| Axis::parse(&format!("{name}={from}:{to}:{count}"), &sc))
                .collect::<Result<Vec<_>>>()
                .map_err(py_err)?;
            (Sampling::Grid, axes)
        }
        (None, Some(s)) => {
            let p = params.unwrap_or_default();
            if p.is_empty() {
                return Err(PyValueError::new_err(
                    "atlas: a sampled design needs params: (name, from, to) for each parameter",
                ));
            }
            let axes = p
                .iter()
                .map(|(name, from, to)| Axis::parse_range(&format!("{name}={from}:{to}"), &sc))
                .collect::<Result<Vec<_>>>()
                .map_err(py_err)?;
            (Sampling::parse(&s, seed).map_err(py_err)?, axes)
        }
    };
    let spec = atlas::AtlasSpec { sampling, axes, shard: None, compare: vec![], jobs };
    atlas::check_design(&spec.sampling, &spec.axes).map_err(py_err)?;
    compute(py, "atlas", move |cancel| {
        let a = atlas::compute_cancellable(&sc, &spec, &|| {}, cancel)?;
        Ok((atlas::csv(&a), atlas::to_jsonl(&a)?, atlas::summary_text(&a)))
    })
}

/// Whether this build can write recordings (`record`).
#[pyfunction]
fn has_rerun() -> bool {
    cfg!(feature = "rerun")
}

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("PfclabError", m.py().get_type::<PfclabError>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("VERDICTS", pfclab::sim::verdict::Verdict::ALL.map(|v| v.word()).to_vec())?;
    m.add_class::<PyScenario>()?;
    m.add_class::<AnalysisHandle>()?;
    m.add_class::<RunHandle>()?;
    m.add_function(wrap_pyfunction!(scenarios, m)?)?;
    m.add_function(wrap_pyfunction!(analyze, m)?)?;
    m.add_function(wrap_pyfunction!(run, m)?)?;
    m.add_function(wrap_pyfunction!(atlas, m)?)?;
    m.add_function(wrap_pyfunction!(has_rerun, m)?)?;
    Ok(())
}
