//! The one error the binary distinguishes: a command line that is wrong (exit 2), as
//! opposed to data that is wrong (exit 1).

/// A usage error found after argument parsing (e.g. flags that contradict each other).
#[derive(Debug)]
pub struct UsageError(pub String);

impl std::fmt::Display for UsageError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for UsageError {}
