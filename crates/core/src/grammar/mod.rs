//! The probabilistic grammar G = <L, R, P> of paper Sec. 4: the model ([`model`]),
//! learning it from annotated scenes ([`learn`]), scoring any hierarchy with the energy of
//! Eq. 2-9 ([`energy`], its terms listed once in [`terms`]), its file ([`file`]), the
//! learning constants both read ([`options`]) and the author scale a shape is read at
//! ([`scale`]).

pub mod energy;
pub mod file;
pub mod learn;
pub mod model;
pub mod null;
pub mod options;
pub mod scale;
pub mod show;
pub mod terms;

pub use energy::ParseNode;
pub use learn::learn;
pub use model::{Calibration, Grammar, LabelId, LabelKind, NullModel};
pub use options::LearnOptions;
pub use terms::{Basis, ByBasis, Term, TermMask, TermSwitch, Terms};

/// The label of an object outside the grammar's vocabulary: written by the parser where
/// the grammar explains a shape worse than its null model, and used by annotators for
/// objects outside their vocabulary (the learner leaves those out of the grammar and
/// into the null model; scorers count them as out of vocabulary).
pub const UNKNOWN: &str = "unknown";

/// The group label that holds the architecture (floors, walls, ceilings, doors, windows).
pub const STRUCTURE: &str = "structure";

/// Why a grammar could not be learned, loaded or applied.
#[derive(Debug, thiserror::Error)]
pub enum GrammarError {
    /// No training scene carries a true hierarchy.
    #[error("no annotated scenes to learn from (scenes without a true hierarchy: {0})")]
    NoTrainingData(String),
    /// Scenes disagree on the scene type (axiom).
    #[error("the training scenes have different scene types: {0}; choose one with --scene-type")]
    MixedSceneTypes(String),
    /// A label is used as a group in one place and as an object in another.
    #[error("label {label:?} is a group in scene {group_scene:?} but an object in scene {object_scene:?}")]
    KindConflict {
        /// The label.
        label: String,
        /// A scene where it has child nodes.
        group_scene: String,
        /// A scene where it holds leaves.
        object_scene: String,
    },
    /// The annotations make the grammar recursive (Sec. 4.1 requires it is not).
    #[error("recursive annotation: {cycle} (seen in scenes {scenes}); a label may not contain itself")]
    Recursive {
        /// The cycle of labels, `a → b → a`.
        cycle: String,
        /// Scenes with the edges of the cycle.
        scenes: String,
    },
    /// A grammar file is inconsistent.
    #[error("{file}: {problem}")]
    Integrity {
        /// The file.
        file: String,
        /// What is inconsistent.
        problem: String,
    },
    /// Calibration holds scenes out, so it needs at least two.
    #[error("calibrating confidence needs at least two annotated scenes, one held out at a time (got {0})")]
    TooFewToCalibrate(usize),
    /// A hierarchy is not a valid parse under the grammar.
    #[error("not a valid parse: {0}")]
    InvalidParse(String),
    /// Reading or writing failed.
    #[error(transparent)]
    Interchange(#[from] crate::interchange::InterchangeError),
}
