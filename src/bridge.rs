//! Running the usd-core bridge (`usd_plugin/`, Python) as a subprocess, so that USD paths
//! work wherever a leaves or hierarchy file does.

use std::ffi::OsString;
use std::path::{Path, PathBuf};
use std::process::Command;

use crate::limits::Limits;

/// Warnings already printed by this process.
static WARNED: std::sync::Mutex<std::collections::BTreeSet<String>> = std::sync::Mutex::new(std::collections::BTreeSet::new());

/// Environment variable naming the Python interpreter that has usd-core.
pub const PYTHON_ENV: &str = "SCENEGRAMMAR_PYTHON";

/// Why the bridge failed.
#[derive(Debug, thiserror::Error)]
pub enum BridgeError {
    /// No interpreter with usd-core and the bridge could be started.
    #[error("the usd-core bridge is not available with {python}: {why}\n  run scripts/setup, or point --python / ${PYTHON_ENV} at a Python with usd-core and the scenegrammar package")]
    Unavailable {
        /// The interpreter tried.
        python: String,
        /// What went wrong.
        why: String,
    },
    /// The bridge refused its input (exit 2): the message names the file and the problem.
    #[error("{0}")]
    BadInput(String),
    /// The bridge failed otherwise.
    #[error("usd-core bridge failed: {0}")]
    Failed(String),
}

/// Whether a path names a USD stage by its extension.
pub fn is_usd(path: &Path) -> bool {
    matches!(
        path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase).as_deref(),
        Some("usd" | "usda" | "usdc" | "usdz")
    )
}

/// The files one stage depends on, as the bridge lists them (`deps`, `export`).
#[derive(Debug, Clone, PartialEq, serde::Deserialize)]
pub struct Dependencies {
    /// The stage as it was given.
    pub stage: PathBuf,
    /// Absolute paths: the stage's root layer first, then every layer it reaches.
    pub depends_on: Vec<PathBuf>,
}

/// One exported stage.
#[derive(Debug, Clone)]
pub struct Exported {
    /// Its leaves file.
    pub leaves: PathBuf,
    /// The files its stage depends on.
    pub depends_on: Vec<PathBuf>,
}

/// The bridge's JSON lines of dependencies, in stage order; other lines are ignored.
fn parse_dependencies(stdout: &str) -> Vec<Dependencies> {
    stdout.lines().filter_map(|l| serde_json::from_str(l).ok()).collect()
}

/// A located bridge: the interpreter, plus the package path when running from a checkout.
#[derive(Debug, Clone)]
pub struct Bridge {
    python: PathBuf,
    package_dir: Option<PathBuf>,
    strict: bool,
}

impl Bridge {
    /// Finds the interpreter: `explicit`, then `$SCENEGRAMMAR_PYTHON`, then the `.venv` of
    /// the checkout the binary was built in, then `python3`.
    pub fn locate(explicit: Option<&Path>) -> Bridge {
        let checkout = checkout_root();
        let python = explicit
            .map(Path::to_path_buf)
            .or_else(|| std::env::var_os(PYTHON_ENV).map(PathBuf::from))
            .or_else(|| checkout.as_ref().map(|r| r.join(".venv/bin/python")).filter(|p| p.exists()))
            .unwrap_or_else(|| PathBuf::from("python3"));
        let package_dir = checkout.map(|r| r.join("usd_plugin/python")).filter(|p| p.is_dir());
        Bridge { python, package_dir, strict: false }
    }

    /// With `strict`, a warning about an input is an error: the bridge stops at it, exit
    /// 2, before writing anything (`--strict`).
    pub fn strict(self, strict: bool) -> Bridge {
        Bridge { strict, ..self }
    }

    /// Whether warnings are errors.
    pub fn is_strict(&self) -> bool {
        self.strict
    }

    /// `--strict` for the subcommands that read an input, when on.
    fn strictness(&self) -> Option<(&'static str, &'static std::ffi::OsStr)> {
        self.strict.then_some(("--strict", "".as_ref()))
    }

    fn module_command(&self, module: &str) -> Command {
        let mut cmd = Command::new(&self.python);
        if let Some(dir) = &self.package_dir {
            let mut path = std::ffi::OsString::from(dir);
            if let Some(existing) = std::env::var_os("PYTHONPATH") {
                path.push(":");
                path.push(existing);
            }
            cmd.env("PYTHONPATH", path);
        }
        cmd.args(["-m", module]);
        cmd
    }

    /// The interpreter and the bridge's `check`: usd-core's version and the bridge's, as
    /// JSON (`{"usd_core": "26.11", "bridge": "1"}`).
    pub fn check(&self) -> Result<(PathBuf, String), BridgeError> {
        let out = self.run(&["check".into()])?;
        Ok((self.python.clone(), out.trim().to_owned()))
    }

    /// `python -m MODULE` with the package importable, for runners that stream its output
    /// themselves (the Dask batch runner, `scenegrammar.batch`).
    pub fn python_module(&self, module: &str) -> Command {
        self.module_command(module)
    }

    fn run(&self, args: &[std::ffi::OsString]) -> Result<String, BridgeError> {
        self.run_module("scenegrammar.bridge", args)
    }

