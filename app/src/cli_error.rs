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

/// The exit code of a command line clap refused: 0 for `--help` and `--version`
/// (printed to stdout), 2 for real usage errors.
pub fn parse_failure(e: &clap::Error) -> std::process::ExitCode {
    let code = if e.use_stderr() { 2 } else { 0 };
    let _ = e.print();
    std::process::ExitCode::from(code)
}

/// The exit code of a command's outcome: 0 success, 2 a [`UsageError`], 1 anything
/// else (bad data), with the error's chain printed to stderr.
pub fn exit_code(result: anyhow::Result<()>) -> std::process::ExitCode {
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::from(if e.downcast_ref::<UsageError>().is_some() { 2 } else { 1 })
        }
    }
}
