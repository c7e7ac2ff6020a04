//! Running the usd-core bridge (`usd_plugin/`, Python) as a subprocess, so that USD paths
//! work wherever a leaves or hierarchy file does.

use std::ffi::OsString;
use std::path::{Path, PathBuf};
use std::process::Command;

use crate::limits::Limits;

/// Warnings already printed by this process.
static WARNED: std::sync::Mutex<std::collections::BTreeSet<String>> = std::sync::Mutex::new(std::collections::BTreeSet::new());

/// The UsdSemantics taxonomy of object labels (Isaac Sim's and Replicator's `class`).
pub const DEFAULT_TAXONOMY: &str = "class";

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

/// Why one stage of an export has no leaves file, as the bridge says it (a JSON line).
#[derive(Debug, Clone, PartialEq, serde::Deserialize)]
pub struct StageFailure {
    /// The stage as it was given.
    pub stage: PathBuf,
    /// The file and the problem, one line.
    pub error: String,
    /// A bug of the bridge rather than bad input.
    pub internal: bool,
}

impl From<StageFailure> for BridgeError {
    fn from(f: StageFailure) -> Self {
        if f.internal {
            BridgeError::Failed(f.error)
        } else {
            BridgeError::BadInput(f.error)
        }
    }
}

/// What one bridge process gave.
struct Run {
    code: Option<i32>,
    stdout: String,
    /// Its `error:` lines, without the prefix.
    errors: Vec<String>,
    /// Its standard error without the warnings.
    other: String,
    python: String,
}

