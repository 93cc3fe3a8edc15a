//! `lfd record`: the terminal recorder. A person at a terminal (local or over SSH)
//! drives the simulated PR2 with the keyboard, records demonstrations into the library,
//! browses and plays them back, and runs transfers.
//!
//! State, update and view are apart ([`app`], [`view`]); the simulator runs on its own
//! thread ([`worker`]). This module owns the terminal: it is put back as it was on
//! quit, on error, on panic and on SIGTERM or SIGHUP ([`terminal`]).

pub mod app;
pub mod image;
pub mod keys;
pub mod messages;
pub mod terminal;
pub mod view;
pub mod worker;

use std::io::IsTerminal;
use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError, Sender, TryRecvError};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use lfd_appearance::cnn::PatchNet;
use lfd_demos::Library;
use lfd_robot::pr2::Pr2;
use lfd_robot::sim::WorldConfig;
use lfd_robot::sim::pybullet::PyBullet;
use ratatui::crossterm::event::{self, Event, KeyEvent, KeyEventKind};

use self::app::{App, AppEvent};
use self::messages::{Level, Request, Update};
use self::worker::{Setup, Worker};
use crate::cli_error::chain_message;
use crate::pipeline::config::TransferConfig;
use crate::pipeline::transfer::TestScene;
use crate::pipeline::viz::{Sink, Viz};

/// Redraws per second at most.
pub const FRAME_HZ: f64 = 60.0;

/// What the simulator thread starts from.
pub struct Start {
    /// The demo library.
    pub library: Library,
    /// The patch CNN's file.
    pub model: std::path::PathBuf,
    /// Selection and execution settings.
    pub config: TransferConfig,
    /// Where the Rerun stream goes.
    pub sink: Sink,
    /// The first scene.
    pub scene: TestScene,
}

/// The simulator thread, running.
pub struct SimThread {
    /// Requests to it.
    pub requests: Sender<Request>,
    /// Its updates.
    pub updates: Receiver<Update>,
    thread: JoinHandle<Result<()>>,
}

impl SimThread {
    /// Starts PyBullet, the model and the viewer on a thread of their own and waits until
    /// they are up.
    ///
    /// # Errors
    /// Whatever stops them starting (no Python environment, a bad model file, no viewer).
    pub fn start(start: Start) -> Result<Self> {
        let (requests, inbox) = mpsc::channel();
        let (outbox, updates) = mpsc::channel();
        let (ready, started) = mpsc::channel::<Result<(), String>>();
        let thread = std::thread::Builder::new()
            .name("simulator".into())
            .spawn(move || {
                let built = (|| -> Result<_> {
                    let model = PatchNet::load(&start.model)?;
                    let viz = Viz::open(&start.sink)?;
                    let sim =
                        PyBullet::new(Pr2::builtin()?, WorldConfig::default()).context("starting the simulator")?;
                    Ok(Worker::new(
                        sim,
                        Setup { library: start.library, model, config: start.config, viz, scene: start.scene },
                        outbox,
                    ))
                })();
                match built {
                    Ok(worker) => {
                        let _ = ready.send(Ok(()));
                        worker.run(&inbox)
                    }
                    Err(e) => {
                        let _ = ready.send(Err(chain_message(&e)));
                        Ok(())
                    }
                }
            })
            .context("starting the simulator thread")?;
        match started.recv() {
            Ok(Ok(())) => Ok(Self { requests, updates, thread }),
            Ok(Err(e)) => bail!("{e}"),
            Err(_) => bail!("the simulator thread stopped while starting"),
        }
    }

    /// Asks the thread to stop and waits for it.
    ///
    /// # Errors
    /// A recording the thread could not save, or a thread that panicked.
    pub fn stop(self) -> Result<()> {
        let _ = self.requests.send(Request::Quit);
        self.thread.join().unwrap_or_else(|_| bail!("the simulator thread panicked"))
    }
}

/// Counts redraws over the last second.
struct Rate {
    since: Instant,
    frames: u32,
}

impl Rate {
    fn tick(&mut self) -> Option<f64> {
        self.frames += 1;
        let elapsed = self.since.elapsed().as_secs_f64();
        (elapsed >= 1.0).then(|| {
            let rate = f64::from(self.frames) / elapsed;
            (self.since, self.frames) = (Instant::now(), 0);
            rate
        })
    }
}

