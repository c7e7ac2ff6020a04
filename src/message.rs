//! Error text for people and reports: one line, bounded. A usd-core error on a full disk
//! can be hundreds of thousands of characters; printed whole it buries the cause, and in a
//! batch report it fills the disk that was already full.

/// The longest message kept, in characters; `SCENEGRAMMAR_DEBUG=1` keeps all of it.
pub const MAX_CHARS: usize = 500;

/// `text` on one line (runs of white space, newlines included, become one space), cut to
/// [`MAX_CHARS`] with a note of how much was cut, unless `SCENEGRAMMAR_DEBUG` is set.
pub fn one_line(text: &str) -> String {
    let debug = std::env::var_os("SCENEGRAMMAR_DEBUG").is_some_and(|v| !v.is_empty() && v != "0");
    clip(text, if debug { usize::MAX } else { MAX_CHARS })
}

fn clip(text: &str, max_chars: usize) -> String {
    let joined = text.split_whitespace().collect::<Vec<_>>().join(" ");
    let total = joined.chars().count();
    if total <= max_chars {
        return joined;
    }
    let kept: String = joined.chars().take(max_chars).collect();
    format!("{kept}… ({} more characters; SCENEGRAMMAR_DEBUG=1 shows them)", total - max_chars)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn short_text_is_joined_onto_one_line() {
        assert_eq!(clip("a.usda:  bad\n  mesh\tpoints", 500), "a.usda: bad mesh points");
    }

    #[test]
    fn long_text_is_cut_at_a_character_boundary_and_says_so() {
        let text = format!("x.usda: {}", "é".repeat(1000));
        let out = clip(&text, 20);
        assert!(out.starts_with("x.usda: éééééééééééé…"), "{out}");
        assert!(out.ends_with("(988 more characters; SCENEGRAMMAR_DEBUG=1 shows them)"), "{out}");
    }
}
