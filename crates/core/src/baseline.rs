//! The paper's comparison methods (Sec. 6.2): shape-only classification, and the flat
//! grammar (one rule from the axiom to every object), which is the DP parser run with a
//! grammar learned from flattened annotations.

use crate::grammar::energy::{best_object, leaf_log_geometry};
use crate::grammar::{Grammar, ParseNode, Term, Terms};
use crate::parse::{Parse, ParseStats};
use crate::scene::{Content, Node, Scene};

/// An annotation with its groups removed: the root directly over every object.
pub fn flatten(truth: &Node) -> Node {
    let mut objects = Vec::new();
    truth.walk(0, &mut |n, depth| {
        if depth > 0 && matches!(n.content, Content::Leaves(_)) {
            objects.push(n.clone());
        }
    });
    if objects.is_empty() {
        return truth.clone();
    }
    Node { label: truth.label.clone(), content: Content::Children(objects) }
}

/// A scene with its annotation flattened, for learning a flat grammar.
pub fn flatten_scene(scene: &Scene) -> Scene {
    Scene { truth: scene.truth.as_ref().map(flatten), ..scene.clone() }
}

/// Shape only: every input leaf becomes the object whose geometry term it maximises,
/// directly under the axiom. The energy reported is the geometry term alone, since the
/// result need not be a parse of the (hierarchical) grammar.
pub fn shape_only(g: &Grammar, scene: &Scene) -> Parse {
    let mut energy = Terms::default();
    let mut node_energies = vec![Terms::default()];
    let children: Vec<ParseNode> = leaf_log_geometry(g, scene)
        .iter()
        .enumerate()
        .map(|(leaf, row)| {
            let (label, lp) = best_object(g, row);
            let t = Terms::only(Term::Geometry, -lp);
            energy += t;
            node_energies.push(t);
            ParseNode { label, leaves: vec![leaf], children: vec![] }
        })
        .collect();
    Parse {
        tree: ParseNode { label: g.axiom, leaves: (0..scene.leaves.len()).collect(), children },
        energy,
        node_energies,
        stats: ParseStats { leaves: scene.leaves.len(), ..ParseStats::default() },
        unknown: Vec::new(),
        confidence: Vec::new(),
    }
}
