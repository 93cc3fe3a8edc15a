//! The terminal while the recorder runs: raw mode and the alternate screen, drawn through
//! a copy of the original stdout, while the process's own stdout and stderr go to a log
//! file, so that nothing the simulator prints (PyBullet writes to them from C) lands in
//! the middle of the screen. Everything is put back on quit, on error and on panic.

use std::fs::File;
use std::io::Write;
use std::os::fd::{AsFd, OwnedFd};
use std::path::Path;
use std::sync::Mutex;

use anyhow::{Context, Result};
use ratatui::Terminal;
use ratatui::backend::CrosstermBackend;
use ratatui::crossterm::terminal::{EnterAlternateScreen, LeaveAlternateScreen, disable_raw_mode, enable_raw_mode};
use ratatui::crossterm::{cursor, execute};

/// The recorder's terminal.
pub type Screen = Terminal<CrosstermBackend<File>>;

/// The original stdout and stderr while they are redirected.
struct Saved {
    out: OwnedFd,
    err: OwnedFd,
}

static SAVED: Mutex<Option<Saved>> = Mutex::new(None);

/// Takes the terminal: stdout and stderr to `log` (appended), raw mode, the alternate
/// screen, and a panic hook that gives it all back before the panic is reported.
///
/// # Errors
/// A log file that cannot be opened, or a terminal that refuses raw mode.
pub fn enter(log: &Path) -> Result<Screen> {
    if let Some(dir) = log.parent() {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    let file =
        File::options().create(true).append(true).open(log).with_context(|| format!("opening {}", log.display()))?;
    let out = std::io::stdout().as_fd().try_clone_to_owned().context("duplicating stdout")?;
    let err = std::io::stderr().as_fd().try_clone_to_owned().context("duplicating stderr")?;
    let mut tty = File::from(out.try_clone().context("duplicating stdout")?);
    enable_raw_mode().context("setting the terminal to raw mode")?;
    // Saved first, so that a step below that fails gives the terminal back as it was.
    if let Ok(mut saved) = SAVED.lock() {
        *saved = Some(Saved { out, err });
    }
    let entered = (|| -> Result<()> {
        execute!(tty, EnterAlternateScreen, cursor::Hide).context("entering the alternate screen")?;
        std::io::stdout().flush().ok();
        rustix::stdio::dup2_stdout(&file).context("redirecting stdout")?;
        rustix::stdio::dup2_stderr(&file).context("redirecting stderr")?;
        Ok(())
    })();
    if let Err(e) = entered {
        leave();
        return Err(e);
    }
    // A panic of the screen's thread gives the terminal back; one of another thread (the
    // simulator's) does not: the screen goes on and says the simulator is gone, and the
    // panic's message goes to the log with the rest of stderr.
    let hook = std::panic::take_hook();
    let screen = std::thread::current().id();
    std::panic::set_hook(Box::new(move |info| {
        if std::thread::current().id() == screen {
            leave();
        }
        hook(info);
    }));
    Terminal::new(CrosstermBackend::new(tty)).context("setting up the terminal").inspect_err(|_| leave())
}

/// Gives the terminal back as it was (idempotent).
pub fn leave() {
    let Some(saved) = SAVED.lock().ok().and_then(|mut s| s.take()) else { return };
    // Best effort: each step is tried even when one before it failed.
    if let Ok(out) = saved.out.try_clone() {
        let mut tty = File::from(out);
        let _ = execute!(tty, LeaveAlternateScreen, cursor::Show);
    }
    let _ = disable_raw_mode();
    let _ = rustix::stdio::dup2_stdout(&saved.out);
    let _ = rustix::stdio::dup2_stderr(&saved.err);
}
