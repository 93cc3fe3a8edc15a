//! How the binary says what went wrong: a command line that is wrong (exit 2), as
//! opposed to data that is wrong (exit 1), and an error with its causes, each said once.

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
            eprintln!("error: {}", chain_message(&e));
            std::process::ExitCode::from(if e.downcast_ref::<UsageError>().is_some() { 2 } else { 1 })
        }
    }
}

/// The error and its causes, each after a colon, leaving out a cause whose message is
/// already there: many errors (the demo library's file errors, the recording sink's)
/// write their cause into their own message as well as giving it as their source.
#[must_use]
pub fn chain_message(error: &anyhow::Error) -> String {
    let mut message = error.to_string();
    for cause in error.chain().skip(1) {
        let text = cause.to_string();
        if !message.contains(&text) {
            message.push_str(": ");
            message.push_str(&text);
        }
    }
    message
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An error that writes its cause into its message and gives it as its source.
    #[derive(Debug)]
    struct Wrapping(std::io::Error);

    impl std::fmt::Display for Wrapping {
        fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
            write!(f, "opening the recording: {}", self.0)
        }
    }

    impl std::error::Error for Wrapping {
        fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
            Some(&self.0)
        }
    }

    #[test]
    fn a_cause_already_in_the_message_is_said_once_and_others_are_all_said() {
        let io = || std::io::Error::new(std::io::ErrorKind::NotADirectory, "Not a directory");
        let wrapped = anyhow::Error::new(Wrapping(io())).context("demo.mcap");
        assert_eq!(chain_message(&wrapped), "demo.mcap: opening the recording: Not a directory");
        let plain = anyhow::Error::new(io()).context("reading the index").context("library /tmp/l");
        assert_eq!(chain_message(&plain), "library /tmp/l: reading the index: Not a directory");
    }
}
