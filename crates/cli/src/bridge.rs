//! Running the usd-core bridge (`usd_plugin/`, Python) as a subprocess, so that USD paths
//! work wherever a leaves or hierarchy file does.

use std::ffi::OsString;
use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, ChildStdout, Command, Stdio};
use std::sync::{Arc, Mutex, PoisonError};

use scenegrammar::interchange::hierarchy::HierarchyFile;
use scenegrammar::limits::Limits;
use scenegrammar::pipeline::{is_usd, ConvertError, Opened, SceneIo};

/// Warnings already printed by this process.
static WARNED: std::sync::Mutex<std::collections::BTreeSet<String>> = std::sync::Mutex::new(std::collections::BTreeSet::new());

/// The UsdSemantics taxonomy of object labels (Isaac Sim's and Replicator's `class`).
pub const DEFAULT_TAXONOMY: &str = "class";

/// The bridge's module; its commands can also run in the long-lived process (`serve`).
const BRIDGE_MODULE: &str = "scenegrammar.bridge";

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

/// What one bridge command exited with and printed, from a process of its own or from
/// the long-lived one.
struct Output {
    code: Option<i32>,
    stdout: String,
    stderr: String,
}

/// The long-lived bridge (`python -m scenegrammar.bridge serve`): one interpreter start
/// and one usd-core import for every command of this process, where each used to start
/// its own (about half a second each).
#[derive(Debug)]
struct Server {
    child: Child,
    requests: ChildStdin,
    replies: BufReader<ChildStdout>,
    /// The end of what it printed on stderr outside a command (a failed start, a crash).
    stderr: scenegrammar::message::Tail,
}

/// A long-lived bridge resident above this after a command is restarted before the next:
/// what usd-core's caches and Python's arenas keep of a huge stage is given back, and a
/// batch's later files do not run close to the worker's memory ceiling.
pub const SERVER_RESTART_BYTES: u64 = 2 << 30;

/// The most of a server's own stderr kept, from its end.
const SERVER_STDERR_TAIL: usize = 16 * 1024;

impl Drop for Server {
    fn drop(&mut self) {
        // Idle between commands, so nothing is cut short.
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// One command's reply from the server.
#[derive(serde::Deserialize)]
struct Reply {
    code: i32,
    stdout: String,
    stderr: String,
}

/// Resident and peak resident bytes of a process (`/proc/PID/status`).
pub fn resident_bytes(pid: u32) -> Option<(u64, u64)> {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    let field = |name: &str| -> Option<u64> {
        let line = status.lines().find(|l| l.starts_with(name))?;
        line[name.len()..].trim().trim_end_matches("kB").trim().parse::<u64>().ok().map(|kb| kb * 1024)
    };
    Some((field("VmRSS:")?, field("VmHWM:")?))
}

/// What one bridge command gave.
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
    /// The long-lived bridge, shared by clones; `None` starts a process per command.
    server: Option<Arc<Mutex<Option<Server>>>>,
    /// Where warnings go instead of stderr (a batch worker's per-file record).
    warnings: Option<Arc<Mutex<Vec<String>>>>,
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
        Bridge {
            python,
            package_dir,
            strict: false,
            taxonomy: DEFAULT_TAXONOMY.into(),
            verbose: false,
            server: None,
            warnings: None,
        }
    }

    /// Runs the bridge's commands in one long-lived process for this bridge and its
    /// clones, started at the first command and again after it dies, or when it holds
    /// more than [`SERVER_RESTART_BYTES`] after a command. Rendering and the review page
    /// still start their own.
    pub fn served(self) -> Bridge {
        Bridge { server: Some(Arc::new(Mutex::new(None))), ..self }
    }

    /// Starts the long-lived bridge now, if this bridge has one and it is not running, so
    /// that its interpreter and usd-core load while the caller does other work (a batch
    /// worker loads its grammars). A start that fails is left to the first command, which
    /// tries again and reports it.
    pub fn warm(&self) {
        if let Some(server) = &self.server {
            let mut slot = server.lock().unwrap_or_else(PoisonError::into_inner);
            if slot.is_none() {
                *slot = self.start_server().ok();
            }
        }
    }