/// Runs the recorder in this terminal until the user quits; while it runs, the process's
/// own output goes to `log`.
///
/// # Errors
/// No terminal, a simulator that does not start, or a terminal that fails.
pub fn run(mut app: App, log: &Path, start: Start) -> Result<()> {
    if !std::io::stdout().is_terminal() || !std::io::stdin().is_terminal() {
        bail!("lfd record needs a terminal (stdin and stdout): run it in one, or over `ssh -t`");
    }
    let pr2 = Pr2::builtin()?;
    app.truecolor = std::env::var("COLORTERM").is_ok_and(|c| c.contains("truecolor") || c.contains("24bit"));
    let ended = Arc::new(AtomicBool::new(false));
    for signal in [signal_hook::consts::SIGTERM, signal_hook::consts::SIGHUP] {
        signal_hook::flag::register(signal, Arc::clone(&ended)).context("handling SIGTERM")?;
    }
    // The terminal first: the simulator silences stdout and stderr around some of its
    // calls by swapping descriptors, which must never catch the screen's.
    let mut screen = terminal::enter(log)?;
    let result =
        screen.draw(|f| view::render(&app, &pr2, f)).context("drawing").and_then(|_| SimThread::start(start)).and_then(
            |sim| {
                app.say(Level::Info, format!("the simulator's own output goes to {}", log.display()));
                let result = event_loop(&mut screen, &mut app, &pr2, &sim, &ended);
                result.and(sim.stop())
            },
        );
    terminal::leave();
    result
}

/// Reads the terminal's key presses on a thread of its own, so that the screen keeps
/// drawing (and notices SIGTERM) whatever the terminal does, even when it hangs up.
fn read_keys() -> Receiver<Result<KeyEvent, String>> {
    let (keys, received) = mpsc::channel();
    let spawned = std::thread::Builder::new().name("keys".into()).spawn(move || {
        loop {
            let event = match event::read() {
                Ok(Event::Key(key)) if key.kind != KeyEventKind::Release => Ok(key),
                Ok(_) => continue,
                Err(e) => Err(format!("reading the terminal: {e}")),
            };
            let failed = event.is_err();
            if keys.send(event).is_err() || failed {
                return;
            }
        }
    });
    if let Err(e) = spawned {
        let (failed, received) = mpsc::channel();
        let _ = failed.send(Err(format!("starting the key reader: {e}")));
        return received;
    }
    received
}

fn event_loop(
    terminal: &mut terminal::Screen,
    app: &mut App,
    pr2: &Pr2,
    sim: &SimThread,
    ended: &AtomicBool,
) -> Result<()> {
    let period = Duration::from_secs_f64(1.0 / FRAME_HZ);
    let mut rate = Rate { since: Instant::now(), frames: 0 };
    let keys = read_keys();
    let send = |requests: Vec<Request>| {
        for r in requests {
            let _ = sim.requests.send(r);
        }
    };
    while !app.quit {
        let next = Instant::now() + period;
        terminal.draw(|f| view::render(app, pr2, f)).context("drawing")?;
        if let Some(fps) = rate.tick() {
            app.fps = Some(fps);
        }
        while let Some(wait) = next.checked_duration_since(Instant::now()) {
            match keys.recv_timeout(wait) {
                Ok(Ok(key)) => send(app.update(AppEvent::Key(key))),
                Ok(Err(e)) => bail!("{e}"),
                Err(RecvTimeoutError::Timeout) => break,
                Err(RecvTimeoutError::Disconnected) => bail!("the terminal's key reader stopped"),
            }
            if app.quit {
                return Ok(());
            }
        }
        loop {
            match sim.updates.try_recv() {
                Ok(update) => send(app.update(AppEvent::Sim(update))),
                Err(TryRecvError::Empty) => break,
                Err(TryRecvError::Disconnected) => {
                    app.update(AppEvent::SimGone);
                    break;
                }
            }
        }
        if ended.load(Ordering::Relaxed) {
            app.update(AppEvent::Terminate);
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests;
