//! Python bindings: the engine in-process for the `scenegrammar` Python
//! package and distributed workers. Numpy arrays come in, JSON documents go out, and one
//! adapter ([`to_py_err`]) turns engine errors into Python exceptions.

use std::path::{Path, PathBuf};
use std::sync::{Mutex, PoisonError};

use numpy::PyReadonlyArray2;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{IntoPyDict, PyList};

use scenegrammar::batch::attempt::{self, Attempt, WorkerSummary};
use scenegrammar::batch::Item;
use scenegrammar::grammar::{file, Grammar, GrammarError, LearnOptions};
use scenegrammar::interchange::leaves::{self, LeafWire, LeavesFile, NodeWire, SourceWire};
use scenegrammar::interchange::{hierarchy, InterchangeError};
use scenegrammar::job::{self, GrammarSource, JobError, Method, ParseJob};
use scenegrammar::limits::Limits;
use scenegrammar::pipeline::{self, ConvertError, Opened, SceneIo};
use scenegrammar::scene::Scene;

fn to_py_err(e: impl std::fmt::Display, bad_input: bool) -> PyErr {
    if bad_input {
        PyValueError::new_err(e.to_string())
    } else {
        PyRuntimeError::new_err(e.to_string())
    }
}

/// Whether the engine's error is the caller's (a grammar that cannot be read or chosen).
fn is_bad_input(e: &JobError) -> bool {
    matches!(e, JobError::BadGrammarChoice(_) | JobError::Grammar(_))
}

fn job_err(e: JobError) -> PyErr {
    let bad_input = is_bad_input(&e);
    to_py_err(e, bad_input)
}

/// One scene handed over from Python, as `engine._scene_arrays` builds it from a leaves
/// document. `points[i]` is leaf i's (N, 3) float64 world points in metres, Z up;
/// `triangles[i]` its (T, 3) uint32 vertex indices; `areas`, when given, the bridge's
/// areas (so the in-process engine reads exactly what the command line reads from a
/// leaves file, and batch outputs are byte-identical).
#[derive(FromPyObject)]
#[pyo3(from_item_all)]
struct SceneArrays<'py> {
    scene_id: String,
    leaf_ids: Vec<String>,
    points: Vec<PyReadonlyArray2<'py, f64>>,
    triangles: Vec<PyReadonlyArray2<'py, u32>>,
    truth_json: Option<String>,
    source_path: Option<String>,
    meters_per_unit: f64,
    up_axis: String,
    time_code: Option<f64>,
    areas: Option<Vec<f64>>,
}

impl SceneArrays<'_> {
    /// The engine's scene (copies the arrays: call with the GIL held).
    fn scene(self) -> PyResult<Scene> {
        let n = self.leaf_ids.len();
        if self.points.len() != n || self.triangles.len() != n {
            return Err(PyValueError::new_err(format!(
                "{}: leaf_ids, points and triangles must have the same length",
                self.scene_id
            )));
        }
        if self.areas.as_ref().is_some_and(|a| a.len() != n) {
            return Err(PyValueError::new_err(format!("{}: areas must have one value per leaf", self.scene_id)));
        }
        let mut wire_leaves = Vec::with_capacity(n);
        for ((id, p), t) in self.leaf_ids.into_iter().zip(&self.points).zip(&self.triangles) {
            let (p, t) = (p.as_array(), t.as_array());
            if p.ncols() != 3 || t.ncols() != 3 {
                return Err(PyValueError::new_err(format!("leaf {id:?}: points and triangles must have 3 columns")));
            }
            wire_leaves.push(LeafWire {
                id,
                prim_path: None,
                instance_index: None,
                points: p.iter().copied().collect(),
                triangles: t.iter().map(|&i| u64::from(i)).collect(),
                area_m2: 0.0,
            });
        }
        let truth: Option<NodeWire> = match self.truth_json {
            Some(text) => {
                Some(serde_json::from_str(&text).map_err(|e| to_py_err(format!("{}: truth_json: {e}", self.scene_id), true))?)
            }
            None => None,
        };
        let file = LeavesFile {
            format: leaves::FORMAT.into(),
            scene_id: self.scene_id,
            source: SourceWire {
                path: self.source_path,
                meters_per_unit: self.meters_per_unit,
                up_axis: self.up_axis,
                time_code: self.time_code,
            },
            leaves: wire_leaves,
            truth,
        };
        let mut scene = leaves::from_wire(Path::new("<arrays>"), file).map_err(|e: InterchangeError| to_py_err(e, true))?;
        for (i, leaf) in scene.leaves.iter_mut().enumerate() {
            leaf.area_m2 = self.areas.as_ref().map_or_else(|| leaf.mesh.area_m2(), |a| a[i]);
        }
        Ok(scene)
    }
}

