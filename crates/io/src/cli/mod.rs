//! The `telerehab` command's subcommands, as functions that return the text to print, so
//! that the binary and the tests share them. The numbers and JSON objects they print come
//! from sim and core (`telerehab_sim::Report::to_json`, `telerehab_sim::report::stability`),
//! which the Python bindings use directly.

pub mod loop_probe;
pub mod output;
pub mod simulate;
pub mod stability;

/// A command failure: one line for stderr, and the exit code.
#[derive(Debug)]
pub struct CliError {
    /// The message (one line).
    pub message: String,
    /// Process exit code.
    pub code: i32,
}

impl CliError {
    /// An error with exit code 1.
    pub fn new(message: impl Into<String>) -> Self {
        Self {
            message: message.into(),
            code: 1,
        }
    }
}

impl From<telerehab_sim::SimError> for CliError {
    fn from(e: telerehab_sim::SimError) -> Self {
        CliError::new(e.to_string())
    }
}
