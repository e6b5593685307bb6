//! The marker for errors caused by the user's input (exit code 2).

use std::fmt;

/// Bad input: a file that cannot be read or is not valid. The message names
/// the file and the path or line inside it.
#[derive(Debug)]
pub struct BadInput(pub String);

impl fmt::Display for BadInput {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for BadInput {}

/// Reads a file the user named, as bad input when it cannot be read.
pub fn read_input(path: &std::path::Path) -> Result<String, BadInput> {
    std::fs::read_to_string(path).map_err(|e| BadInput(format!("{}: cannot read: {e}", path.display())))
}