/// The grammars of `source`, loaded once per process: a Dask worker or a DCC session
/// parses file after file with the same grammar, and clones share the layout tables a
/// parse tabulates. A grammar file is loaded again when its size or modification time
/// changes.
fn loaded(source: &GrammarSource) -> Result<Vec<Grammar>, JobError> {
    type Stamp = Option<(std::time::SystemTime, u64)>;
    static CACHE: Mutex<Vec<(GrammarSource, Stamp, Vec<Grammar>)>> = Mutex::new(Vec::new());
    let stamp: Stamp = match source {
        GrammarSource::File(p) => std::fs::metadata(p).ok().and_then(|m| Some((m.modified().ok()?, m.len()))),
        _ => None,
    };
    let mut cache = CACHE.lock().unwrap_or_else(PoisonError::into_inner);
    if let Some((_, _, g)) = cache.iter().find(|(s, st, _)| s == source && *st == stamp) {
        return Ok(g.clone());
    }
    let grammars = job::load_grammar(source)?;
    cache.retain(|(s, _, _)| s != source);
    cache.push((source.clone(), stamp, grammars.clone()));
    Ok(grammars)
}

fn grammar_source(grammar: Option<PathBuf>, scene_type: Option<String>) -> GrammarSource {
    match (grammar, scene_type) {
        (Some(path), _) => GrammarSource::File(path),
        (None, Some(t)) => GrammarSource::SceneType(t),
        (None, None) => GrammarSource::Auto,
    }
}

/// A parse job of the Python API's arguments, checked.
fn job_of(grammar: Option<PathBuf>, scene_type: Option<String>, method: &str, min_confidence: Option<f64>) -> PyResult<ParseJob> {
    let method = Method::from_name(method).ok_or_else(|| PyValueError::new_err(format!("unknown method {method:?}")))?;
    if let Some(p) = min_confidence.filter(|p| !(0.0..=1.0).contains(p)) {
        return Err(PyValueError::new_err(format!("min_confidence {p} is not a probability in [0, 1]")));
    }
    Ok(ParseJob { grammar: grammar_source(grammar, scene_type), method, min_confidence, ..ParseJob::default() })
}

/// Parses one scene; returns the hierarchy document as JSON text. Nodes less confident
/// than `min_confidence` are written `unknown`.
#[pyfunction]
#[pyo3(signature = (scene, *, grammar=None, scene_type=None, method="hierarchical", min_confidence=None))]
fn parse(
    py: Python<'_>,
    scene: SceneArrays<'_>,
    grammar: Option<PathBuf>,
    scene_type: Option<String>,
    method: &str,
    min_confidence: Option<f64>,
) -> PyResult<String> {
    let job = job_of(grammar, scene_type, method, min_confidence)?;
    let scene = scene.scene()?;
    py.detach(move || {
        let grammars = loaded(&job.grammar).map_err(job_err)?;
        let parsed = job::run_rooms(&job, grammars, &scene).map_err(job_err)?;
        let h = job::wire::rooms_to_wire(&parsed, &scene, job.method.name(), None);
        serde_json::to_string(&h).map_err(|e| to_py_err(e, false))
    })
}

/// usd-core in this Python process as a conversion's [`SceneIo`]: the bridge package's
/// `export_stage` and `author_stage`, the leaves document kept between them so the stage's
/// meshes are read once.
struct InProcess;

impl SceneIo for InProcess {
    type Read = Py<PyAny>;

