//! The `telerehab` command's subcommands, as library functions so that tests and the
//! Python bindings share them.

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
