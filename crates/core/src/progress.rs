//! Progress of a long parse, reported through one process-wide sink, as the `log` crate
//! reports messages: the engine says which phase and stage it is in and how far along the
//! stage is; whoever runs it decides whether to show that (the CLI's `parse` draws a bar
//! on a terminal). Without an installed sink every report is a no-op, so evaluations that
//! parse many scenes at once report nothing.

use std::sync::{Arc, RwLock};

/// Where progress goes.
pub trait Sink: Send + Sync {
    /// A phase begins (what the whole command is doing: reading, parsing under one
    /// grammar, writing).
    fn phase(&self, what: &str);
    /// A stage of the phase begins, of `steps` steps (0: not counted).
    fn stage(&self, what: &str, steps: u64);
    /// `done` steps of the current stage are done.
    fn advance(&self, done: u64);
    /// A line for stderr (a warning) while the sink may be drawing there.
    fn line(&self, text: &str) {
        eprintln!("{text}");
    }
}

static SINK: RwLock<Option<Arc<dyn Sink>>> = RwLock::new(None);

/// Sends progress to `sink` until the returned guard is dropped.
#[must_use = "progress goes to the sink only while the guard lives"]
pub fn install(sink: Arc<dyn Sink>) -> Installed {
    *SINK.write().unwrap_or_else(|e| e.into_inner()) = Some(sink);
    Installed(())
}

/// Keeps a sink installed; dropping it uninstalls the sink.
pub struct Installed(());

impl Drop for Installed {
    fn drop(&mut self) {
        *SINK.write().unwrap_or_else(|e| e.into_inner()) = None;
    }
}

fn sink() -> Option<Arc<dyn Sink>> {
    SINK.read().unwrap_or_else(|e| e.into_inner()).clone()
}

/// Reports that a phase begins.
pub fn phase(what: &str) {
    if let Some(s) = sink() {
        s.phase(what);
    }
}

/// Reports that a stage of `steps` steps (0: not counted) begins.
pub fn stage(what: &str, steps: u64) {
    if let Some(s) = sink() {
        s.stage(what, steps);
    }
}

/// Reports `done` steps of the current stage done.
pub fn advance(done: u64) {
    if let Some(s) = sink() {
        s.advance(done);
    }
}

/// Prints a line on stderr (a warning, a verbose note) through the installed sink, so that
/// it does not land inside a progress bar; straight to stderr without one.
pub fn eprint_line(text: &str) {
    match sink() {
        Some(s) => s.line(text),
        None => eprintln!("{text}"),
    }
}
