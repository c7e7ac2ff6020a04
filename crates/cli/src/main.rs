//! The `scenegrammar` command: a thin layer over the `scenegrammar` crate. Flags are parsed
//! here ([`args`]) and turned into engine configuration ([`commands`]); the usd-core bridge
//! process ([`bridge`]), the batch runner and its workers ([`batch`]) and the benchmark
//! figures ([`bench`]) are this crate's, since they run processes. Exit codes: 0 success,
//! 1 failure, 2 bad usage or bad input.

mod args;
mod batch;
mod bench;
mod bridge;
mod commands;
mod inputs;
mod progress;

use std::process::ExitCode;

use clap::{CommandFactory, FromArgMatches, Parser};

use std::sync::atomic::{AtomicBool, Ordering};

/// `-q`: no progress or summary lines on stderr.
static QUIET: AtomicBool = AtomicBool::new(false);
/// `--json`: the result or the error as one JSON object on stdout.
static JSON: AtomicBool = AtomicBool::new(false);

/// Whether `-q` was given.
pub fn quiet() -> bool {
    QUIET.load(Ordering::Relaxed)
}

/// Whether `--json` was given.
pub fn json() -> bool {
    JSON.load(Ordering::Relaxed)
}

/// Prints a command's `--json` result: one pretty-printed object on stdout.
pub fn print_json(v: &impl serde::Serialize) -> anyhow::Result<()> {
    println!("{}", serde_json::to_string_pretty(v)?);
    Ok(())
}

/// A progress or summary line on stderr, unless `-q`.
macro_rules! note {
    ($($arg:tt)*) => {
        if !$crate::quiet() {
            eprintln!($($arg)*);
        }
    };
}
pub(crate) use note;

/// A failure caused by the input (a file, a flag value): exit code 2.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct BadInput(pub String);

/// Runs the command line and maps errors to exit codes, printing each error once.
fn main() -> ExitCode {
    // A closed stdout (`scenegrammar grammar show bedroom | head`) ends the process quietly,
    // as it does every Unix tool, instead of a panic in `println!`. Safe: no thread runs yet,
    // and no child's stdin is a pipe (workers and bridges get /dev/null), so only our own
    // output can raise SIGPIPE.
    #[cfg(unix)]
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    let cli = if std::env::args_os().skip(1).any(|a| a == "--version") {
        // Only `--version` pays for loading the grammars and starting Python.
        let command = args::Cli::command().long_version(&*Box::leak(long_version().into_boxed_str()));
        args::Cli::from_arg_matches(&command.get_matches()).unwrap_or_else(|e| e.exit())
    } else {
        match args::Cli::try_parse() {
            Ok(cli) => cli,
            // A usage error is an error like any other under `--json` (clap has not parsed
            // the flag yet); help and the version print as they always do.
            Err(e) if e.use_stderr() && std::env::args_os().any(|a| a == "--json") => {
                let text = e.to_string();
                let _ = print_json(&error_json(text.lines().next().unwrap_or_default(), 2));
                e.exit()
            }
            Err(e) => e.exit(),
        }
    };
    QUIET.store(cli.quiet, Ordering::Relaxed);
    JSON.store(cli.json, Ordering::Relaxed);
    if let Some(threads) = cli.threads {
        // Only fails if a pool already exists, which cannot happen this early.
        let _ = rayon::ThreadPoolBuilder::new().num_threads(threads).build_global();
    }
    match commands::run(cli) {
        Ok(code) => code,
        Err(e) => {
            let message = scenegrammar::message::one_line(&format!("{e:#}"));
            eprintln!("error: {message}");
            let code = if is_bad_input(&e) { 2 } else { 1 };
            if json() {
                let _ = print_json(&error_json(&message, code));
            }
            ExitCode::from(code)
        }
    }
}

/// The `--json` form of an error: what went wrong, the exit code, and whose fault it was
/// (`bad_input`: the input or the flags, exit 2; `failure`: ours or the system's, exit 1).
fn error_json(message: &str, exit_code: u8) -> serde_json::Value {
    let message = message.trim().trim_start_matches("error: ").trim();
    let kind = if exit_code == 2 { "bad_input" } else { "failure" };
    serde_json::json!({"error": {"message": message, "exit_code": exit_code, "kind": kind}})
}

/// `--version`: the tool's version, the ids of the embedded grammars (what a parse's
/// provenance names) and the usd-core the bridge would use, or why there is none; `-V`
/// stays the one-line version.
fn long_version() -> String {
    let mut out = format!("{}\n", env!("CARGO_PKG_VERSION"));
    for t in scenegrammar::defaults::scene_types() {
        let id = match scenegrammar::defaults::grammar(t) {
            Some(Ok(g)) => g.id,
            _ => "unreadable".to_owned(),
        };
        out.push_str(&format!("grammar {t} {id}\n"));
    }
    // `--python` is honoured as by every subcommand (clap has not parsed it yet).
    let args: Vec<std::ffi::OsString> = std::env::args_os().collect();
    let python = args.iter().enumerate().find_map(|(i, a)| match a.to_str()?.strip_prefix("--python") {
        Some("") => args.get(i + 1).map(std::path::PathBuf::from),
        Some(v) => v.strip_prefix('=').map(std::path::PathBuf::from),
        None => None,
    });
    match crate::bridge::Bridge::locate(python.as_deref()).check() {
        Ok((python, versions)) => {
            let v: serde_json::Value = serde_json::from_str(&versions).unwrap_or_default();
            let field = |k: &str| v[k].as_str().unwrap_or("unknown").to_owned();
            out.push_str(&format!("usd-core {}, bridge {} ({})", field("usd_core"), field("bridge"), python.display()));
        }
        Err(e) => out.push_str(&format!("bridge unavailable: {}", scenegrammar::message::one_line(&e.to_string()))),
    }
    out
}

fn is_bad_input(e: &anyhow::Error) -> bool {
    use crate::bridge::BridgeError;
    use scenegrammar::grammar::GrammarError;
    e.chain().any(|c| {
        c.is::<BadInput>()
            || c.is::<scenegrammar::interchange::InterchangeError>()
            || matches!(c.downcast_ref::<BridgeError>(), Some(BridgeError::BadInput(_)))
            || matches!(
                c.downcast_ref::<GrammarError>(),
                Some(
                    GrammarError::Integrity { .. }
                        | GrammarError::Interchange(_)
                        | GrammarError::KindConflict { .. }
                        | GrammarError::Recursive { .. }
                        | GrammarError::MixedSceneTypes(_)
                        | GrammarError::NoTrainingData(_)
                )
            )
            || matches!(
                c.downcast_ref::<scenegrammar::parse::ParseError>(),
                Some(scenegrammar::parse::ParseError::TooLarge { .. } | scenegrammar::parse::ParseError::OverMemory { .. })
            )
    })
}
