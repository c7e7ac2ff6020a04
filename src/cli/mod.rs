//! Command-line layer: flags are parsed here and turned into engine configuration in
//! [`commands`]. Exit codes: 0 success, 1 failure, 2 bad usage or bad input.

mod args;
mod batch;
mod commands;
mod inputs;

use std::process::ExitCode;

use clap::Parser;

/// A failure caused by the input (a file, a flag value): exit code 2.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct BadInput(pub String);

/// Runs the command line and maps errors to exit codes, printing each error once.
pub fn main() -> ExitCode {
    // A closed stdout (`scenegrammar grammar show bedroom | head`) ends the process quietly,
    // as it does every Unix tool, instead of a panic in `println!`. Safe: no thread runs yet,
    // and no child's stdin is a pipe (workers and bridges get /dev/null), so only our own
    // output can raise SIGPIPE.
    #[cfg(unix)]
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    let cli = args::Cli::parse();
    if let Some(threads) = cli.threads {
        // Only fails if a pool already exists, which cannot happen this early.
        let _ = rayon::ThreadPoolBuilder::new().num_threads(threads).build_global();
    }
    match commands::run(cli) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {}", scenegrammar::message::one_line(&format!("{e:#}")));
            if is_bad_input(&e) {
                ExitCode::from(2)
            } else {
                ExitCode::from(1)
            }
        }
    }
}

fn is_bad_input(e: &anyhow::Error) -> bool {
    use scenegrammar::bridge::BridgeError;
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
