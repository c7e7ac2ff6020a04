//! The leaves file (`schemas/leaves.schema.json`): a scene's leaves and, optionally, its
//! true hierarchy.

use std::collections::{HashMap, HashSet};
use std::path::Path;

use glam::DVec3;
use serde::{Deserialize, Serialize};

use super::{read_json, InterchangeError};
use crate::mesh::TriMesh;
use crate::scene::{Content, Leaf, Node, Scene, Source};

/// The `format` value this build reads and writes.
pub const FORMAT: &str = "scenegrammar.leaves/1";

/// Wire form of a leaves file.
#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LeavesFile {
    /// Always [`FORMAT`].
    pub format: String,
    /// Scene id.
    pub scene_id: String,
    /// Frame conversion record.
    pub source: SourceWire,
    /// The leaves.
    pub leaves: Vec<LeafWire>,
    /// True hierarchy, if annotated.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub truth: Option<NodeWire>,
}

impl super::Versioned for LeavesFile {
    fn format(&self) -> &str {
        &self.format
    }
}

/// Wire form of [`Source`].
#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SourceWire {
    /// Stage path.
    pub path: Option<String>,
    /// Stage metersPerUnit.
    pub meters_per_unit: f64,
    /// Stage upAxis.
    pub up_axis: String,
    /// Time code read.
    #[serde(default)]
    pub time_code: Option<f64>,
}

/// Wire form of one leaf.
#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LeafWire {
    /// Leaf id.
    pub id: String,
    /// Source prim.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub prim_path: Option<String>,
    /// Point-instance index.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub instance_index: Option<u64>,
    /// Flat x, y, z triples (read as a list or packed: [`super::packed`]).
    #[serde(deserialize_with = "super::packed::array")]
    pub points: Vec<f64>,
    /// Flat index triples (read as a list or packed as uint32).
    #[serde(deserialize_with = "super::packed::array")]
    pub triangles: Vec<u64>,
    /// Surface area.
    pub area_m2: f64,
}

/// Wire form of a hierarchy node over leaf ids.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NodeWire {
    /// Label.
    pub label: String,
    /// Child nodes (groups).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub children: Option<Vec<NodeWire>>,
    /// Leaf ids (objects).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub leaves: Option<Vec<String>>,
}

/// Reads and checks a leaves file.
pub fn read(file: &Path) -> Result<Scene, InterchangeError> {
    let wire: LeavesFile = read_json(file, FORMAT)?;
    from_wire(file, wire)
}

/// Reads the leaves file the bridge exported from `stage`; a problem is reported as the
/// stage's, not the temporary file's.
pub fn read_exported(file: &Path, stage: &Path) -> Result<Scene, InterchangeError> {
    let text = std::fs::read_to_string(file).map_err(|io| InterchangeError::Read { file: file.display().to_string(), io })?;
    parse_str(&text, stage)
}

/// Checks leaves-file text; `file` names it in messages.
pub fn parse_str(text: &str, file: &Path) -> Result<Scene, InterchangeError> {
    let wire: LeavesFile = super::parse_json(file, text, FORMAT)?;
    from_wire(file, wire)
}

/// The largest coordinate, in metres, of a leaves file (10,000 km). Past it, areas and
/// descriptors overflow to infinity and energies to NaN; no scene is that large, so such
/// a file is a unit error (a metersPerUnit of 1e100) or hostile. The bridge checks the same.
pub const MAX_COORDINATE_M: f64 = 1e7;

