//! Python bindings (feature `python`): the engine in-process for the `scenegrammar` Python
//! package and distributed workers. Numpy arrays come in, JSON documents go out, and one
//! adapter ([`to_py_err`]) turns engine errors into Python exceptions.

use std::path::{Path, PathBuf};

use numpy::PyReadonlyArray2;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;

use crate::grammar::{file, GrammarError, LearnOptions};
use crate::interchange::leaves::{self, LeafWire, LeavesFile, NodeWire, SourceWire};
use crate::interchange::{hierarchy, InterchangeError};
use crate::job::{self, GrammarSource, JobError, Method, ParseJob};
use crate::scene::Scene;

fn to_py_err(e: impl std::fmt::Display, bad_input: bool) -> PyErr {
    if bad_input {
        PyValueError::new_err(e.to_string())
    } else {
        PyRuntimeError::new_err(e.to_string())
    }
}

fn job_err(e: JobError) -> PyErr {
    let bad_input = matches!(e, JobError::BadGrammarChoice(_) | JobError::Grammar(_));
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

fn grammar_source(grammar: Option<PathBuf>, scene_type: Option<String>) -> GrammarSource {
    match (grammar, scene_type) {
        (Some(path), _) => GrammarSource::File(path),
        (None, Some(t)) => GrammarSource::SceneType(t),
        (None, None) => GrammarSource::Auto,
    }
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
    let method = Method::from_name(method).ok_or_else(|| PyValueError::new_err(format!("unknown method {method:?}")))?;
    if let Some(p) = min_confidence.filter(|p| !(0.0..=1.0).contains(p)) {
        return Err(PyValueError::new_err(format!("min_confidence {p} is not a probability in [0, 1]")));
    }
    let job = ParseJob { grammar: grammar_source(grammar, scene_type), method, min_confidence, ..ParseJob::default() };
    let scene = scene.scene()?;
    py.detach(move || {
        let grammars = job::load_grammar(&job.grammar).map_err(job_err)?;
        let parsed = job::run_rooms(&job, grammars, &scene).map_err(job_err)?;
        let h = hierarchy::rooms_to_wire(&parsed, &scene, job.method.name(), None);
        serde_json::to_string(&h).map_err(|e| to_py_err(e, false))
    })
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
        let g = job::load_grammar(&source).map_err(job_err)?.remove(0);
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
        serde_json::to_string(&hierarchy::to_wire(&g, &scene, &p, "truth", None)).map_err(|e| to_py_err(e, false))
    })
}

/// The engine's version.
#[pyfunction]
fn version() -> &'static str {
    crate::VERSION
}

/// Scene types with an embedded default grammar.
#[pyfunction]
fn scene_types() -> Vec<&'static str> {
    crate::defaults::scene_types()
}

#[pymodule]
fn _engine(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(parse, m)?)?;
    m.add_function(wrap_pyfunction!(train, m)?)?;
    m.add_function(wrap_pyfunction!(energy, m)?)?;
    m.add_function(wrap_pyfunction!(version, m)?)?;
    m.add_function(wrap_pyfunction!(scene_types, m)?)?;
    Ok(())
}
