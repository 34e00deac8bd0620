//! The one error type of the `io` family: every variant names the file and, where the format allows,
//! the place in it (line, byte offset, element index) and what is wrong there.

use std::fmt;

/// Where in a file a problem is.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Location {
    /// Nowhere more precise than the file.
    File,
    /// A 1-based line of a text file (or of a text header).
    Line(usize),
    /// A byte offset from the start of the file.
    Byte(u64),
    /// The `index`-th (0-based) item of a kind: `vertex 12`, `face 3`, `point 7`, `triangle 9`.
    Item { kind: String, index: usize },
    /// A field of a JSON document, as a path (`pose.translation`).
    Field(String),
}

impl Location {
    /// The `index`-th item of a kind.
    pub fn item(kind: impl Into<String>, index: usize) -> Self {
        Location::Item {
            kind: kind.into(),
            index,
        }
    }
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Location::File => Ok(()),
            Location::Line(n) => write!(f, "line {n}: "),
            Location::Byte(b) => write!(f, "byte {b}: "),
            Location::Item { kind, index } => write!(f, "{kind} {index}: "),
            Location::Field(path) => write!(f, "field `{path}`: "),
        }
    }
}

/// What can be wrong with a file a user gives us. The `Display` form is one line that starts with the
/// file's display name, so the command line prints it as it is.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum IoError {
    /// The bytes do not follow the format.
    #[error("{file}: {at}{message}")]
    Malformed {
        file: String,
        at: Location,
        message: String,
    },
    /// The file ends before the data its header promises.
    #[error("{file}: {at}file is truncated: {message}")]
    Truncated {
        file: String,
        at: Location,
        message: String,
    },
    /// A coordinate, normal or covariance entry is NaN or infinite.
    #[error("{file}: {at}{what} is not finite (NaN or infinity)")]
    NonFinite {
        file: String,
        at: Location,
        what: String,
    },
    /// A mesh whose every triangle has zero area (or that has none).
    #[error("{file}: the mesh has no triangles of non-zero area ({triangles} triangles read)")]
    NoTriangles { file: String, triangles: usize },
    /// A point cloud (or an element) with no points.
    #[error("{file}: {what} is empty")]
    Empty { file: String, what: String },
    /// A property or field the data needs is absent.
    #[error("{file}: {element} has no property `{property}`{note}")]
    MissingProperty {
        file: String,
        /// Where it was looked for: "element `vertex`" (PLY), "FIELDS" (PCD).
        element: String,
        property: String,
        /// Extra words, e.g. " (per-point covariance needs all six ...)"; may be empty.
        note: String,
    },
    /// A covariance that is not symmetric positive definite.
    #[error("{file}: {at}covariance is not symmetric positive definite: {message}")]
    Covariance {
        file: String,
        at: Location,
        message: String,
    },
    /// A format we cannot tell from the name or the first bytes.
    #[error("{file}: unknown file format: {message}")]
    UnknownFormat { file: String, message: String },
    /// A valid file that uses a feature we do not read.
    #[error("{file}: {at}unsupported: {message}")]
    Unsupported {
        file: String,
        at: Location,
        message: String,
    },
    /// A JSON document that is not valid JSON or does not match the expected schema.
    #[error("{file}: line {line}, column {column}: {message}")]
    Json {
        file: String,
        line: usize,
        column: usize,
        message: String,
    },
    /// A JSON document whose values are wrong (a field out of range, an inconsistent size).
    #[error("{file}: {at}{message}")]
    Invalid {
        file: String,
        at: Location,
        message: String,
    },
}

impl IoError {
    pub(crate) fn malformed(file: &str, at: Location, message: impl Into<String>) -> Self {
        IoError::Malformed {
            file: file.to_owned(),
            at,
            message: message.into(),
        }
    }

    pub(crate) fn truncated(file: &str, at: Location, message: impl Into<String>) -> Self {
        IoError::Truncated {
            file: file.to_owned(),
            at,
            message: message.into(),
        }
    }

    pub(crate) fn non_finite(file: &str, at: Location, what: impl Into<String>) -> Self {
        IoError::NonFinite {
            file: file.to_owned(),
            at,
            what: what.into(),
        }
    }

    pub(crate) fn invalid(file: &str, at: Location, message: impl Into<String>) -> Self {
        IoError::Invalid {
            file: file.to_owned(),
            at,
            message: message.into(),
        }
    }

    pub(crate) fn json(file: &str, err: &serde_json::Error) -> Self {
        // serde_json appends " at line L column C" to its message; we print the place ourselves.
        let text = err.to_string();
        let message = match text.rfind(" at line ") {
            Some(i) => text[..i].to_owned(),
            None => text,
        };
        // serde quotes the offending value, which may hold newlines: keep the error one line.
        let message: String = message
            .chars()
            .flat_map(|c| {
                if c.is_control() {
                    c.escape_default().collect::<Vec<_>>()
                } else {
                    vec![c]
                }
            })
            .collect();
        IoError::Json {
            file: file.to_owned(),
            line: err.line(),
            column: err.column(),
            message,
        }
    }

    /// The display name of the file at fault.
    pub fn file(&self) -> &str {
        match self {
            IoError::Malformed { file, .. }
            | IoError::Truncated { file, .. }
            | IoError::NonFinite { file, .. }
            | IoError::NoTriangles { file, .. }
            | IoError::Empty { file, .. }
            | IoError::MissingProperty { file, .. }
            | IoError::Covariance { file, .. }
            | IoError::UnknownFormat { file, .. }
            | IoError::Unsupported { file, .. }
            | IoError::Json { file, .. }
            | IoError::Invalid { file, .. } => file,
        }
    }
}
