//! Reading and writing the versioned JSON files of `schemas/`. The serde structs here
//! mirror the schemas; the engine's own types live in `scene`, `grammar` and `parse`.
//! Every error names the file, the JSON path and the problem.

pub mod hierarchy;
pub mod leaves;
pub mod packed;

use std::io::Write;
use std::path::Path;

use serde::de::DeserializeOwned;
use serde::Serialize;

/// Why a file could not be read or written.
#[derive(Debug, thiserror::Error)]
pub enum InterchangeError {
    /// The file could not be opened or read.
    #[error("{file}: cannot read: {io}")]
    Read {
        /// The file.
        file: String,
        /// The I/O error. In the message rather than the error chain (not `source`),
        /// so that `{:#}` does not print it twice.
        io: std::io::Error,
    },
    /// The file could not be written (nothing partial is left behind).
    #[error("{file}: cannot write: {io}")]
    Write {
        /// The file.
        file: String,
        /// The I/O error (in the message, as for `Read`).
        io: std::io::Error,
    },
    /// The file is not a file of the expected kind and version.
    #[error("{file}: format {found:?} is not {expected:?} (is this the right kind of file, from a compatible version?)")]
    Format {
        /// The file.
        file: String,
        /// The `format` field found.
        found: String,
        /// The format this build reads.
        expected: &'static str,
    },
    /// The file is malformed at a JSON path.
    #[error("{file}: at {path}: {problem}")]
    Invalid {
        /// The file.
        file: String,
        /// JSON path of the offending value, e.g. `leaves[3].triangles[7]`.
        path: String,
        /// What is wrong.
        problem: String,
    },
}

impl InterchangeError {
    pub(crate) fn invalid(file: &Path, path: impl Into<String>, problem: impl Into<String>) -> Self {
        InterchangeError::Invalid { file: file.display().to_string(), path: path.into(), problem: problem.into() }
    }
}

#[derive(serde::Deserialize)]
struct FormatOnly {
    format: Option<serde_json::Value>,
}

/// A file type with a `format` field naming its kind and version.
pub(crate) trait Versioned {
    /// The file's `format` value.
    fn format(&self) -> &str;
}

/// Reads a JSON file into `T`, checking its `format` field first so that a file of another
/// kind or version is named as such rather than as a confusing field error.
pub(crate) fn read_json<T: DeserializeOwned + Versioned>(file: &Path, expected: &'static str) -> Result<T, InterchangeError> {
    let text = std::fs::read_to_string(file).map_err(|io| InterchangeError::Read { file: file.display().to_string(), io })?;
    parse_json(file, &text, expected)
}

/// Parses JSON text (see [`read_json`]); `file` is only used in messages. A well-formed
/// file of the expected format is read in one untracked pass; any other is read again
/// the slow way, which finds the same value or names the problem: its format first, then
/// the JSON path of the first bad value (on a 3.8 MB embedded grammar the two checking
/// passes took three times the one).
pub(crate) fn parse_json<T: DeserializeOwned + Versioned>(
    file: &Path,
    text: &str,
    expected: &'static str,
) -> Result<T, InterchangeError> {
    // serde reads a struct from an array too: only an object may take the quick pass.
    if text.trim_start().starts_with('{') {
        if let Ok(value) = serde_json::from_str::<T>(text) {
            if value.format() == expected {
                return Ok(value);
            }
        }
    }
    let syntax = |e: serde_json::Error| {
        let hint = non_finite_hint(text, &e);
        InterchangeError::invalid(file, format!("line {} column {}", e.line(), e.column()), format!("not valid JSON: {e}{hint}"))
    };
    // serde reads a struct from an array too, which would take a whole document wrapped in
    // `[...]` for its `format` field.
    if !text.trim_start().starts_with('{') {
        if let Ok(value) = serde_json::from_str::<serde_json::Value>(text) {
            let found = match value {
                serde_json::Value::Array(_) => "an array",
                serde_json::Value::String(_) => "a string",
                serde_json::Value::Number(_) => "a number",
                _ => "a boolean or null",
            };
            return Err(InterchangeError::invalid(
                file,
                "$",
                format!("expected a JSON object (a {expected} file), found {found}"),
            ));
        }
    }
    match serde_json::from_str::<FormatOnly>(text) {
        Err(e) if e.is_syntax() || e.is_eof() => return Err(syntax(e)),
        Err(e) => return Err(InterchangeError::invalid(file, "$", format!("{e}"))),
        Ok(FormatOnly { format: None }) => {
            return Err(InterchangeError::invalid(file, "format", "missing field (expected \"".to_owned() + expected + "\")"))
        }
        Ok(FormatOnly { format: Some(f) }) if f.as_str() != Some(expected) => {
            return Err(InterchangeError::Format {
                file: file.display().to_string(),
                found: f.as_str().map(str::to_owned).unwrap_or_else(|| f.to_string()),
                expected,
            })
        }
        Ok(_) => {}
    }
    let de = &mut serde_json::Deserializer::from_str(text);
    serde_path_to_error::deserialize(de).map_err(|e| {
        let path = e.path().to_string();
        let inner = e.into_inner();
        if inner.is_syntax() && inner.to_string().starts_with("trailing characters") {
            // The first pass read the whole text, so this is no syntax error: serde_json
            // reports a fixed-length array with extra values as "trailing characters".
            InterchangeError::invalid(file, path, "too many values for a fixed-length array")
        } else if inner.is_syntax() {
            syntax(inner)
        } else {
            InterchangeError::invalid(file, path, strip_position(&inner.to_string()))
        }
    })
}

/// serde_json refuses `NaN` and `Infinity`, which Python's json module writes by default;
/// say so rather than leaving the user with "expected value".
fn non_finite_hint(text: &str, e: &serde_json::Error) -> &'static str {
    let line = text.lines().nth(e.line().saturating_sub(1)).unwrap_or("");
    let rest = line.get(e.column().saturating_sub(1)..).unwrap_or("");
    let rest = rest.trim_start_matches('-');
    if rest.starts_with("NaN") || rest.starts_with("Infinity") {
        " (a NaN or infinite number: every coordinate must be finite)"
    } else {
        ""
    }
}

fn strip_position(message: &str) -> String {
    match message.find(" at line ") {
        Some(i) => message[..i].to_owned(),
        None => message.to_owned(),
    }
}

/// Writes `value` as JSON to `file` atomically: a temporary file in the same folder,
/// renamed over the target only once complete, so no reader ever sees a partial file.
pub fn write_json_atomic<T: Serialize>(file: &Path, value: &T, pretty: bool) -> Result<(), InterchangeError> {
    let err = |io: std::io::Error| InterchangeError::Write { file: file.display().to_string(), io };
    let dir = match file.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let mut tmp = tempfile::NamedTempFile::new_in(dir).map_err(err)?;
    {
        let mut w = std::io::BufWriter::new(tmp.as_file_mut());
        let result = if pretty { serde_json::to_writer_pretty(&mut w, value) } else { serde_json::to_writer(&mut w, value) };
        result.map_err(|e| err(std::io::Error::other(e)))?;
        w.write_all(b"\n").map_err(err)?;
        w.flush().map_err(err)?;
    }
    // Temporary files are created private (0600); a written file should read like any other.
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(tmp.path(), std::fs::Permissions::from_mode(0o644)).map_err(err)?;
    }
    tmp.persist(file).map_err(|e| err(e.error))?;
    Ok(())
}
