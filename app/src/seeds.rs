//! Ranges of scene seeds asked for on the command line.

use crate::cli_error::UsageError;

/// The seeds `first..first + count`, or a usage error when they would run past the last
/// seed (`u64::MAX - 1`: the range's end must be a `u64` too); `count` is `None` when
/// counting them overflowed already, and `what` says what they are for (e.g. `10 test
/// scenes per step`).
///
/// # Errors
/// A [`UsageError`] naming `--seed`.
pub fn seeds(first: u64, count: Option<u64>, what: &str) -> Result<std::ops::Range<u64>, UsageError> {
    count.and_then(|n| first.checked_add(n)).map(|end| first..end).ok_or_else(|| {
        UsageError(format!(
            "--seed {first}: the seeds of {what} from it would run past {}, the last seed there is",
            u64::MAX - 1
        ))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seeds_that_would_pass_the_largest_are_refused_naming_the_flag() {
        assert_eq!(seeds(5, Some(3), "3 scenes").unwrap(), 5..8);
        assert_eq!(seeds(u64::MAX - 3, Some(3), "3 scenes").unwrap(), u64::MAX - 3..u64::MAX);
        let e = seeds(u64::MAX - 2, Some(3), "3 scenes").unwrap_err().to_string();
        assert!(e.starts_with("--seed 18446744073709551613: the seeds of 3 scenes"), "{e}");
        assert!(seeds(1, None, "more scenes than there are seeds").is_err());
    }
}