    /// `export_stage` stops at the first prim past a cap, as the bridge process does.
    fn read(&self, input: &Path, limits: &Limits) -> Result<Opened<Py<PyAny>>, ConvertError> {
        Python::attach(|py| {
            let cap = |n: usize| (n != usize::MAX).then_some(n);
            let caps = py.import("scenegrammar.bridge.export")?.getattr("Limits")?.call(
                (),
                Some(
                    &[
                        ("meshes", cap(limits.max_meshes)),
                        ("triangles", cap(limits.max_triangles)),
                        ("instances", cap(limits.max_instances)),
                        ("depth", cap(limits.max_depth)),
                    ]
                    .into_py_dict(py)?,
                ),
            )?;
            let kwargs = pyo3::types::PyDict::new(py);
            kwargs.set_item("truth_optional", true)?;
            kwargs.set_item("limits", caps)?;
            let doc = py.import("scenegrammar.bridge")?.getattr("export_stage")?.call((input,), Some(&kwargs))?;
            let arrays = py.import("scenegrammar.engine")?.getattr("_scene_arrays")?.call1((&doc,))?;
            let scene = arrays.extract::<SceneArrays<'_>>()?.scene()?;
            Ok(Opened { scene, stage: Some(input.to_path_buf()), depends_on: Vec::new(), read: doc.unbind() })
        })
        .map_err(|e: PyErr| ConvertError::io(e))
    }

    fn author(
        &self,
        stage: &Path,
        doc: &Py<PyAny>,
        hierarchy: &hierarchy::HierarchyFile,
        output: &Path,
        self_contained: bool,
    ) -> Result<(), ConvertError> {
        let text = serde_json::to_string(hierarchy).map_err(ConvertError::io)?;
        Python::attach(|py| {
            let h = py.import("json")?.getattr("loads")?.call1((text,))?;
            let kwargs = pyo3::types::PyDict::new(py);
            kwargs.set_item("leaves_doc", doc.bind(py))?;
            kwargs.set_item("self_contained", self_contained)?;
            py.import("scenegrammar.bridge")?.getattr("author_stage")?.call((stage, h, output), Some(&kwargs))?;
            Ok(())
        })
        .map_err(|e: PyErr| ConvertError::io(e))
    }
}

/// As `parse`: the parse's memory is accounted, the stage's counts are not capped.
fn uncapped(job: ParseJob) -> ParseJob {
    let n = usize::MAX;
    ParseJob { limits: Limits { max_meshes: n, max_triangles: n, max_instances: n, max_depth: n, ..job.limits }, ..job }
}

/// A conversion's error as Python's: what the bridge raised as it was raised.
fn convert_err(e: ConvertError) -> PyErr {
    match e {
        ConvertError::Io(e) => match e.downcast::<PyErr>() {
            Ok(original) => *original,
            Err(other) => to_py_err(other, false),
        },
        ConvertError::Engine { ref error, .. } => {
            let bad_input = is_bad_input(error);
            to_py_err(e, bad_input)
        }
        ConvertError::Temp(_) => to_py_err(e, false),
        ConvertError::Guard(_) | ConvertError::OverLimit { .. } | ConvertError::NoStage(_) | ConvertError::Write(_) => {
            to_py_err(e, true)
        }
    }
}

/// [`pipeline::convert`] with usd-core in this process and the job's grammars as loaded
/// once ([`loaded`]); a grammar that cannot be loaded is this file's failure.
fn convert_in_process(
    input: &Path,
    output: &Path,
    job: &ParseJob,
    self_contained: bool,
) -> Result<pipeline::Converted, ConvertError> {
    let grammars = loaded(&job.grammar).map_err(|error| ConvertError::Engine { path: input.display().to_string(), error })?;
    pipeline::convert(input, output, job, grammars, &InProcess, pipeline::Options { self_contained, timing: false })
}

/// An item of a batch plan, as the Dask runner hands it back.
fn plan_item(json: &str) -> PyResult<Item> {
    serde_json::from_str(json).map_err(|e| to_py_err(format!("not a plan item: {e}"), true))
}

/// Converts the stage `input` to the labeled stage `output` (as a batch worker does, in
/// this process); returns `{"hierarchy", "depends_on", "phases"}` as JSON text. The
/// bridge's exceptions come back as they were raised.
#[pyfunction]
#[pyo3(signature = (input, output, *, grammar=None, scene_type=None, method="hierarchical", min_confidence=None,
                    self_contained=false))]
#[allow(clippy::too_many_arguments)]
fn convert(
    py: Python<'_>,
    input: PathBuf,
    output: PathBuf,
    grammar: Option<PathBuf>,
    scene_type: Option<String>,
    method: &str,
    min_confidence: Option<f64>,
    self_contained: bool,
) -> PyResult<String> {
    let job = uncapped(job_of(grammar, scene_type, method, min_confidence)?);
    py.detach(move || {
        let c = convert_in_process(&input, &output, &job, self_contained).map_err(convert_err)?;
        let doc = serde_json::json!({"hierarchy": c.hierarchy, "depends_on": c.depends_on, "phases": c.phases});
        serde_json::to_string(&doc).map_err(|e| to_py_err(e, false))
    })
}

