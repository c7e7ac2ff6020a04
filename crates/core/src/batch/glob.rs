//! Shell-style filters for `--include` / `--exclude`: `*` and `?` within one path
//! segment, `**` across segments. A pattern without `/` matches the file name, one with
//! `/` the whole path relative to its input folder.

/// Whether `path` (relative, `/`-separated) matches `pattern`.
pub fn matches(pattern: &str, path: &str) -> bool {
    let subject = if pattern.contains('/') { path } else { path.rsplit('/').next().unwrap_or(path) };
    match_bytes(pattern.as_bytes(), subject.as_bytes())
}

fn match_bytes(p: &[u8], s: &[u8]) -> bool {
    match p {
        [] => s.is_empty(),
        [b'*', b'*', rest @ ..] => {
            let rest = rest.strip_prefix(b"/").unwrap_or(rest);
            (0..=s.len()).any(|i| (i == 0 || s[i - 1] == b'/' || rest.is_empty()) && match_bytes(rest, &s[i..]))
        }
        [b'*', rest @ ..] => (0..=s.len()).take_while(|&i| i == 0 || s[i - 1] != b'/').any(|i| match_bytes(rest, &s[i..])),
        [b'?', rest @ ..] => s.first().is_some_and(|&c| c != b'/') && match_bytes(rest, &s[1..]),
        [c, rest @ ..] => s.first() == Some(c) && match_bytes(rest, &s[1..]),
    }
}

#[cfg(test)]
mod tests {
    use super::matches;

    #[test]
    fn star_stays_in_one_segment_and_double_star_crosses() {
        assert!(matches("*.usda", "a/b/scene.usda"));
        assert!(!matches("a/*.usda", "a/b/scene.usda"));
        assert!(matches("a/**/*.usda", "a/b/scene.usda"));
        assert!(matches("a/**/*.usda", "a/scene.usda"));
        assert!(matches("**/raw/*", "x/raw/s.usdc"));
        assert!(matches("scene_0?.usda", "scene_07.usda"));
        assert!(!matches("scene_0?.usda", "scene_107.usda"));
    }
}