    fn run_module(&self, module: &str, args: &[std::ffi::OsString]) -> Result<String, BridgeError> {
        let output = self
            .module_command(module)
            .args(args)
            .output()
            .map_err(|e| BridgeError::Unavailable { python: self.python.display().to_string(), why: e.to_string() })?;
        let stderr = String::from_utf8_lossy(&output.stderr);
        // Warnings reach the user on success and on failure alike, once each: export
        // and author open the same stage and would say the same twice.
        for w in stderr.lines().filter(|l| l.starts_with("warning: ")) {
            if WARNED.lock().map_or(true, |mut seen| seen.insert(w.to_owned())) {
                eprintln!("{w}");
            }
        }
        let errors: Vec<&str> = stderr.lines().filter_map(|l| l.strip_prefix("error: ")).collect();
        let other: String = stderr.lines().filter(|l| !l.starts_with("warning: ")).collect::<Vec<_>>().join("\n");
        match output.status.code() {
            Some(0) => Ok(String::from_utf8_lossy(&output.stdout).into_owned()),
            Some(2) if !errors.is_empty() => Err(BridgeError::BadInput(errors.join("; "))),
            Some(2) => Err(BridgeError::BadInput(other.trim().to_owned())),
            _ if other.contains("No module named") => Err(BridgeError::Unavailable {
                python: self.python.display().to_string(),
                why: other.lines().last().unwrap_or_default().to_owned(),
            }),
            _ => Err(BridgeError::Failed(other.trim().to_owned())),
        }
    }

    /// The files each stage depends on (its layers, through sublayers, references and
    /// payloads), in one interpreter start, for [`crate::guard`].
    pub fn dependencies(&self, stages: &[PathBuf]) -> Result<Vec<Dependencies>, BridgeError> {
        if stages.is_empty() {
            return Ok(Vec::new());
        }
        Ok(parse_dependencies(&self.run(&command_line("deps", &[], stages))?))
    }

    /// Exports stages to leaves files in `out_dir` (`<stem>.leaves.json` each), in one
    /// interpreter start; each with the files its stage depends on. `to_parse` is for an
    /// export a parse will read: the bridge stops at the first mesh, triangle, instance or
    /// prim level past a cap, and ignores an annotation that breaks the convention, with a
    /// warning (a parse needs none, and a stray unlabeled mesh in an annotated stage must
    /// not stop it). Without it, such an annotation is refused, for training and evaluation.
    pub fn export(&self, stages: &[PathBuf], out_dir: &Path, to_parse: Option<&Limits>) -> Result<Vec<Exported>, BridgeError> {
        let caps: Vec<(&str, OsString)> = to_parse
            .map(|l| l.bridge_flags().into_iter().map(|(flag, n)| (flag, OsString::from(n.to_string()))).collect())
            .unwrap_or_default();
        let mut opts = vec![("--out-dir", out_dir.as_os_str())];
        opts.extend(caps.iter().map(|(flag, n)| (*flag, n.as_os_str())));
        if to_parse.is_some() {
            opts.push(("--optional-truth", "".as_ref()));
        }
        opts.extend(self.strictness());
        let deps = parse_dependencies(&self.run(&command_line("export", &opts, stages))?);
        Ok(stages
            .iter()
            .map(|s| Exported {
                leaves: out_dir.join(format!("{}.leaves.json", s.file_stem().unwrap_or_default().to_string_lossy())),
                depends_on: deps.iter().find(|d| &d.stage == s).map(|d| d.depends_on.clone()).unwrap_or_default(),
            })
            .collect())
    }

    /// Draws a parse as a PNG (`python -m scenegrammar.render`): `scene` is the leaves
    /// file or stage the hierarchy was parsed from.
    pub fn render(&self, scene: &Path, hierarchy: &Path, out: &Path, width: u32, no_truth: bool) -> Result<(), BridgeError> {
        let width = width.to_string();
        let mut opts = vec![("--output", out.as_os_str()), ("--width", width.as_ref())];
        if no_truth {
            opts.push(("--no-truth", "".as_ref()));
        }
        self.run_module("scenegrammar.render", &command_line("", &opts, &[scene, hierarchy]))?;
        Ok(())
    }

    /// Authors a new labeled stage from `stage` and a hierarchy file, at the time code
    /// recorded in the leaves file the hierarchy was parsed from, if given (as the
    /// in-process `engine.parse_stage` does). The output sublayers `stage`, or with
    /// `self_contained` holds the composed result flattened and names no input layer.
    pub fn author(
        &self,
        stage: &Path,
        hierarchy: &Path,
        leaves: Option<&Path>,
        out: &Path,
        self_contained: bool,
    ) -> Result<(), BridgeError> {
        let mut opts = vec![("--output", out.as_os_str())];
        if let Some(l) = leaves {
            opts.push(("--leaves", l.as_os_str()));
        }
        if self_contained {
            opts.push(("--self-contained", "".as_ref()));
        }
        opts.extend(self.strictness());
        self.run(&command_line("author", &opts, &[stage, hierarchy]))?;
        Ok(())
    }
}

/// A bridge command line that no file name can turn into an option: options as
/// `--flag=value` (a flag alone where the value is empty), then `--`, then the paths, so a
/// file called `-o.usda` stays a file.
fn command_line<P: AsRef<Path>>(subcommand: &str, opts: &[(&str, &std::ffi::OsStr)], paths: &[P]) -> Vec<std::ffi::OsString> {
    let mut args: Vec<std::ffi::OsString> = Vec::new();
    if !subcommand.is_empty() {
        args.push(subcommand.into());
    }
    for (flag, value) in opts {
        let mut a = std::ffi::OsString::from(flag);
        if !value.is_empty() {
            a.push("=");
            a.push(value);
        }
        args.push(a);
    }
    args.push("--".into());
    args.extend(paths.iter().map(|p| p.as_ref().as_os_str().to_owned()));
    args
}

/// The checkout this binary was built from (`target/<profile>/scenegrammar` two levels
/// down), so a fresh clone works after `scripts/setup` without installing anything.
fn checkout_root() -> Option<PathBuf> {
    let exe = std::env::current_exe().ok()?;
    exe.ancestors().skip(1).find(|d| d.join("usd_plugin").is_dir() && d.join("Cargo.toml").is_file()).map(Path::to_path_buf)
}