/// Converts one planned file of a batch (an item of `scenegrammar batch --dry-run
/// --json`) in this process, as a local worker does, and returns its report record as JSON
/// text. Never raises for a bad file: the error is in the record. `warnings` is the list
/// the bridge collected this file's warnings in, read when the file is done.
///
/// `self_contained`, `min_confidence` and `limits_json` (the plan's `limits`) are the
/// batch's options; the stage's counts are checked once it is read.
#[pyfunction]
#[pyo3(signature = (item_json, *, grammar=None, scene_type=None, method="hierarchical", timeout_secs=600.0,
                    warnings=None, self_contained=false, min_confidence=None, limits_json=None))]
#[allow(clippy::too_many_arguments)]
fn convert_planned(
    py: Python<'_>,
    item_json: &str,
    grammar: Option<PathBuf>,
    scene_type: Option<String>,
    method: &str,
    timeout_secs: f64,
    warnings: Option<Py<PyList>>,
    self_contained: bool,
    min_confidence: Option<f64>,
    limits_json: Option<&str>,
) -> PyResult<String> {
    let item = plan_item(item_json)?;
    let job = job_of(grammar, scene_type, method, min_confidence)?;
    let job = match limits_json {
        Some(text) => {
            let limits = serde_json::from_str(text).map_err(|e| to_py_err(format!("not a plan's limits: {e}"), true))?;
            ParseJob { limits, ..job }
        }
        None => uncapped(job),
    };
    let record = py.detach(move || {
        let attempt = match Attempt::begin(&item, "dask") {
            Ok(a) => a,
            Err(record) => return *record,
        };
        let converted = convert_in_process(&item.input, &item.output, &job, self_contained);
        let warnings: Vec<String> =
            warnings.map(|w| Python::attach(|py| w.bind(py).extract().unwrap_or_default())).unwrap_or_default();
        let peak = peak_resident_bytes();
        match converted {
            Ok(_) if attempt.seconds() > timeout_secs => {
                // A failed file leaves no output; this one is the attempt's own.
                let _ = std::fs::remove_file(&item.output);
                attempt.failed(
                    format!(
                        "{}: took {:.0} s, over the per-file limit of {timeout_secs:.0} s (--timeout)",
                        item.input.display(),
                        attempt.seconds()
                    ),
                    peak,
                    warnings,
                )
            }
            Ok(c) => attempt.done(WorkerSummary::of(c), peak, warnings),
            Err(e) => attempt.failed(failure_message(e, &item.input), peak, warnings),
        }
    });
    serde_json::to_string(&record).map_err(|e| to_py_err(e, false))
}

/// The report record of a planned file that failed without an attempt (refused by the
/// plan, or its Dask task lost with its worker), as JSON text.
#[pyfunction]
fn failed_record(item_json: &str, error: String) -> PyResult<String> {
    let item = plan_item(item_json)?;
    serde_json::to_string(&attempt::failure(&item, "dask", error)).map_err(|e| to_py_err(e, false))
}

/// A failed conversion's record message, naming the file: the bridge's own, the engine's,
/// or an unexpected exception's type and text.
fn failure_message(e: ConvertError, input: &Path) -> String {
    let ConvertError::Io(e) = e else { return e.to_string() };
    let e = match e.downcast::<PyErr>() {
        Ok(e) => *e,
        Err(other) => return format!("{}: {other}", input.display()),
    };
    Python::attach(|py| {
        let bridge_error = py.import("scenegrammar.bridge").and_then(|m| m.getattr("BridgeError"));
        if bridge_error.is_ok_and(|cls| e.matches(py, cls).unwrap_or(false)) {
            return e.value(py).to_string();
        }
        if e.is_instance_of::<PyValueError>(py) || e.is_instance_of::<PyRuntimeError>(py) {
            return format!("{}: {}", input.display(), e.value(py));
        }
        let kind = e.get_type(py).name().map_or_else(|_| "?".to_owned(), |n| n.to_string());
        format!("{}: internal error ({kind}): {}", input.display(), scenegrammar::message::one_line(&e.value(py).to_string()))
    })
}