/// Checks a parsed leaves file and turns it into a [`Scene`].
pub fn from_wire(file: &Path, wire: LeavesFile) -> Result<Scene, InterchangeError> {
    let bad = |path: String, problem: String| InterchangeError::invalid(file, path, problem);
    if wire.scene_id.is_empty() {
        return Err(bad("scene_id".into(), "is empty".into()));
    }
    let mpu = wire.source.meters_per_unit;
    if !(mpu.is_finite() && mpu > 0.0) {
        return Err(bad("source.meters_per_unit".into(), format!("must be a positive number, got {mpu}")));
    }
    if wire.source.up_axis != "Y" && wire.source.up_axis != "Z" {
        return Err(bad("source.up_axis".into(), format!("must be \"Y\" or \"Z\", got {:?}", wire.source.up_axis)));
    }
    if wire.leaves.is_empty() {
        return Err(bad("leaves".into(), "no leaves: the scene has no meshes".into()));
    }
    let mut seen = HashMap::new();
    let mut leaves = Vec::with_capacity(wire.leaves.len());
    for (i, l) in wire.leaves.into_iter().enumerate() {
        let at = |field: &str| format!("leaves[{i}].{field}");
        if l.id.is_empty() {
            return Err(bad(at("id"), "is empty".into()));
        }
        if let Some(first) = seen.insert(l.id.clone(), i) {
            return Err(bad(at("id"), format!("duplicate leaf id {:?} (also leaves[{first}])", l.id)));
        }
        if l.points.len() % 3 != 0 {
            return Err(bad(at("points"), format!("length {} is not a multiple of 3", l.points.len())));
        }
        if let Some(j) = l.points.iter().position(|v| !v.is_finite()) {
            return Err(bad(format!("leaves[{i}].points[{j}]"), "coordinate is not finite".into()));
        }
        if let Some(j) = l.points.iter().position(|v| v.abs() > MAX_COORDINATE_M) {
            return Err(bad(
                format!("leaves[{i}].points[{j}]"),
                format!(
                    "coordinate {:e} m is beyond ±{MAX_COORDINATE_M:e} m: no scene is that large (check metersPerUnit)",
                    l.points[j]
                ),
            ));
        }
        if l.triangles.len() % 3 != 0 {
            return Err(bad(at("triangles"), format!("length {} is not a multiple of 3", l.triangles.len())));
        }
        if l.triangles.is_empty() {
            return Err(bad(at("triangles"), format!("leaf {:?} has an empty mesh (no triangles)", l.id)));
        }
        let n_points = l.points.len() / 3;
        if let Some(j) = l.triangles.iter().position(|&t| t as usize >= n_points) {
            return Err(bad(
                format!("leaves[{i}].triangles[{j}]"),
                format!("vertex index {} out of range (leaf {:?} has {n_points} points)", l.triangles[j], l.id),
            ));
        }
        if !(l.area_m2.is_finite() && l.area_m2 >= 0.0) {
            return Err(bad(at("area_m2"), format!("must be a finite non-negative number, got {}", l.area_m2)));
        }
        let mesh = TriMesh {
            points_world: l.points.chunks_exact(3).map(|p| DVec3::new(p[0], p[1], p[2])).collect(),
            triangles: l.triangles.chunks_exact(3).map(|t| [t[0] as u32, t[1] as u32, t[2] as u32]).collect(),
        };
        leaves.push(Leaf { id: l.id, mesh, area_m2: l.area_m2 });
    }
    let truth = match wire.truth {
        None => None,
        Some(root) => Some(tree_from_wire(file, &root, "truth", &seen, leaves.len())?),
    };
    Ok(Scene {
        id: wire.scene_id,
        source: Source {
            path: wire.source.path,
            meters_per_unit: mpu,
            up_axis: wire.source.up_axis,
            time_code: wire.source.time_code,
        },
        leaves,
        truth,
    })
}

/// Turns a wire tree over leaf ids into a [`Node`] over leaf indices, checking that every
/// leaf appears exactly once. `json_path` names the tree's root in messages.
pub fn tree_from_wire(
    file: &Path,
    root: &NodeWire,
    json_path: &str,
    ids: &HashMap<String, usize>,
    n_leaves: usize,
) -> Result<Node, InterchangeError> {
    let mut used = HashSet::new();
    let node = node_from_wire(file, root, json_path, ids, &mut used)?;
    if used.len() != n_leaves {
        let missing: Vec<&String> = {
            let mut v: Vec<_> = ids.iter().filter(|(_, i)| !used.contains(*i)).map(|(id, _)| id).collect();
            v.sort();
            v.into_iter().take(3).collect()
        };
        return Err(InterchangeError::invalid(
            file,
            json_path,
            format!("{} of {n_leaves} leaves are not in the hierarchy, e.g. {missing:?}", n_leaves - used.len()),
        ));
    }
    Ok(node)
}

