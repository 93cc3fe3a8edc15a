//! Rerun: the test scene's cloud coloured by label, the chosen demo's cloud before and
//! after warping, the ranking, the demo and warped gripper trajectories, and the robot
//! and rope on the simulation timeline (`sim_time`).

use std::fmt::Write as _;
use std::net::{TcpStream, ToSocketAddrs};
use std::path::PathBuf;
use std::time::Duration;

use anyhow::{Context, Result, bail};
use lfd_demos::Demo;
use lfd_registration::Tps;
use lfd_robot::pr2::Arm;
use lfd_robot::sim::Simulator;
use rerun::{LineStrips3D, Points3D, RecordingStream, RecordingStreamBuilder, TextDocument};

use super::execute::Plan;
use super::observe::Observer;
use super::perceive::Labelled;
use super::select::Ranked;

/// Where the stream goes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Sink {
    /// Nowhere.
    Off,
    /// A viewer started for it.
    Spawn,
    /// A running viewer at `host:port`.
    Connect(String),
    /// An `.rrd` file.
    Save(PathBuf),
}

/// Colours of the rope classes (endpoint, crossing, regular, background) and of any
/// further class.
const CLASS_COLOURS: [[u8; 3]; 4] = [[230, 60, 50], [250, 200, 30], [70, 140, 230], [120, 120, 120]];

/// Frames per simulated second logged of the robot and the rope.
pub const WORLD_HZ: f64 = 15.0;

/// A Rerun stream (or none).
pub struct Viz {
    rec: Option<RecordingStream>,
    /// An `.rrd` being written: where it is written, and the name [`Viz::finish`] gives it.
    saving: Option<(PathBuf, PathBuf)>,
}

impl Viz {
    /// Opens the stream. An `.rrd` is written beside its path under a name of its own
    /// and takes the path only at [`Viz::finish`]: a run that fails leaves an earlier
    /// recording of that name as it was.
    ///
    /// # Errors
    /// No viewer listening at the `--connect` address, a viewer that cannot be started,
    /// or an `.rrd` file that cannot be created.
    pub fn open(sink: &Sink) -> Result<Self> {
        let builder = RecordingStreamBuilder::new("lfd");
        let mut saving = None;
        let rec = match sink {
            Sink::Off => None,
            Sink::Spawn => Some(builder.spawn().context("starting the Rerun viewer (is `rerun` on PATH?)")?),
            Sink::Connect(addr) => {
                let reachable = addr
                    .to_socket_addrs()
                    .ok()
                    .and_then(|mut a| a.next())
                    .is_some_and(|a| TcpStream::connect_timeout(&a, Duration::from_secs(2)).is_ok());
                if !reachable {
                    bail!("--connect {addr}: no Rerun viewer is listening there (start one with `rerun`)");
                }
                let url = format!("rerun+http://{addr}/proxy");
                Some(builder.connect_grpc_opts(url).with_context(|| format!("connecting to the viewer at {addr}"))?)
            }
            Sink::Save(path) => {
                let mut name = std::ffi::OsString::from(".");
                name.push(path.file_name().unwrap_or_default());
                name.push(".partial");
                let partial = path.with_file_name(name);
                let rec =
                    builder.save(&partial).with_context(|| format!("creating the recording {}", path.display()))?;
                saving = Some((partial, path.clone()));
                Some(rec)
            }
        };
        Ok(Self { rec, saving })
    }

    /// Ends the stream: what is buffered reaches the sink, and a saved recording takes
    /// its name.
    ///
    /// # Errors
    /// A recording whose writer stopped (Rerun's file sink reports a failed write when
    /// flushed, and only logs one at its close) or that cannot be renamed into place (it
    /// is removed then, and an earlier recording of that name stays as it was).
    pub fn finish(&mut self) -> Result<()> {
        let flushed = self.rec.take().map(|rec| rec.flush_blocking());
        let Some((partial, path)) = self.saving.take() else { return Ok(()) };
        let saved = match flushed {
            Some(Err(e)) => Err(anyhow::anyhow!("writing it: {e}")),
            _ => std::fs::rename(&partial, &path).map_err(anyhow::Error::from),
        };
        if saved.is_err() {
            let _ = std::fs::remove_file(&partial);
        }
        saved.with_context(|| format!("saving the recording {}", path.display()))
    }

    fn log(&self, path: &str, what: &impl rerun::AsComponents) {
        if let Some(rec) = &self.rec {
            // The viewer is a window on the run, not part of it: a dropped frame is no error.
            let _ = rec.log_static(path, what);
        }
    }

    /// The test scene's cloud coloured by each point's most likely class.
    pub fn scene(&self, scene: &Labelled) {
        let k = scene.classes.len().max(1);
        let colours = scene.probabilities.chunks(k).map(|p| {
            let best = p.iter().enumerate().max_by(|a, b| a.1.total_cmp(b.1)).map_or(0, |(i, _)| i);
            let [r, g, b] = CLASS_COLOURS.get(best).copied().unwrap_or([200, 200, 200]);
            rerun::Color::from_rgb(r, g, b)
        });
        self.log(
            "scene/labels",
            &Points3D::new(scene.points.iter().map(|p| p.map(|v| v as f32))).with_colors(colours).with_radii([0.006]),
        );
        self.log("scene/classes", &TextDocument::new(scene.classes.join(", ")));
    }