    /// The long-lived bridge's process id, while it runs.
    pub fn server_pid(&self) -> Option<u32> {
        let server = self.server.as_ref()?.lock().unwrap_or_else(PoisonError::into_inner);
        server.as_ref().map(|s| s.child.id())
    }

    /// Warnings go to `sink`, each once, instead of stderr.
    pub fn collect_warnings(self, sink: Arc<Mutex<Vec<String>>>) -> Bridge {
        Bridge { warnings: Some(sink), ..self }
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
        self.run_module(BRIDGE_MODULE, args)
    }

    fn run_module(&self, module: &str, args: &[std::ffi::OsString]) -> Result<String, BridgeError> {
        let run = self.invoke(module, args)?;
        match run.code {
            Some(0) => Ok(run.stdout),
            _ => Err(run.into_error()),
        }
    }

    /// Runs `python -m module args` (or the long-lived bridge's same command), passing its
    /// warnings on to the user.
    fn invoke(&self, module: &str, args: &[std::ffi::OsString]) -> Result<Run, BridgeError> {
        let started = std::time::Instant::now();
        let served = self.server.as_ref().filter(|_| module == BRIDGE_MODULE);
        let argv: Option<Vec<&str>> = args.iter().map(|a| a.to_str()).collect();
        let (output, how) = match (served, argv) {
            (Some(server), Some(argv)) => (self.request(server, &argv)?, "served "),
            // A path that is not UTF-8 cannot travel in JSON: a process of its own.
            _ => (self.spawn(module, args)?, ""),
        };
        if self.verbose {
            let shown: Vec<String> = args.iter().map(|a| a.to_string_lossy().into_owned()).collect();
            scenegrammar::progress::eprint_line(&format!(
                "bridge: {how}{} -m {module} {} (exit {}, {:.2} s)",
                self.python.display(),
                shown.join(" "),
                output.code.map_or("signal".to_owned(), |c| c.to_string()),
                started.elapsed().as_secs_f64()
            ));
        }
        // Warnings reach the user on success and on failure alike, once each: export
        // and author open the same stage and would say the same twice.
        for w in output.stderr.lines().filter(|l| l.starts_with("warning: ")) {
            match &self.warnings {
                Some(sink) => {
                    let mut seen = sink.lock().unwrap_or_else(PoisonError::into_inner);
                    if !seen.iter().any(|s| s == w) {
                        seen.push(w.to_owned());
                    }
                }
                None => {
                    if WARNED.lock().map_or(true, |mut seen| seen.insert(w.to_owned())) {
                        scenegrammar::progress::eprint_line(w);
                    }
                }
            }
        }
        let stderr = &output.stderr;
        let run = Run {
            code: output.code,
            stdout: output.stdout.clone(),
            errors: stderr.lines().filter_map(|l| l.strip_prefix("error: ")).map(str::to_owned).collect(),
            other: stderr.lines().filter(|l| !l.starts_with("warning: ")).collect::<Vec<_>>().join("\n").trim().to_owned(),
            python: self.python.display().to_string(),
        };
        if run.code != Some(0) && run.other.contains("No module named") {
            return Err(run.into_error());
        }
        Ok(run)
    }

    fn unavailable(&self, why: impl std::fmt::Display) -> BridgeError {
        BridgeError::Unavailable { python: self.python.display().to_string(), why: why.to_string() }
    }

    /// A process of its own for one command.
    fn spawn(&self, module: &str, args: &[std::ffi::OsString]) -> Result<Output, BridgeError> {
        let output = self.module_command(module).args(args).output().map_err(|e| self.unavailable(e))?;
        Ok(Output {
            code: output.status.code(),
            stdout: String::from_utf8_lossy(&output.stdout).into_owned(),
            stderr: String::from_utf8_lossy(&output.stderr).into_owned(),
        })
    }

    fn start_server(&self) -> Result<Server, BridgeError> {
        let mut child = self
            .module_command(BRIDGE_MODULE)
            .arg("serve")
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .map_err(|e| self.unavailable(e))?;
        let (Some(requests), Some(replies), Some(err)) = (child.stdin.take(), child.stdout.take(), child.stderr.take()) else {
            return Err(BridgeError::Failed("the bridge server's pipes were not opened".into()));
        };
        let stderr = scenegrammar::message::Tail::read(err, SERVER_STDERR_TAIL);
        Ok(Server { child, requests, replies: BufReader::new(replies), stderr })
    }

