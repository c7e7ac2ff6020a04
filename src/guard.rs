//! Output safety: no command writes over a file it reads. Every command resolves its
//! inputs (and, for USD inputs, the layers and assets they depend on, which the bridge
//! lists) before it does any work, and refuses an output that is, or would replace, one
//! of them: the same path, the same file through a symlink or a hard link, or a name that
//! differs only in case (one file on a case-insensitive file system).

use std::path::{Component, Path, PathBuf};

/// An output that would destroy an input.
#[derive(Debug, thiserror::Error)]
pub enum GuardError {
    /// The output is one of the inputs, or a file an input depends on.
    #[error("{output}: refusing to write the output over {what}{how}; choose another output path")]
    OutputIsInput {
        /// The output as given.
        output: PathBuf,
        /// The protected file, and why it is protected.
        what: String,
        /// How they are the same file, when not by their plain path.
        how: &'static str,
    },
}

/// One protected file, resolved once.
#[derive(Debug, Clone)]
struct Entry {
    path: PathBuf,
    what: String,
    resolved: PathBuf,
    folded: String,
    inode: Option<(u64, u64)>,
}

/// The files a command reads, which its outputs must not replace.
#[derive(Debug, Clone, Default)]
pub struct Protected {
    entries: Vec<Entry>,
}

impl Protected {
    /// Nothing protected yet.
    pub fn new() -> Protected {
        Protected::default()
    }

    /// Protects the inputs themselves.
    pub fn inputs<P: AsRef<Path>>(paths: impl IntoIterator<Item = P>) -> Protected {
        let mut p = Protected::new();
        for path in paths {
            let path = path.as_ref();
            p.push(path, format!("the input {}", path.display()));
        }
        p
    }

    /// Protects a file that the input `stage` depends on (a layer it references).
    pub fn add_dependency(&mut self, path: &Path, stage: &Path) {
        self.push(path, format!("{}, which {} depends on", path.display(), stage.display()));
    }

    fn push(&mut self, path: &Path, what: String) {
        let resolved = resolve(path);
        let folded = resolved.to_string_lossy().to_lowercase();
        let inode = inode(path);
        self.entries.push(Entry { path: path.to_path_buf(), what, resolved, folded, inode });
    }

    /// Whether anything is protected.
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    /// Refuses `output` if writing it would replace a protected file.
    pub fn check(&self, output: &Path) -> Result<(), GuardError> {
        let resolved = resolve(output);
        let folded = resolved.to_string_lossy().to_lowercase();
        let out_inode = inode(output);
        let plain = absolute(output);
        for e in &self.entries {
            let how = if plain == absolute(&e.path) {
                Some("")
            } else if resolved == e.resolved {
                Some(" (the same file through a symbolic link)")
            } else if out_inode.is_some() && out_inode == e.inode {
                Some(" (the same file through a hard link)")
            } else if folded == e.folded {
                Some(" (the names differ only in case: one file on a case-insensitive file system)")
            } else {
                None
            };
            if let Some(how) = how {
                return Err(GuardError::OutputIsInput { output: output.to_path_buf(), what: e.what.clone(), how });
            }
        }
        Ok(())
    }
}

/// `p` made absolute against the working folder, `.` and `..` removed lexically.
pub fn absolute(p: &Path) -> PathBuf {
    let joined = if p.is_absolute() {
        p.to_path_buf()
    } else {
        std::env::current_dir().map(|d| d.join(p)).unwrap_or_else(|_| p.to_path_buf())
    };
    // Lexical clean-up only: the output may not exist yet, so no canonicalize.
    let mut out = PathBuf::new();
    for c in joined.components() {
        match c {
            Component::CurDir => {}
            Component::ParentDir => {
                out.pop();
            }
            c => out.push(c),
        }
    }
    out
}

/// The path with every symlink resolved: the file itself when it exists, else its folder
/// (the nearest existing ancestor) resolved and the rest appended.
fn resolve(path: &Path) -> PathBuf {
    let abs = absolute(path);
    if let Ok(p) = std::fs::canonicalize(&abs) {
        return p;
    }
    let mut rest = Vec::new();
    let mut cur = abs.as_path();
    while let Some(parent) = cur.parent() {
        if let Some(name) = cur.file_name() {
            rest.push(name.to_owned());
        }
        if let Ok(p) = std::fs::canonicalize(parent) {
            return rest.iter().rev().fold(p, |acc, n| acc.join(n));
        }
        cur = parent;
    }
    abs
}

fn inode(path: &Path) -> Option<(u64, u64)> {
    use std::os::unix::fs::MetadataExt;
    std::fs::metadata(path).ok().map(|m| (m.dev(), m.ino()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_same_path_is_refused_and_another_is_not() {
        let d = tempfile::tempdir().unwrap();
        let input = d.path().join("scene.json");
        std::fs::write(&input, "{}").unwrap();
        let p = Protected::inputs([&input]);
        let e = p.check(&input).unwrap_err().to_string();
        assert!(e.contains("refusing to write the output over the input") && e.contains("scene.json"), "{e}");
        assert!(p.check(&d.path().join("out.json")).is_ok());
        assert!(p.check(&d.path().join("sub/./../scene.json")).is_err(), "lexically equal");
    }

    #[test]
    fn symlinks_hard_links_and_case_are_seen_through() {
        let d = tempfile::tempdir().unwrap();
        let input = d.path().join("room.usda");
        std::fs::write(&input, "#usda 1.0\n").unwrap();
        let p = Protected::inputs([&input]);
        let link = d.path().join("link.usda");
        std::os::unix::fs::symlink(&input, &link).unwrap();
        assert!(p.check(&link).unwrap_err().to_string().contains("symbolic link"));
        let dir_link = d.path().join("again");
        std::os::unix::fs::symlink(d.path(), &dir_link).unwrap();
        assert!(p.check(&dir_link.join("room.usda")).unwrap_err().to_string().contains("symbolic link"));
        let hard = d.path().join("hard.usda");
        std::fs::hard_link(&input, &hard).unwrap();
        assert!(p.check(&hard).unwrap_err().to_string().contains("hard link"));
        assert!(p.check(&d.path().join("ROOM.usda")).unwrap_err().to_string().contains("case"));
    }

    #[test]
    fn a_protected_layer_is_named_as_such() {
        let mut p = Protected::new();
        p.add_dependency(Path::new("/data/geom.usdc"), Path::new("/data/room.usda"));
        let e = p.check(Path::new("/data/geom.usdc")).unwrap_err().to_string();
        assert!(e.contains("over /data/geom.usdc, which /data/room.usda depends on;"), "{e}");
    }
}
