//! The `scenegrammar` command: glue over the library (see `scenegrammar --help`).

mod cli;

use std::process::ExitCode;

fn main() -> ExitCode {
    cli::main()
}
