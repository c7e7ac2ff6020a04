//! A job's parse as the hierarchy file (`interchange::hierarchy`): the wire types know
//! nothing of grammars and parses; this is where the two meet.

use std::collections::BTreeMap;

use crate::grammar::{Grammar, ParseNode, Terms, UNKNOWN};
use crate::interchange::hierarchy::{AlternativeWire, EnergyWire, HNode, HierarchyFile, StatsWire, FORMAT};
use crate::mesh::TriMesh;
use crate::parse::rooms::HOUSE;
use crate::parse::{NodeConfidence, Parse};
use crate::scene::{Leaf, Scene};

use super::RoomsParse;

impl From<Terms> for EnergyWire {
    fn from(t: Terms) -> Self {
        EnergyWire { total: t.total(), terms: t.iter().map(|(term, value)| (term.name().to_owned(), value)).collect() }
    }
}

/// Builds the file for a parse of `scene` under `g`.
pub fn to_wire(g: &Grammar, scene: &Scene, parse: &Parse, method: &str, timing: Option<BTreeMap<String, f64>>) -> HierarchyFile {
    let total_area = scene.area_m2().max(f64::MIN_POSITIVE);
    let unknown = parse.unknown.iter().copied().chain(std::iter::repeat(false));
    let confidence = parse.confidence.iter().map(Some).chain(std::iter::repeat(None));
    let mut per_node = parse.node_energies.iter().zip(unknown).zip(confidence).map(|((&terms, unknown), c)| PerNode {
        terms,
        unknown,
        confidence: c.and_then(|c| c.as_ref()),
    });
    let root = node_to_wire(g, scene, &parse.tree, &mut per_node, total_area);
    let s = &parse.stats;
    HierarchyFile {
        format: FORMAT.into(),
        scene_id: scene.id.clone(),
        grammar_id: g.id.clone(),
        method: method.into(),
        tool: Some(concat!("scenegrammar ", env!("CARGO_PKG_VERSION")).into()),
        root,
        energy: parse.energy.into(),
        stats: StatsWire {
            leaves: s.leaves,
            candidates: s.candidates,
            states: (s.states > 0).then_some(s.states),
            missing_true_internal: s.missing_true_internal,
            peak_state_bytes: (s.peak_state_bytes > 0).then_some(s.peak_state_bytes),
        },
        timing,
    }
}

/// Builds the file for a parse of a stage cut into rooms (`job::run_rooms`): one room is
/// written as [`to_wire`] writes it; several as `house → room → ...`, each room's tree as
/// its grammar gave it, the file's energy and statistics summed over the rooms (peak
/// state bytes: the largest room's), and its grammar id the ids of the rooms' grammars,
/// distinct, in room order, joined by `+`.
pub fn rooms_to_wire(parse: &RoomsParse, scene: &Scene, method: &str, timing: Option<BTreeMap<String, f64>>) -> HierarchyFile {
    if let [room] = parse.rooms.as_slice() {
        return to_wire(&parse.grammars[room.grammar], scene, &room.parse, method, timing);
    }
    let total_area = scene.area_m2().max(f64::MIN_POSITIVE);
    let mut ids: Vec<&str> = Vec::new();
    let mut energy = Terms::default();
    let mut stats = StatsWire {
        leaves: scene.leaves.len(),
        candidates: 0,
        states: None,
        missing_true_internal: None,
        peak_state_bytes: None,
    };
    let rooms: Vec<HNode> = parse
        .rooms
        .iter()
        .map(|room| {
            let g = &parse.grammars[room.grammar];
            if !ids.contains(&g.id.as_str()) {
                ids.push(&g.id);
            }
            energy += room.parse.energy;
            // The file needs the room's leaf ids and areas, not a copy of its geometry.
            let sub = Scene {
                id: scene.id.clone(),
                source: scene.source.clone(),
                leaves: room
                    .leaves
                    .iter()
                    .map(|&i| Leaf {
                        id: scene.leaves[i].id.clone(),
                        area_m2: scene.leaves[i].area_m2,
                        mesh: TriMesh { points_world: Vec::new(), triangles: Vec::new() },
                    })
                    .collect(),
                truth: None,
            };
            let h = to_wire(g, &sub, &room.parse, method, None);
            stats.candidates += h.stats.candidates;
            stats.states = Some(stats.states.unwrap_or(0) + h.stats.states.unwrap_or(0));
            stats.peak_state_bytes = stats.peak_state_bytes.max(h.stats.peak_state_bytes);
            let mut root = h.root;
            scale_area(&mut root, sub.area_m2() / total_area);
            root
        })
        .collect();
    HierarchyFile {
        format: FORMAT.into(),
        scene_id: scene.id.clone(),
        grammar_id: ids.join("+"),
        method: method.into(),
        tool: Some(concat!("scenegrammar ", env!("CARGO_PKG_VERSION")).into()),
        root: HNode {
            label: HOUSE.to_owned(),
            children: Some(rooms),
            leaves: None,
            energy: Some(Terms::default().into()),
            area_share: Some(1.0),
            parsed_as: None,
            confidence: None,
            alternatives: None,
        },
        energy: energy.into(),
        stats,
        timing,
    }
}

/// Rescales the area shares of a room's nodes from the room's area to the house's.
fn scale_area(n: &mut HNode, factor: f64) {
    n.area_share = n.area_share.map(|a| (a * factor).clamp(0.0, 1.0));
    for c in n.children.iter_mut().flatten() {
        scale_area(c, factor);
    }
}

/// What the parse holds for one node, in pre-order.
struct PerNode<'a> {
    terms: Terms,
    unknown: bool,
    confidence: Option<&'a NodeConfidence>,
}

/// A node and those below it; `per_node` gives each node's own terms, whether it is left
/// unknown and its confidence, in pre-order.
fn node_to_wire<'a>(
    g: &Grammar,
    scene: &Scene,
    n: &ParseNode,
    per_node: &mut impl Iterator<Item = PerNode<'a>>,
    total_area: f64,
) -> HNode {
    let this = per_node.next();
    let (mut own, unknown, confidence) = this.map(|p| (p.terms, p.unknown, p.confidence)).unwrap_or_default();
    let area: f64 = n.leaves.iter().map(|&l| scene.leaves[l].area_m2).sum();
    let (children, leaves) = if g.is_object_node(n) {
        // Part children fold into their object; their energies join the object's.
        for _ in &n.children {
            own += per_node.next().map(|p| p.terms).unwrap_or_default();
        }
        (None, Some(n.leaves.iter().map(|&l| scene.leaves[l].id.clone()).collect()))
    } else {
        (Some(n.children.iter().map(|c| node_to_wire(g, scene, c, per_node, total_area)).collect()), None)
    };
    let label = g.name(n.label);
    let written = if unknown { UNKNOWN } else { label };
    HNode {
        label: written.to_owned(),
        children,
        leaves,
        energy: Some(own.into()),
        area_share: Some((area / total_area).clamp(0.0, 1.0)),
        parsed_as: (unknown && label != UNKNOWN).then(|| label.to_owned()),
        confidence: confidence.map(|c| c.p),
        // Never the label written (`unknown` can be an alternative to the label in `parsed_as`).
        alternatives: confidence.map(|c| {
            c.alternatives
                .iter()
                .filter(|&&(l, _)| g.name(l) != written)
                .map(|&(l, p)| AlternativeWire { label: g.name(l).to_owned(), p })
                .collect()
        }),
    }
}