    /// The chosen demo's cloud as recorded and warped into the scene by `f`.
    pub fn demo_cloud(&self, demo: &Demo, f: &Tps) {
        let points: Vec<[f64; 3]> = demo.scene.cloud.points.iter().map(|p| p.map(f64::from)).collect();
        let warped: Vec<[f32; 3]> = points.iter().map(|p| f.eval(p).map(|v| v as f32)).collect();
        let before: Vec<[f32; 3]> = points.iter().map(|p| p.map(|v| v as f32)).collect();
        self.log(
            "demo/cloud",
            &Points3D::new(before).with_colors([rerun::Color::from_rgb(150, 150, 150)]).with_radii([0.004]),
        );
        self.log(
            "demo/warped_cloud",
            &Points3D::new(warped).with_colors([rerun::Color::from_rgb(60, 200, 120)]).with_radii([0.005]),
        );
    }

    /// The ranking as a table.
    pub fn ranking(&self, ranking: &[Ranked]) {
        let mut text =
            String::from("| rank | demo | step | score | bending | appearance |\n|---|---|---|---|---|---|\n");
        for (i, r) in ranking.iter().enumerate() {
            let appearance = r.appearance.map_or_else(|| "-".into(), |a| format!("{a:.4}"));
            let _ = writeln!(
                text,
                "| {} | {} | {} | {:.4} | {:.4} | {appearance} |",
                i + 1,
                r.id,
                r.step,
                r.score,
                r.bending
            );
        }
        self.log("ranking", &TextDocument::from_markdown(text));
    }

    /// The demo's and the warped tool paths of every arm that moves.
    pub fn trajectories(&self, plan: &Plan) {
        for arm in &plan.arms {
            let strip = |poses: &[nalgebra::Isometry3<f64>]| -> Vec<[f32; 3]> {
                poses.iter().map(|p| p.translation.vector.map(|v| v as f32).into()).collect()
            };
            let name = arm.arm.name();
            self.log(
                &format!("demo/{name}_tool"),
                &LineStrips3D::new([strip(&arm.demo)]).with_colors([rerun::Color::from_rgb(150, 150, 150)]),
            );
            self.log(
                &format!("transfer/{name}_tool"),
                &LineStrips3D::new([strip(&arm.warped)]).with_colors([rerun::Color::from_rgb(60, 200, 120)]),
            );
        }
    }

    /// Text on the timeline (the outcome, errors).
    pub fn note(&self, path: &str, text: &str) {
        self.log(path, &TextDocument::from_markdown(text));
    }

    /// Flushes what is buffered to the sink.
    pub fn flush(&self) {
        if let Some(rec) = &self.rec {
            let _ = rec.flush_blocking();
        }
    }

    /// The head camera's image, on the current time.
    pub fn camera(&self, width: u32, height: u32, rgb: &[u8]) {
        if let Some(rec) = &self.rec {
            let _ = rec.log("camera/image", &rerun::Image::from_rgb24(rgb.to_vec(), [width, height]));
        }
    }

    /// An observer that logs the robot's arms and the rope as time steps.
    #[must_use]
    pub fn world(&self) -> WorldLog {
        WorldLog { rec: self.rec.clone() }
    }
}

impl Drop for Viz {
    /// A stream dropped unfinished (the run failed) leaves no recording behind.
    fn drop(&mut self) {
        if let Some((partial, _)) = self.saving.take() {
            drop(self.rec.take());
            let _ = std::fs::remove_file(partial);
        }
    }
}

/// Logs the world on the `sim_time` timeline.
pub struct WorldLog {
    rec: Option<RecordingStream>,
}

impl<S: Simulator> Observer<S> for WorldLog {
    fn observe(&mut self, sim: &S) {
        let Some(rec) = &self.rec else { return };
        rec.set_duration_secs("sim_time", sim.time_secs());
        let base = sim.pr2().base_from_torso(sim.torso_m());
        let mut arms = Vec::new();
        for arm in Arm::BOTH {
            if let Ok(q) = sim.arm_joints(arm) {
                let chain = sim.pr2().arm(arm);
                arms.push(
                    chain
                        .joint_origins(&q)
                        .iter()
                        .map(|p| (base * nalgebra::Point3::from(*p)).coords.map(|v| v as f32).into())
                        .collect::<Vec<[f32; 3]>>(),
                );
            }
        }
        let _ = rec.log("world/robot/arms", &LineStrips3D::new(arms).with_radii([0.02]));
        if let Ok(Some(line)) = sim.rope_centre_line() {
            let strip: Vec<[f32; 3]> = line.iter().map(|p| [p.x as f32, p.y as f32, p.z as f32]).collect();
            let _ = rec.log(
                "world/rope",
                &LineStrips3D::new([strip]).with_radii([0.007]).with_colors([rerun::Color::from_rgb(237, 209, 140)]),
            );
        }
    }
}
