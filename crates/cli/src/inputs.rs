//! Turning command-line paths (stages, leaves files, folders, manifests) into scenes.

use std::path::{Path, PathBuf};

use crate::bridge::{Bridge, BridgeError, StageFailure};
use anyhow::{Context, Result};
use scenegrammar::guard::Protected;
use scenegrammar::interchange::leaves;
use scenegrammar::limits::Limits;
use scenegrammar::pipeline::is_usd;
use scenegrammar::scene::Scene;

use crate::BadInput;

/// Refuses the first output that would replace a protected file (exit 2).
pub fn check_outputs(protected: &Protected, outputs: &[&Path]) -> Result<()> {
    for o in outputs {
        protected.check(o).map_err(|e| BadInput(e.to_string()))?;
    }
    Ok(())
}

/// A scene file named on the command line, directly, in a folder or in a manifest.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneFile {
    /// The file.
    pub path: PathBuf,
    /// The scene id a USD stage gets: its path below the folder (or the manifest's
    /// folder) it was found in, extension dropped, `/`-separated; the file stem of a file
    /// named directly. A library of `<asset>/room.usda` thus has ids `kitchen_01/room`,
    /// and a flat folder the stems. A leaves file keeps the id it holds.
    pub id: String,
}

impl SceneFile {
    fn below(root: &Path, path: PathBuf) -> SceneFile {
        let rel = path.strip_prefix(root).unwrap_or(&path);
        let mut id: Vec<String> = rel.iter().map(|c| c.to_string_lossy().into_owned()).collect();
        if let Some(last) = id.last_mut() {
            *last = scene_stem(Path::new(last.as_str()));
        }
        SceneFile { id: id.join("/"), path }
    }

    /// A file named directly: its stem is its id.
    pub fn named(path: PathBuf) -> SceneFile {
        SceneFile { id: scene_stem(&path), path }
    }
}

/// A file's name without its extension (`.leaves.json` counts as one).
fn scene_stem(path: &Path) -> String {
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    match name.strip_suffix(".leaves.json") {
        Some(stem) => stem.to_owned(),
        None => path.file_stem().map(|n| n.to_string_lossy().into_owned()).unwrap_or(name),
    }
}

/// Expands folders (of any depth) and manifests into the files they name, in a stable order.
pub fn expand(inputs: &[PathBuf]) -> Result<Vec<SceneFile>> {
    let mut out = Vec::new();
    for input in inputs {
        if input.is_dir() {
            let manifest = input.join("manifest.json");
            if manifest.is_file() {
                out.extend(from_manifest(&manifest)?);
            } else {
                let mut found = Vec::new();
                walk(input, &mut found)?;
                found.sort();
                out.extend(found.into_iter().map(|p| SceneFile::below(input, p)));
            }
        } else if input.file_name().is_some_and(|n| n == "manifest.json") {
            out.extend(from_manifest(input)?);
        } else if input.exists() {
            out.push(SceneFile::named(input.clone()));
        } else {
            return Err(BadInput(format!("{}: no such file or folder", input.display())).into());
        }
    }
    Ok(out)
}

fn walk(dir: &Path, out: &mut Vec<PathBuf>) -> Result<()> {
    for entry in std::fs::read_dir(dir).with_context(|| format!("{}: cannot list folder", dir.display()))? {
        let path = entry?.path();
        if path.is_dir() {
            walk(&path, out)?;
        } else if is_usd(&path) || path.to_string_lossy().ends_with(".leaves.json") {
            out.push(path);
        }
    }
    Ok(())
}

/// The scenes a manifest lists (a dataset manifest, or one path per line).
fn from_manifest(manifest: &Path) -> Result<Vec<SceneFile>> {
    let entries = scenegrammar::batch::plan::manifest_entries(manifest).map_err(|e| BadInput(e.to_string()))?;
    let dir = manifest.parent().unwrap_or(Path::new(""));
    Ok(entries.into_iter().map(|(input, _, _)| SceneFile::below(dir, input)).collect())
}

