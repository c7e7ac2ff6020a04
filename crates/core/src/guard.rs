//! Output safety: no command writes over a file it reads. Every command resolves its
//! inputs (and, for USD inputs, the layers and assets they depend on, which the bridge
//! lists) before it does any work, and refuses an output that is, or would replace, one
//! of them: the same path, the same file through a symlink or a hard link, or a name that
//! differs only in case (one file on a case-insensitive file system).

use std::collections::HashMap;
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

/// The files a command reads, which its outputs must not replace: each resolved once and
/// indexed by every way two paths can name one file, so checking an output costs four
/// look-ups however many inputs a batch has.
#[derive(Debug, Clone, Default)]
pub struct Protected {
    /// Why each file is protected, in the order added (the first reason wins).
    what: Vec<String>,
    plain: HashMap<PathBuf, usize>,
    resolved: HashMap<PathBuf, usize>,
    inode: HashMap<(u64, u64), usize>,
    folded: HashMap<String, usize>,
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
        let i = self.what.len();
        self.what.push(what);
        let resolved = resolve(path);
        self.folded.entry(resolved.to_string_lossy().to_lowercase()).or_insert(i);
        self.resolved.entry(resolved).or_insert(i);
        self.plain.entry(absolute(path)).or_insert(i);
        if let Some(id) = inode(path) {
            self.inode.entry(id).or_insert(i);
        }
    }

    /// Refuses `output` if writing it would replace a protected file.
    pub fn check(&self, output: &Path) -> Result<(), GuardError> {
        let resolved = resolve(output);
        let found = self
            .plain
            .get(&absolute(output))
            .map(|&i| (i, ""))
            .or_else(|| self.resolved.get(&resolved).map(|&i| (i, " (the same file through a symbolic link)")))
            .or_else(|| inode(output).and_then(|id| self.inode.get(&id)).map(|&i| (i, " (the same file through a hard link)")))
            .or_else(|| {
                let why = " (the names differ only in case: one file on a case-insensitive file system)";
                self.folded.get(&resolved.to_string_lossy().to_lowercase()).map(|&i| (i, why))
            });
        match found {
            Some((i, how)) => Err(GuardError::OutputIsInput { output: output.to_path_buf(), what: self.what[i].clone(), how }),
            None => Ok(()),
        }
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
