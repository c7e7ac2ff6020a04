//! Python bindings (feature `python`): the engine in-process for the `scenegrammar` Python
//! package and distributed workers. Numpy arrays come in, JSON documents go out, and one
//! adapter ([`to_py_err`]) turns engine errors into Python exceptions.

use std::path::{Path, PathBuf};

use numpy::PyReadonlyArray2;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;

use crate::grammar::TermMask;
use crate::interchange::leaves::{self, LeafWire, LeavesFile, NodeWire, SourceWire};
use crate::interchange::{hierarchy, InterchangeError};
use crate::job::{self, GrammarSource, JobError, Method, ParseJob};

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

/// Parses one scene given as arrays; returns the hierarchy document as JSON text.
/// `points[i]` is leaf i's (N, 3) float64 world points in metres, Z up; `triangles[i]`
/// its (T, 3) uint32 vertex indices.
#[pyfunction]
#[pyo3(signature = (*, scene_id, leaf_ids, points, triangles, grammar=None, scene_type=None, method="hierarchical", truth_json=None, source_path=None, meters_per_unit=1.0, up_axis="Z", time_code=None, areas=None))]
#[allow(clippy::too_many_arguments)]
fn parse(
    py: Python<'_>,
    scene_id: String,
    leaf_ids: Vec<String>,
    points: Vec<PyReadonlyArray2<'_, f64>>,
    triangles: Vec<PyReadonlyArray2<'_, u32>>,
    grammar: Option<PathBuf>,
    scene_type: Option<String>,
    method: &str,
    truth_json: Option<String>,
    source_path: Option<String>,
    meters_per_unit: f64,
    up_axis: &str,
    time_code: Option<f64>,
    areas: Option<Vec<f64>>,
) -> PyResult<String> {
    if leaf_ids.len() != points.len() || leaf_ids.len() != triangles.len() {
        return Err(PyValueError::new_err("leaf_ids, points and triangles must have the same length"));
    }
    let mut wire_leaves = Vec::with_capacity(leaf_ids.len());
    for ((id, p), t) in leaf_ids.into_iter().zip(&points).zip(&triangles) {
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
    let truth: Option<NodeWire> = match truth_json {
        Some(text) => Some(serde_json::from_str(&text).map_err(|e| to_py_err(format!("truth_json: {e}"), true))?),
        None => None,
    };
    let method = Method::from_name(method).ok_or_else(|| PyValueError::new_err(format!("unknown method {method:?}")))?;
    let job = ParseJob {
        grammar: match (grammar, scene_type) {
            (Some(path), _) => GrammarSource::File(path),
            (None, Some(t)) => GrammarSource::SceneType(t),
            (None, None) => GrammarSource::Auto,
        },
        method,
        terms: TermMask::default(),
        ..ParseJob::default()
    };
    if areas.as_ref().is_some_and(|a| a.len() != wire_leaves.len()) {
        return Err(PyValueError::new_err("areas must have one value per leaf"));
    }
    let up_axis = up_axis.to_owned();
    py.detach(move || {
        let file = LeavesFile {
            format: leaves::FORMAT.into(),
            scene_id,
            source: SourceWire { path: source_path, meters_per_unit, up_axis, time_code },
            leaves: wire_leaves,
            truth,
        };
        let name = Path::new("<arrays>");
        let mut scene = leaves::from_wire(name, file).map_err(|e: InterchangeError| to_py_err(e, true))?;
        // The bridge's areas when given, so the in-process parse is the one the command
        // line makes from the leaves file (byte-identical batch outputs).
        for (i, leaf) in scene.leaves.iter_mut().enumerate() {
            leaf.area_m2 = areas.as_ref().map_or_else(|| leaf.mesh.area_m2(), |a| a[i]);
        }
        let (g, p) = job::run(&job, &scene).map_err(job_err)?;
        let h = hierarchy::to_wire(&g, &scene, &p, job.method.name(), None);
        serde_json::to_string(&h).map_err(|e| to_py_err(e, false))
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
    m.add_function(wrap_pyfunction!(version, m)?)?;
    m.add_function(wrap_pyfunction!(scene_types, m)?)?;
    Ok(())
}