impl Run {
    /// The error of a run that did not succeed.
    fn into_error(self) -> BridgeError {
        match self.code {
            Some(2) if !self.errors.is_empty() => BridgeError::BadInput(self.errors.join("; ")),
            Some(2) => BridgeError::BadInput(self.other),
            _ if self.other.contains("No module named") => {
                BridgeError::Unavailable { python: self.python, why: self.other.lines().last().unwrap_or_default().to_owned() }
            }
            _ => BridgeError::Failed(self.other),
        }
    }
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
    taxonomy: String,
    verbose: bool,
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
        Bridge { python, package_dir, strict: false, taxonomy: DEFAULT_TAXONOMY.into(), verbose: false }
    }

    /// With `verbose`, each bridge call is reported on stderr with its time (`-v`).
    pub fn verbose(self, verbose: bool) -> Bridge {
        Bridge { verbose, ..self }
    }

    /// The UsdSemantics taxonomy annotations are read in (`--taxonomy`), beside
    /// `semantic:label` and the legacy `SemanticsAPI`.
    pub fn taxonomy(self, taxonomy: &str) -> Bridge {
        Bridge { taxonomy: taxonomy.into(), ..self }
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
        let run = self.invoke(module, args)?;
        match run.code {
            Some(0) => Ok(run.stdout),
            _ => Err(run.into_error()),
        }
    }

    /// Runs `python -m module args`, passing its warnings on to the user.
    fn invoke(&self, module: &str, args: &[std::ffi::OsString]) -> Result<Run, BridgeError> {
        let started = std::time::Instant::now();
        let output = self
            .module_command(module)
            .args(args)
            .output()
            .map_err(|e| BridgeError::Unavailable { python: self.python.display().to_string(), why: e.to_string() })?;
        if self.verbose {
            let shown: Vec<String> = args.iter().map(|a| a.to_string_lossy().into_owned()).collect();
            crate::progress::eprint_line(&format!(
                "bridge: {} -m {module} {} (exit {}, {:.2} s)",
                self.python.display(),
                shown.join(" "),
                output.status.code().map_or("signal".to_owned(), |c| c.to_string()),
                started.elapsed().as_secs_f64()
            ));
        }
        let stderr = String::from_utf8_lossy(&output.stderr);
        // Warnings reach the user on success and on failure alike, once each: export
        // and author open the same stage and would say the same twice.
        for w in stderr.lines().filter(|l| l.starts_with("warning: ")) {
            if WARNED.lock().map_or(true, |mut seen| seen.insert(w.to_owned())) {
                crate::progress::eprint_line(w);
            }
        }
        let run = Run {
            code: output.status.code(),
            stdout: String::from_utf8_lossy(&output.stdout).into_owned(),
            errors: stderr.lines().filter_map(|l| l.strip_prefix("error: ")).map(str::to_owned).collect(),
            other: stderr.lines().filter(|l| !l.starts_with("warning: ")).collect::<Vec<_>>().join("\n").trim().to_owned(),
            python: self.python.display().to_string(),
        };
        if run.code != Some(0) && run.other.contains("No module named") {
            return Err(run.into_error());
        }
        Ok(run)
    }

    /// The files each stage depends on (its layers, through sublayers, references and
    /// payloads), in one interpreter start, for [`crate::guard`].
    pub fn dependencies(&self, stages: &[PathBuf]) -> Result<Vec<Dependencies>, BridgeError> {
        if stages.is_empty() {
            return Ok(Vec::new());
        }
        Ok(parse_dependencies(&self.run(&command_line("deps", &[], stages))?))
    }

    /// Exports stages, each `(stage, scene id)`, to leaves files in `out_dir`, in one
    /// interpreter start: per stage, its leaves file and the files the stage depends on,
    /// or why it could not be exported (the bridge goes on with the others). The files
    /// are numbered, so stages of the same name in different folders (a library of
    /// `<asset>/room.usda`) do not collide. `to_parse` is for an export a parse will read:
    /// the bridge stops at the first mesh, triangle, instance or prim level past a cap,
    /// and ignores an annotation that breaks the convention, with a warning (a parse needs
    /// none, and a stray unlabeled mesh in an annotated stage must not stop it). Without
    /// it, such an annotation is refused, for training and evaluation.
    pub fn export(
        &self,
        stages: &[(&Path, &str)],
        out_dir: &Path,
        to_parse: Option<&Limits>,
    ) -> Result<Vec<Result<Exported, StageFailure>>, BridgeError> {
        let outputs: Vec<PathBuf> = (0..stages.len()).map(|i| out_dir.join(format!("{i:06}.leaves.json"))).collect();
        let entries: Vec<serde_json::Value> = stages
            .iter()
            .zip(&outputs)
            .map(|((stage, id), out)| serde_json::json!({"stage": stage, "output": out, "scene_id": id}))
            .collect();
        let manifest = out_dir.join("export-manifest.json");
        std::fs::write(&manifest, serde_json::to_vec(&entries).expect("paths and ids serialize"))
            .map_err(|e| BridgeError::Failed(format!("{}: cannot write: {e}", manifest.display())))?;
        let caps: Vec<(&str, OsString)> = to_parse
            .map(|l| l.bridge_flags().into_iter().map(|(flag, n)| (flag, OsString::from(n.to_string()))).collect())
            .unwrap_or_default();
        let mut opts = vec![("--manifest", manifest.as_os_str()), ("--taxonomy", self.taxonomy.as_ref())];
        opts.extend(caps.iter().map(|(flag, n)| (*flag, n.as_os_str())));
        if to_parse.is_some() {
            opts.push(("--optional-truth", "".as_ref()));
        }
        opts.extend(self.strictness());
        let run = self.invoke("scenegrammar.bridge", &command_line::<&Path>("export", &opts, &[]))?;
        let deps = parse_dependencies(&run.stdout);
        let failures: Vec<StageFailure> = run.stdout.lines().filter_map(|l| serde_json::from_str(l).ok()).collect();
        let outcomes: Vec<Result<Exported, StageFailure>> = stages
            .iter()
            .zip(outputs)
            .map(|((stage, _), leaves)| {
                if let Some(f) = failures.iter().find(|f| f.stage.as_path() == *stage) {
                    return Err(f.clone());
                }
                if !leaves.is_file() {
                    return Err(StageFailure { stage: stage.to_path_buf(), error: run.other.clone(), internal: true });
                }
                let depends_on =
                    deps.iter().find(|d| d.stage.as_path() == *stage).map(|d| d.depends_on.clone()).unwrap_or_default();
                Ok(Exported { leaves, depends_on })
            })
            .collect();
        if run.code != Some(0) && outcomes.iter().all(Result::is_ok) {
            return Err(run.into_error());
        }
        Ok(outcomes)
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

    /// Writes the review page over `inputs` (`python -m scenegrammar.review`); returns what
    /// it printed: `{"output", "scenes", "nodes", "bytes"}`.
    pub fn review(
        &self,
        inputs: &[PathBuf],
        scenes: &[PathBuf],
        out: &Path,
        title: Option<&str>,
        max_triangles: u64,
    ) -> Result<serde_json::Value, BridgeError> {
        let max_triangles = max_triangles.to_string();
        let mut opts = vec![("--output", out.as_os_str()), ("--max-triangles", max_triangles.as_ref())];
        opts.extend(scenes.iter().map(|d| ("--scenes", d.as_os_str())));
        if let Some(t) = title {
            opts.push(("--title", t.as_ref()));
        }
        let stdout = self.run_module("scenegrammar.review", &command_line("", &opts, inputs))?;
        serde_json::from_str(stdout.trim()).map_err(|e| BridgeError::Failed(format!("review printed {stdout:?}: {e}")))
    }

    /// Writes `out`: the labeled `stage` with the labels of `corrections` (a JSON object
    /// of prim paths to labels) applied; returns `{"out", "corrected", "changed"}`.
    pub fn correct(
        &self,
        stage: &Path,
        corrections: &Path,
        out: &Path,
        self_contained: bool,
    ) -> Result<serde_json::Value, BridgeError> {
        let mut opts = vec![("--output", out.as_os_str())];
        if self_contained {
            opts.push(("--self-contained", "".as_ref()));
        }
        opts.extend(self.strictness());
        let stdout = self.run(&command_line("correct", &opts, &[stage, corrections]))?;
        serde_json::from_str(stdout.trim()).map_err(|e| BridgeError::Failed(format!("correct printed {stdout:?}: {e}")))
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
