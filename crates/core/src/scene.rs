//! The scene model: a set of leaves in the canonical frame, and labeled trees over them.

use crate::mesh::TriMesh;

/// One leaf of a scene: a mesh the input stage gave us, never split by the engine.
#[derive(Debug, Clone, PartialEq)]
pub struct Leaf {
    /// Stable id (prim path, plus `[i]` for point instances).
    pub id: String,
    /// Geometry in metres, Z up, world space.
    pub mesh: TriMesh,
    /// Surface area in square metres.
    pub area_m2: f64,
}

/// How the leaves were brought into the canonical frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Source {
    /// The stage the leaves came from, if any.
    pub path: Option<String>,
    /// The stage's `metersPerUnit`.
    pub meters_per_unit: f64,
    /// The stage's up axis, `"Y"` or `"Z"`.
    pub up_axis: String,
    /// The time code read; `None` for the default time.
    pub time_code: Option<f64>,
}

impl Default for Source {
    fn default() -> Self {
        Source { path: None, meters_per_unit: 1.0, up_axis: "Z".into(), time_code: None }
    }
}

/// A labeled tree over leaves: a group has children, an object has leaves
/// (one leaf is the object itself; several are its subparts).
#[derive(Debug, Clone, PartialEq)]
pub struct Node {
    /// The semantic label, verbatim.
    pub label: String,
    /// Children or leaves.
    pub content: Content,
}

/// What a [`Node`] holds.
#[derive(Debug, Clone, PartialEq)]
pub enum Content {
    /// A group's child nodes.
    Children(Vec<Node>),
    /// An object's leaves, as indices into [`Scene::leaves`].
    Leaves(Vec<usize>),
}

impl Node {
    /// All leaf indices below this node, in tree order.
    pub fn leaf_indices(&self) -> Vec<usize> {
        let mut out = Vec::new();
        self.collect_leaves(&mut out);
        out
    }

    fn collect_leaves(&self, out: &mut Vec<usize>) {
        match &self.content {
            Content::Children(children) => children.iter().for_each(|c| c.collect_leaves(out)),
            Content::Leaves(leaves) => out.extend_from_slice(leaves),
        }
    }

    /// The tree over the leaves `kept` only (ascending), renumbered to their positions in
    /// `kept`, with nodes left empty dropped; `None` if nothing is left.
    pub fn restrict(&self, kept: &[usize]) -> Option<Node> {
        let content = match &self.content {
            Content::Leaves(leaves) => {
                let mine: Vec<usize> = leaves.iter().filter_map(|l| kept.binary_search(l).ok()).collect();
                (!mine.is_empty()).then_some(Content::Leaves(mine))?
            }
            Content::Children(children) => {
                let mine: Vec<Node> = children.iter().filter_map(|c| c.restrict(kept)).collect();
                (!mine.is_empty()).then_some(Content::Children(mine))?
            }
        };
        Some(Node { label: self.label.clone(), content })
    }

    /// Visits every node, parents before children, with its depth.
    pub fn walk<'a>(&'a self, depth: usize, f: &mut impl FnMut(&'a Node, usize)) {
        f(self, depth);
        if let Content::Children(children) = &self.content {
            children.iter().for_each(|c| c.walk(depth + 1, f));
        }
    }
}

/// A scene: its leaves and, for training and scoring, its true hierarchy.
#[derive(Debug, Clone, PartialEq)]
pub struct Scene {
    /// Scene id (file stem by default).
    pub id: String,
    /// Where the leaves came from.
    pub source: Source,
    /// The leaves, in file order.
    pub leaves: Vec<Leaf>,
    /// The annotated hierarchy, when known; its root label is the scene type.
    pub truth: Option<Node>,
}

impl Scene {
    /// The scene of the leaves `kept` only (ascending), its truth restricted to them.
    pub fn subset(&self, kept: &[usize]) -> Scene {
        Scene {
            id: self.id.clone(),
            source: self.source.clone(),
            leaves: kept.iter().map(|&i| self.leaves[i].clone()).collect(),
            truth: self.truth.as_ref().and_then(|t| t.restrict(kept)),
        }
    }

    /// Total surface area of all leaves.
    pub fn area_m2(&self) -> f64 {
        self.leaves.iter().map(|l| l.area_m2).sum()
    }
}