fn node_from_wire(
    file: &Path,
    w: &NodeWire,
    at: &str,
    ids: &HashMap<String, usize>,
    used: &mut HashSet<usize>,
) -> Result<Node, InterchangeError> {
    if w.label.is_empty() {
        return Err(InterchangeError::invalid(file, format!("{at}.label"), "is empty"));
    }
    if w.label.chars().any(char::is_control) {
        return Err(InterchangeError::invalid(file, format!("{at}.label"), format!("{:?} holds a control character", w.label)));
    }
    let content = match (&w.children, &w.leaves) {
        (Some(children), None) if !children.is_empty() => Content::Children(
            children
                .iter()
                .enumerate()
                .map(|(i, c)| node_from_wire(file, c, &format!("{at}.children[{i}]"), ids, used))
                .collect::<Result<_, _>>()?,
        ),
        (None, Some(leaves)) if !leaves.is_empty() => {
            let mut out = Vec::with_capacity(leaves.len());
            for (i, id) in leaves.iter().enumerate() {
                let path = format!("{at}.leaves[{i}]");
                let &index =
                    ids.get(id).ok_or_else(|| InterchangeError::invalid(file, &path, format!("unknown leaf id {id:?}")))?;
                if !used.insert(index) {
                    return Err(InterchangeError::invalid(file, &path, format!("leaf {id:?} appears twice in the hierarchy")));
                }
                out.push(index);
            }
            Content::Leaves(out)
        }
        _ => {
            return Err(InterchangeError::invalid(
                file,
                at,
                format!("node {:?} must have either non-empty children (a group) or non-empty leaves (an object)", w.label),
            ))
        }
    };
    Ok(Node { label: w.label.clone(), content })
}

/// The wire form of a tree over a scene's leaves.
pub fn tree_to_wire(node: &Node, scene: &Scene) -> NodeWire {
    match &node.content {
        Content::Children(children) => NodeWire {
            label: node.label.clone(),
            children: Some(children.iter().map(|c| tree_to_wire(c, scene)).collect()),
            leaves: None,
        },
        Content::Leaves(leaves) => NodeWire {
            label: node.label.clone(),
            children: None,
            leaves: Some(leaves.iter().map(|&i| scene.leaves[i].id.clone()).collect()),
        },
    }
}

/// The wire form of a whole scene (used by tests, fixtures and benchmarks).
pub fn to_wire(scene: &Scene) -> LeavesFile {
    LeavesFile {
        format: FORMAT.into(),
        scene_id: scene.id.clone(),
        source: SourceWire {
            path: scene.source.path.clone(),
            meters_per_unit: scene.source.meters_per_unit,
            up_axis: scene.source.up_axis.clone(),
            time_code: scene.source.time_code,
        },
        leaves: scene
            .leaves
            .iter()
            .map(|l| LeafWire {
                id: l.id.clone(),
                prim_path: None,
                instance_index: None,
                points: l.mesh.points_world.iter().flat_map(|p| [p.x, p.y, p.z]).collect(),
                triangles: l.mesh.triangles.iter().flat_map(|t| t.iter().map(|&i| i as u64)).collect(),
                area_m2: l.area_m2,
            })
            .collect(),
        truth: scene.truth.as_ref().map(|t| tree_to_wire(t, scene)),
    }
}

/// Writes a scene as a leaves file, atomically.
pub fn write(file: &Path, scene: &Scene) -> Result<(), InterchangeError> {
    super::write_json_atomic(file, &to_wire(scene), false)
}

/// Leaf id → index, for resolving trees.
pub fn id_index(scene: &Scene) -> HashMap<String, usize> {
    scene.leaves.iter().enumerate().map(|(i, l)| (l.id.clone(), i)).collect()
}
