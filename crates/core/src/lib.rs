//! scenegrammar: consistent, labeled scene hierarchies from raw 3D scenes, after
//! Liu et al., "Creating Consistent Scene Graphs Using a Probabilistic Grammar" (2014).
//!
//! Data flow: `interchange` reads leaves files into a [`scene::Scene`]; `descriptor`
//! summarises leaves and groups (Appendices A, B); `grammar` learns the model (Sec. 4) and
//! scores hierarchies (Eq. 2-9); `parse` finds the lowest-energy hierarchy (Sec. 5);
//! `baseline` holds the paper's comparison methods; `interchange` writes the result;
//! `job` and `pipeline` are one parse job and one file's conversion, behind a
//! `pipeline::SceneIo` that the CLI crate (a usd-core bridge process) and the Python
//! binding crate (usd-core in-process) implement. This crate runs no process and links
//! no Python: the algorithm, its files and the batch plan and report.
#![warn(missing_docs)]

pub mod baseline;
pub mod batch;
pub mod calibrate;
pub mod defaults;
pub mod density;
pub mod descriptor;
pub mod eval;
pub mod experiment;
pub mod grammar;
pub mod guard;
pub mod interchange;
pub mod job;
pub mod limits;
pub mod mesh;
pub mod message;
pub mod parse;
pub mod pipeline;
pub mod progress;
pub mod scene;

/// The engine's version, recorded in every file it writes.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");
