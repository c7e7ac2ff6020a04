//! Default grammars compiled into the binary, so a new user can parse a scene without
//! training. They are learned from the generated datasets by `scripts/train-defaults`.
//! Only the hierarchical grammars are embedded: the flat baseline's grammars are several
//! times larger (every object pair of a room is an exemplar) and only evaluations need them.

use crate::grammar::{file::load_str, Grammar, GrammarError};

/// (scene type, grammar JSON).
const EMBEDDED: &[(&str, &str)] = &[
    ("bedroom", include_str!("../../../grammars/bedroom.json")),
    ("classroom", include_str!("../../../grammars/classroom.json")),
    ("library", include_str!("../../../grammars/library.json")),
    ("living_room", include_str!("../../../grammars/living_room.json")),
    ("kitchen", include_str!("../../../grammars/kitchen.json")),
    ("office", include_str!("../../../grammars/office.json")),
    ("bathroom", include_str!("../../../grammars/bathroom.json")),
];

/// Scene types with an embedded grammar.
pub fn scene_types() -> Vec<&'static str> {
    EMBEDDED.iter().map(|e| e.0).collect()
}

/// The embedded grammar of a scene type.
pub fn grammar(scene_type: &str) -> Option<Result<Grammar, GrammarError>> {
    EMBEDDED.iter().find(|e| e.0 == scene_type).map(|&(name, text)| load_str(text, &format!("<embedded grammar {name}>")))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grammar::options::DEFAULT_AUTHOR_SCALE_SIGMA;

    #[test]
    fn every_embedded_grammar_loads_and_allows_for_author_scale() {
        for t in scene_types() {
            let g = grammar(t).expect("embedded").unwrap_or_else(|e| panic!("{t}: {e}"));
            assert_eq!(g.options.author_scale_sigma, Some(DEFAULT_AUTHOR_SCALE_SIGMA), "{t}: learned by scripts/train-defaults");
        }
    }
}
