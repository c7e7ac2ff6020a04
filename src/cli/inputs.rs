//! Turning command-line paths (stages, leaves files, folders, manifests) into scenes.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use scenegrammar::bridge::{is_usd, Bridge};
use scenegrammar::guard::Protected;
use scenegrammar::interchange::leaves;
use scenegrammar::limits::Limits;
use scenegrammar::scene::Scene;

use super::BadInput;

/// Refuses the first output that would replace a protected file (exit 2).
pub fn check_outputs(protected: &Protected, outputs: &[&Path]) -> Result<()> {
    for o in outputs {
        protected.check(o).map_err(|e| BadInput(e.to_string()))?;
    }
    Ok(())
}

/// Expands folders and manifests into the files they name, in a stable order.
pub fn expand(inputs: &[PathBuf]) -> Result<Vec<PathBuf>> {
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
                out.extend(found);
            }
        } else if input.file_name().is_some_and(|n| n == "manifest.json") {
            out.extend(from_manifest(input)?);
        } else if input.exists() {
            out.push(input.clone());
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
fn from_manifest(manifest: &Path) -> Result<Vec<PathBuf>> {
    let entries = scenegrammar::batch::plan::manifest_entries(manifest).map_err(|e| BadInput(e.to_string()))?;
    Ok(entries.into_iter().map(|(input, _, _)| input).collect())
}

/// Reads scenes: leaves files directly, USD stages through one bridge export. Before
/// anything is written, `outputs` are checked against every input and every file a USD
/// input depends on (`scenegrammar::guard`): a command never writes over what it reads.
pub fn load_scenes(paths: &[PathBuf], bridge: &Bridge, outputs: &[&Path], limits: Option<&Limits>) -> Result<Vec<Scene>> {
    let mut protected = Protected::inputs(paths);
    check_outputs(&protected, outputs)?;
    let stages: Vec<PathBuf> = paths.iter().filter(|p| is_usd(p)).cloned().collect();
    let tmp = tempfile::tempdir().context("cannot create a temporary folder")?;
    let exported = if stages.is_empty() { Vec::new() } else { bridge.export(&stages, tmp.path(), limits)? };
    for (stage, e) in stages.iter().zip(&exported) {
        for dep in &e.depends_on {
            protected.add_dependency(dep, stage);
        }
    }
    check_outputs(&protected, outputs)?;
    let mut exported = exported.into_iter();
    paths
        .iter()
        .map(|p| {
            let mut scene = if is_usd(p) {
                leaves::read_exported(&exported.next().expect("one leaves file per stage").leaves, p)?
            } else {
                leaves::read(p)?
            };
            if is_usd(p) && scene.source.path.is_none() {
                scene.source.path = Some(p.display().to_string());
            }
            Ok(scene)
        })
        .collect()
}