/// This process's peak resident set so far (Linux reports `ru_maxrss` in KiB).
fn peak_resident_bytes() -> Option<u64> {
    // SAFETY: getrusage only writes the struct it is given.
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    (unsafe { libc::getrusage(libc::RUSAGE_SELF, &mut usage) } == 0).then(|| (usage.ru_maxrss.max(0) as u64) * 1024)
}

/// Learns a grammar from annotated scenes (as `scenegrammar train`, default learning
/// constants, confidence calibrated unless `calibrate` is false); returns the grammar file
/// as JSON text, and writes it to `output` (atomically) when given.
#[pyfunction]
#[pyo3(signature = (scenes, *, output=None, scene_type=None, flat=false, calibrate=true))]
fn train(
    py: Python<'_>,
    scenes: Vec<SceneArrays<'_>>,
    output: Option<PathBuf>,
    scene_type: Option<String>,
    flat: bool,
    calibrate: bool,
) -> PyResult<String> {
    let scenes: Vec<Scene> = scenes.into_iter().map(SceneArrays::scene).collect::<PyResult<_>>()?;
    // Every grammar error is the caller's: the scenes, their labels or the output path.
    let bad = |e: GrammarError| to_py_err(e, true);
    py.detach(move || {
        let g = job::train(&scenes, scene_type.as_deref(), flat, &LearnOptions::default(), calibrate).map_err(bad)?;
        if let Some(path) = &output {
            file::save(&g, path).map_err(bad)?;
        }
        serde_json::to_string(&file::to_wire(&g)).map_err(|e| to_py_err(e, false))
    })
}

/// The energy of a scene's hierarchy, term by term (as `scenegrammar energy --json`): its
/// annotation, or `hierarchy_json` (a hierarchy document, as `parse` returns). Returns a
/// hierarchy document of method `truth` as JSON text.
#[pyfunction]
#[pyo3(signature = (scene, *, grammar=None, scene_type=None, hierarchy_json=None))]
fn energy(
    py: Python<'_>,
    scene: SceneArrays<'_>,
    grammar: Option<PathBuf>,
    scene_type: Option<String>,
    hierarchy_json: Option<String>,
) -> PyResult<String> {
    let scene = scene.scene()?;
    py.detach(move || {
        let source = grammar_source(grammar, scene_type);
        if source == GrammarSource::Auto {
            return Err(PyValueError::new_err("energy scores under one grammar: give grammar or scene_type"));
        }
        let g = loaded(&source).map_err(job_err)?.remove(0);
        let name = Path::new("<hierarchy>");
        let tree = match hierarchy_json {
            Some(text) => {
                let h = hierarchy::parse_str(&text, name).map_err(|e| to_py_err(e, true))?;
                let root = hierarchy::to_truth(&h.root);
                leaves::tree_from_wire(name, &root, "root", &leaves::id_index(&scene), scene.leaves.len())
                    .map_err(|e| to_py_err(e, true))?
            }
            None => scene
                .truth
                .clone()
                .ok_or_else(|| PyValueError::new_err(format!("{}: has no annotated hierarchy; give hierarchy_json", scene.id)))?,
        };
        let p = job::score_hierarchy(&g, &scene, &tree).map_err(|e| to_py_err(format!("{}: {e}", scene.id), true))?;
        serde_json::to_string(&job::wire::to_wire(&g, &scene, &p, "truth", None)).map_err(|e| to_py_err(e, false))
    })
}

/// The engine's version.
#[pyfunction]
fn version() -> &'static str {
    scenegrammar::VERSION
}

/// Scene types with an embedded default grammar.
#[pyfunction]
fn scene_types() -> Vec<&'static str> {
    scenegrammar::defaults::scene_types()
}

#[pymodule]
fn _engine(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(parse, m)?)?;
    m.add_function(wrap_pyfunction!(convert, m)?)?;
    m.add_function(wrap_pyfunction!(convert_planned, m)?)?;
    m.add_function(wrap_pyfunction!(failed_record, m)?)?;
    m.add_function(wrap_pyfunction!(train, m)?)?;
    m.add_function(wrap_pyfunction!(energy, m)?)?;
    m.add_function(wrap_pyfunction!(version, m)?)?;
    m.add_function(wrap_pyfunction!(scene_types, m)?)?;
    Ok(())
}
