//! Batch conversion (issue 8): many stages parsed independently and idempotently into an
//! output folder, with a JSON-lines report that makes runs resumable.
//!
//! `plan` discovers inputs, mirrors their paths under the output folder and gives every
//! file a job key; `report` reads and appends the report (`schemas/batch-report.schema.json`);
//! `attempt` is one file's attempt and its record, for either runner. The runners are
//! outside this crate, since they run processes: the local one in the CLI crate (worker
//! processes converting file after file through [`crate::pipeline::convert`]), the Dask
//! one in Python (`scenegrammar.batch`), which takes its plan from `plan` and converts
//! each file through the same pipeline and attempt in-process (the Python binding crate).

pub mod attempt;
pub mod glob;
pub mod plan;
pub mod report;

pub use plan::{Action, BatchOptions, Counts, Item, OutputFormat, Plan};
pub use report::{FileRecord, Status, SummaryRecord};

/// Why a batch could not be planned or its report could not be used.
#[derive(Debug, thiserror::Error)]
pub enum BatchError {
    /// An input path names nothing.
    #[error("{0}: no such file or folder")]
    Missing(std::path::PathBuf),
    /// A manifest could not be read or has the wrong shape.
    #[error("{path}: {why}")]
    Manifest {
        /// The manifest.
        path: std::path::PathBuf,
        /// What is wrong, with the JSON path or line number.
        why: String,
    },
    /// Two inputs would write the same output.
    #[error("{first} and {second} would both be converted to {output}")]
    OutputClash {
        /// The first input.
        first: std::path::PathBuf,
        /// The second input.
        second: std::path::PathBuf,
        /// The shared output.
        output: std::path::PathBuf,
    },
    /// An output would replace an input or a file an input depends on.
    #[error(transparent)]
    Guard(#[from] crate::guard::GuardError),
    /// A flag value is unusable.
    #[error("{0}")]
    Options(String),
    /// The grammar could not be chosen or loaded.
    #[error(transparent)]
    Grammar(#[from] crate::job::JobError),
    /// Reading or writing a file failed.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: std::path::PathBuf,
        /// The error.
        source: std::io::Error,
    },
}

impl BatchError {
    /// An I/O failure on `path`.
    pub fn io(path: &std::path::Path, source: std::io::Error) -> BatchError {
        BatchError::Io { path: path.to_path_buf(), source }
    }
}

/// Hex SHA-256 of a file's bytes and its length, read in blocks.
pub fn hash_file(path: &std::path::Path) -> std::io::Result<(String, u64)> {
    use sha2::Digest;
    use std::io::Read;
    let mut f = std::fs::File::open(path)?;
    let mut h = sha2::Sha256::new();
    let mut buf = vec![0u8; 1 << 16];
    let mut n = 0u64;
    loop {
        let k = f.read(&mut buf)?;
        if k == 0 {
            break;
        }
        n += k as u64;
        h.update(&buf[..k]);
    }
    Ok((hex(&h.finalize()), n))
}

pub(crate) fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}