    /// One command through the long-lived bridge. A server that died gives what a process
    /// of its own would have (its exit and its stderr) and is started again next time.
    fn request(&self, server: &Mutex<Option<Server>>, argv: &[&str]) -> Result<Output, BridgeError> {
        let mut slot = server.lock().unwrap_or_else(PoisonError::into_inner);
        if slot.as_mut().is_some_and(|s| !matches!(s.child.try_wait(), Ok(None))) {
            *slot = None;
        }
        if slot.is_none() {
            *slot = Some(self.start_server()?);
        }
        let s = slot.as_mut().expect("started above");
        let line = serde_json::json!({ "argv": argv }).to_string();
        let mut reply = String::new();
        let sent = writeln!(s.requests, "{line}").and_then(|()| s.requests.flush());
        let read = sent.and_then(|()| s.replies.read_line(&mut reply));
        let output = match read {
            Ok(1..) => {
                let r: Reply = serde_json::from_str(&reply)
                    .map_err(|e| BridgeError::Failed(format!("the bridge server replied {reply:?}: {e}")))?;
                Output { code: Some(r.code), stdout: r.stdout, stderr: r.stderr }
            }
            _ => {
                // It died mid-command: its exit status and last words are the command's.
                let mut dead = slot.take().expect("running above");
                let status = dead.child.wait().map_err(|e| BridgeError::Failed(format!("the bridge server: {e}")))?;
                let mut stderr = dead.stderr.take_all();
                if let Some(sig) = std::os::unix::process::ExitStatusExt::signal(&status) {
                    stderr.push_str(&format!("\nthe bridge process was killed by signal {sig} during {}", argv[0]));
                }
                return Ok(Output { code: status.code(), stdout: String::new(), stderr });
            }
        };
        if resident_bytes(s.child.id()).is_some_and(|(rss, _)| rss > SERVER_RESTART_BYTES) {
            *slot = None;
        }
        Ok(output)
    }

    /// The files each stage depends on (its layers, through sublayers, references and
    /// payloads), in one interpreter start, for [`scenegrammar::guard`].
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
        let run = self.invoke(BRIDGE_MODULE, &command_line::<&Path>("export", &opts, &[]))?;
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

/// The bridge as a conversion's usd-core side: a stage exported to a leaves file in a
/// temporary folder, which authoring reads again instead of the stage's meshes; a leaves
/// file read as it is, authored over the stage it records.
impl SceneIo for Bridge {
    /// The temporary folder and the leaves file.
    type Read = (tempfile::TempDir, PathBuf);

    fn read(&self, input: &Path, limits: &Limits) -> Result<Opened<Self::Read>, ConvertError> {
        let tmp = tempfile::tempdir().map_err(ConvertError::Temp)?;
        if !is_usd(input) {
            let scene = scenegrammar::interchange::leaves::read(input).map_err(ConvertError::io)?;
            let stage = scene.source.path.as_ref().map(PathBuf::from);
            return Ok(Opened { scene, stage, depends_on: Vec::new(), read: (tmp, input.to_path_buf()) });
        }
        let stem = input.file_stem().unwrap_or_default().to_string_lossy();
        let exported = self.export(&[(input, &stem)], tmp.path(), Some(limits)).map_err(ConvertError::io)?.remove(0);
        let exported = exported.map_err(|f| ConvertError::io(BridgeError::from(f)))?;
        let scene = scenegrammar::interchange::leaves::read_exported(&exported.leaves, input).map_err(ConvertError::io)?;
        let stage = Some(input.to_path_buf());
        Ok(Opened { scene, stage, depends_on: exported.depends_on, read: (tmp, exported.leaves) })
    }

    fn author(
        &self,
        stage: &Path,
        (tmp, leaves): &Self::Read,
        hierarchy: &HierarchyFile,
        output: &Path,
        self_contained: bool,
    ) -> Result<(), ConvertError> {
        let file = tmp.path().join("hierarchy.json");
        scenegrammar::interchange::hierarchy::write(&file, hierarchy)?;
        Bridge::author(self, stage, &file, Some(leaves), output, self_contained).map_err(ConvertError::io)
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
