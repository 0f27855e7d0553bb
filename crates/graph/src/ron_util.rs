//! Reading and writing RON the same way everywhere: graph files and manifests may omit
//! `Some(...)` around optional values, and errors carry the line and column.

use serde::Serialize;
use serde::de::DeserializeOwned;

/// A RON text that could not be read, with where it went wrong.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("line {line}, column {column}: {message}")]
pub struct TextError {
    /// The line where reading failed, counted from 1.
    pub line: usize,
    /// The column where reading failed, counted from 1.
    pub column: usize,
    /// What is wrong, as RON reports it.
    pub message: String,
}

fn options() -> ron::Options {
    ron::Options::default().with_default_extension(ron::extensions::Extensions::IMPLICIT_SOME)
}

/// Reads `text` as a `T`, with implicit `Some` around optional values.
pub fn from_str<T: DeserializeOwned>(text: &str) -> Result<T, TextError> {
    options().from_str(text).map_err(|e| TextError {
        line: e.span.start.line,
        column: e.span.start.col,
        message: e.code.to_string(),
    })
}

/// Pretty RON with four-space indentation; struct names are left out so files stay short.
pub fn to_string<T: Serialize>(value: &T) -> Result<String, ron::Error> {
    let config = ron::ser::PrettyConfig::new()
        .indentor("    ")
        .struct_names(false)
        .separate_tuple_members(false);
    let mut text = ron::ser::to_string_pretty(value, config)?;
    text.push('\n');
    Ok(text)
}