/// What a command does with a scene it cannot read.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Unreadable {
    /// Stop with its error (one scene, or `--strict`).
    Fail,
    /// Say why and go on with the others (training and evaluation over a library).
    Skip,
}

impl Unreadable {
    /// Skip, for a library of several files, unless `--strict` asks to fail.
    pub fn in_library(files: &[SceneFile], bridge: &Bridge) -> Unreadable {
        if bridge.is_strict() || files.len() < 2 {
            Unreadable::Fail
        } else {
            Unreadable::Skip
        }
    }
}

/// Reads scenes: leaves files directly, USD stages through one bridge export. Before
/// anything is written, `outputs` are checked against every input and every file a USD
/// input depends on (`scenegrammar::guard`): a command never writes over what it reads.
/// With [`Unreadable::Skip`], a scene that cannot be read is reported
/// (`warning: <file>: skipped: <why>`) and left out. Each scene comes with its file.
pub fn load_scenes(
    files: &[SceneFile],
    bridge: &Bridge,
    outputs: &[&Path],
    limits: Option<&Limits>,
    unreadable: Unreadable,
) -> Result<Vec<(PathBuf, Scene)>> {
    let paths: Vec<&Path> = files.iter().map(|f| f.path.as_path()).collect();
    let mut protected = Protected::inputs(&paths);
    check_outputs(&protected, outputs)?;
    let stages: Vec<(&Path, &str)> =
        files.iter().filter(|f| is_usd(&f.path)).map(|f| (f.path.as_path(), f.id.as_str())).collect();
    let tmp = tempfile::tempdir().context("cannot create a temporary folder")?;
    let exported = if stages.is_empty() { Vec::new() } else { bridge.export(&stages, tmp.path(), limits)? };
    let failures: Vec<&StageFailure> = exported.iter().filter_map(|e| e.as_ref().err()).collect();
    if unreadable == Unreadable::Fail && !failures.is_empty() {
        // A bug of the bridge is exit 1; bad input, every file's problem at once, exit 2.
        if let Some(bug) = failures.iter().find(|f| f.internal) {
            return Err(BridgeError::from((*bug).clone()).into());
        }
        return Err(BadInput(failures.iter().map(|f| f.error.as_str()).collect::<Vec<_>>().join("; ")).into());
    }
    for ((stage, _), e) in stages.iter().zip(&exported) {
        for dep in e.iter().flat_map(|e| &e.depends_on) {
            protected.add_dependency(dep, stage);
        }
    }
    check_outputs(&protected, outputs)?;
    let mut exported = exported.into_iter();
    let mut scenes = Vec::with_capacity(files.len());
    for f in files {
        let read = if is_usd(&f.path) {
            match exported.next().expect("one outcome per stage") {
                Ok(e) => leaves::read_exported(&e.leaves, &f.path).map_err(anyhow::Error::from),
                Err(failure) => Err(anyhow::anyhow!(failure.error)),
            }
        } else {
            leaves::read(&f.path).map_err(anyhow::Error::from)
        };
        match (read, unreadable) {
            (Ok(mut scene), _) => {
                if is_usd(&f.path) && scene.source.path.is_none() {
                    scene.source.path = Some(f.path.display().to_string());
                }
                scenes.push((f.path.clone(), scene));
            }
            (Err(e), Unreadable::Fail) => return Err(e),
            (Err(e), Unreadable::Skip) => eprintln!("warning: {}: skipped: {}", f.path.display(), reason(&f.path, &e)),
        }
    }
    Ok(scenes)
}

/// Why `file` was skipped, on one line, without the file's name again in front.
fn reason(file: &Path, e: &anyhow::Error) -> String {
    let text = format!("{e:#}").split_whitespace().collect::<Vec<_>>().join(" ");
    let name = format!("{}: ", file.display());
    text.strip_prefix(&name).map(str::to_owned).unwrap_or(text)
}
