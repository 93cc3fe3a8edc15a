//! What a closed stdout does to the program: ends it quietly, as it ends other
//! command-line tools (`lfd demos list --json | head`), instead of a panic in the next
//! `println!`. Rust starts programs with `SIGPIPE` ignored; its default ends the process.
//! Sockets are unaffected: the standard library sends with `MSG_NOSIGNAL`.

// `signal` is a C function; restoring a signal's default disposition is all it does here.
#![allow(unsafe_code)]

/// Restores `SIGPIPE`'s default disposition. Called first thing in `main`.
pub fn end_quietly() {
    // SAFETY: called before any thread exists; `signal` with a valid signal number and
    // `SIG_DFL` changes nothing but that signal's disposition.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}
