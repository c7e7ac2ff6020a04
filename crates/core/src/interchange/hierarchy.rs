//! The hierarchy file (`schemas/hierarchy.schema.json`): a parse with its energies, as
//! wire types only (a parse becomes one in `job::wire`).

use std::collections::BTreeMap;
use std::path::Path;

use serde::{Deserialize, Serialize};

use super::leaves::NodeWire;
use super::{read_json, write_json_atomic, InterchangeError};

/// The `format` value this build reads and writes.
pub const FORMAT: &str = "scenegrammar.hierarchy/1";

/// Wire form of a hierarchy file.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HierarchyFile {
    /// Always [`FORMAT`].
    pub format: String,
    /// Scene id.
    pub scene_id: String,
    /// Grammar id.
    pub grammar_id: String,
    /// `hierarchical`, `flat`, `shape-only`, `exact` or `truth`.
    pub method: String,
    /// The engine that wrote the file, `scenegrammar <version>` (absent in hand-written files).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tool: Option<String>,
    /// The tree.
    pub root: HNode,
    /// E(H) by term.
    pub energy: EnergyWire,
    /// Search statistics.
    pub stats: StatsWire,
    /// Seconds per phase, only when asked for.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub timing: Option<BTreeMap<String, f64>>,
}

impl super::Versioned for HierarchyFile {
    fn format(&self) -> &str {
        &self.format
    }
}

/// A node of the hierarchy file.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HNode {
    /// Label.
    pub label: String,
    /// Child nodes (groups).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub children: Option<Vec<HNode>>,
    /// Leaf ids (objects).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub leaves: Option<Vec<String>>,
    /// This node's own energy, including its part children for an object over parts.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub energy: Option<EnergyWire>,
    /// Share of the scene's surface under this node.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub area_share: Option<f64>,
    /// For a node labeled `unknown`, the label the grammar gave it, whose energy it carries.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub parsed_as: Option<String>,
    /// The probability that the node's label (as parsed: `parsed_as` on a node left
    /// `unknown`), and a group's membership, is right (`parse/confidence.rs`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub confidence: Option<f64>,
    /// The most likely other labels, with their probabilities, most likely first.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub alternatives: Option<Vec<AlternativeWire>>,
}

/// Another label a node could have had.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct AlternativeWire {
    /// The label.
    pub label: String,
    /// Its probability.
    pub p: f64,
}

/// Energy terms: their sum, then each term by name in the engine's order (its list of
/// terms is `grammar::terms`; this wire type names none, so a new term needs no change
/// here). Written as one JSON object, `total` first.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct EnergyWire {
    /// Sum of the terms.
    pub total: f64,
    /// Each term's name and value.
    pub terms: Vec<(String, f64)>,
}

impl Serialize for EnergyWire {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap;
        let mut map = serializer.serialize_map(Some(1 + self.terms.len()))?;
        map.serialize_entry("total", &self.total)?;
        for (name, value) in &self.terms {
            map.serialize_entry(name, value)?;
        }
        map.end()
    }
}

impl<'de> Deserialize<'de> for EnergyWire {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct Fields;
        impl<'de> serde::de::Visitor<'de> for Fields {
            type Value = EnergyWire;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("an object of energy terms: `total` and each term's number")
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(self, mut map: A) -> Result<EnergyWire, A::Error> {
                let mut total = None;
                let mut terms: Vec<(String, f64)> = Vec::new();
                while let Some((name, value)) = map.next_entry::<String, f64>()? {
                    if name == "total" {
                        total = Some(value);
                    } else if terms.iter().any(|(n, _)| *n == name) {
                        return Err(serde::de::Error::custom(format!("duplicate energy term `{name}`")));
                    } else {
                        terms.push((name, value));
                    }
                }
                let total = total.ok_or_else(|| serde::de::Error::missing_field("total"))?;
                Ok(EnergyWire { total, terms })
            }
        }
        deserializer.deserialize_map(Fields)
    }
}

/// Search statistics.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StatsWire {
    /// Input leaves.
    pub leaves: usize,
    /// Candidate groups.
    pub candidates: usize,
    /// DP states.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub states: Option<usize>,
    /// Share of true internal nodes not proposed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub missing_true_internal: Option<f64>,
    /// Bytes of DP state.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub peak_state_bytes: Option<usize>,
}

/// The plain tree of a hierarchy node, as a leaves file's truth holds it: a node left
/// `unknown` keeps the label the grammar gave it, whose energy it carries.
pub fn to_truth(n: &HNode) -> NodeWire {
    NodeWire {
        label: n.parsed_as.clone().unwrap_or_else(|| n.label.clone()),
        children: n.children.as_ref().map(|c| c.iter().map(to_truth).collect()),
        leaves: n.leaves.clone(),
    }
}

/// Writes a hierarchy file atomically.
pub fn write(file: &Path, h: &HierarchyFile) -> Result<(), InterchangeError> {
    write_json_atomic(file, h, true)
}

/// Reads a hierarchy file.
pub fn read(file: &Path) -> Result<HierarchyFile, InterchangeError> {
    read_json(file, FORMAT)
}

/// Reads hierarchy-file text; `file` names it in messages.
pub fn parse_str(text: &str, file: &Path) -> Result<HierarchyFile, InterchangeError> {
    super::parse_json(file, text, FORMAT)
}
