//! [`Simulator`] on PyBullet, driven through pyo3.
//!
//! Every call holds the GIL only for its own duration; PyBullet keeps the GIL while it
//! renders, so a program with a UI runs the simulator on a thread of its own.

use std::collections::HashMap;
use std::fmt::Write as _;
use std::path::PathBuf;

use nalgebra::{Isometry3, Point3, Quaternion, Translation3, UnitQuaternion, Vector3};
use pyo3::buffer::PyBuffer;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyModule, PyTuple};

use super::python::{python_error, quietly, with_python};
use super::{Held, ObjectIds, RopeSpec, Simulator, TowelSpec, WorldConfig};
use crate::camera::{CameraFrame, gl_view, linear_depth};
use crate::error::RobotError;
use crate::pr2::{Arm, Pr2, finger_angle_for_opening, opening_for_finger_angle};

/// Force limit of the arm joint motors, N·m. The PR2's motors lean on a spring
/// counterbalance its description does not model; without one, motors at the
/// description's effort limits (30 N·m) let an outstretched arm sag.
const ARM_FORCE_NM: f64 = 400.0;
/// Direction towards the light of the camera's renderer, world frame.
const LIGHT_DIRECTION: [f64; 3] = [0.4, -0.3, 1.0];
/// Force limit of the finger motors.
const FINGER_FORCE_NM: f64 = 5.0;
/// Speed limit of the fingers, rad/s.
const FINGER_SPEED_RAD_S: f64 = 1.5;
/// Force a rope grasp constraint may exert, N.
const GRASP_FORCE_N: f64 = 60.0;
/// How far from the tool frame, along its axes, an object counts as between the pads:
/// along the fingers (x, towards the tips), across the opening (y, added to half the
/// opening), and across the pads (z).
const GRASP_REGION_M: [[f64; 2]; 3] = [[-0.03, 0.02], [-0.012, 0.012], [-0.015, 0.015]];

/// Builds keyword arguments for a PyBullet call.
macro_rules! kwargs {
    ($py:expr; $($key:literal => $value:expr),* $(,)?) => {{
        let d = PyDict::new($py);
        $( d.set_item($key, $value).map_err(python_error($key))?; )*
        d
    }};
}

struct Rope {
    bodies: Vec<i32>,
    link_length_m: f64,
}

struct Towel {
    body: i32,
    nodes: usize,
    handle: Option<(i32, Vec<i32>)>,
}

/// The PR2 world in PyBullet.
pub struct PyBullet {
    p: Py<PyModule>,
    client: i32,
    pr2: Pr2,
    config: WorldConfig,
    robot: i32,
    table: i32,
    arm_joints: [[i32; 7]; 2],
    arm_speed_limits: [[f64; 7]; 2],
    fingers: [[i32; 4]; 2],
    tools: [i32; 2],
    palms: [i32; 2],
    rope: Option<Rope>,
    towel: Option<Towel>,
    grasps: [Option<(Held, Vec<i32>)>; 2],
    steps: u64,
    cache_dir: PathBuf,
}

impl PyBullet {
    /// Builds the world: floor, table, and the PR2 (fixed base at the origin, torso and
    /// head as configured, arms at home, grippers open).
    ///
    /// # Errors
    /// [`RobotError::PythonEnvironment`] without the project's Python environment,
    /// [`RobotError::Urdf`] when the file PyBullet loads cannot be written
    /// ([`Pr2::urdf_file`]), and [`RobotError::Python`] when PyBullet refuses the robot
    /// description.
    pub fn new(pr2: Pr2, config: WorldConfig) -> Result<Self, RobotError> {
        let cache_dir = std::env::temp_dir().join("lfd");
        with_python(|py| {
            let p = py.import("pybullet").map_err(python_error("import pybullet"))?;
            let mode = p.getattr(if config.gui { "GUI" } else { "DIRECT" }).map_err(python_error("connect"))?;
            let client: i32 =
                p.call_method1("connect", (mode,)).and_then(|c| c.extract()).map_err(python_error("connect"))?;
            if client < 0 {
                return Err(RobotError::Simulator("PyBullet could not connect (is a GUI available?)".into()));
            }
            let mut sim = Self {
                p: p.unbind(),
                client,
                pr2,
                config,
                robot: -1,
                table: -1,
                arm_joints: [[-1; 7]; 2],
                arm_speed_limits: [[0.0; 7]; 2],
                fingers: [[-1; 4]; 2],
                tools: [-1; 2],
                palms: [-1; 2],
                rope: None,
                towel: None,
                grasps: [None, None],
                steps: 0,
                cache_dir,
            };
            sim.build(py)?;
            Ok(sim)
        })
    }

    fn call<'py>(
        &self,
        py: Python<'py>,
        name: &str,
        args: impl pyo3::call::PyCallArgs<'py>,
        kwargs: Option<Bound<'py, PyDict>>,
    ) -> Result<Bound<'py, PyAny>, RobotError> {
        let kwargs = kwargs.unwrap_or_else(|| PyDict::new(py));
        kwargs.set_item("physicsClientId", self.client).map_err(python_error(name))?;
        self.p.bind(py).call_method(name, args, Some(&kwargs)).map_err(python_error(name))
    }

    fn constant(&self, py: Python<'_>, name: &str) -> Result<i32, RobotError> {
        self.p.bind(py).getattr(name).and_then(|c| c.extract()).map_err(python_error(name))
    }

    fn build(&mut self, py: Python<'_>) -> Result<(), RobotError> {
        let deformable = self.constant(py, "RESET_USE_DEFORMABLE_WORLD")?;
        self.call(py, "resetSimulation", (), Some(kwargs!(py; "flags" => deformable)))?;
        self.call(py, "setGravity", (0.0, 0.0, -9.81), None)?;
        self.call(py, "setTimeStep", (self.config.time_step_secs,), None)?;
        let data: String = py
            .import("pybullet_data")
            .and_then(|m| m.call_method0("getDataPath"))
            .and_then(|d| d.extract())
            .map_err(python_error("pybullet_data.getDataPath"))?;
        self.call(py, "loadURDF", (format!("{data}/plane.urdf"),), None)?;
        let t = self.config.table;
        let half = [(t.x_m[1] - t.x_m[0]) / 2.0, (t.y_m[1] - t.y_m[0]) / 2.0, t.top_z_m / 2.0];
        let centre = [f64::midpoint(t.x_m[0], t.x_m[1]), f64::midpoint(t.y_m[0], t.y_m[1]), t.top_z_m / 2.0];
        let rgba = [t.rgb[0], t.rgb[1], t.rgb[2], 1.0];
        self.table = self.add_body(
            py,
            "GEOM_BOX",
            &kwargs!(py; "halfExtents" => half),
            rgba,
            0.0,
            centre,
            [0.0, 0.0, 0.0, 1.0],
        )?;
        self.call(py, "changeDynamics", (self.table, -1), Some(kwargs!(py; "lateralFriction" => 0.8)))?;

        // A copy made for loading goes once loaded.
        let urdf = self.pr2.urdf_file(&self.cache_dir)?;
        let load = self.p.bind(py).getattr("loadURDF").map_err(python_error("loadURDF"))?;
        let args = PyTuple::new(py, [urdf.path().to_string_lossy()]).map_err(python_error("loadURDF"))?;
        let kwargs =
            kwargs!(py; "basePosition" => [0.0, 0.0, 0.0], "useFixedBase" => true, "physicsClientId" => self.client);
        self.robot = quietly(py, &load, args, kwargs).and_then(|id| id.extract()).map_err(python_error("loadURDF"))?;
        drop(urdf);
        let joints = self.joint_table(py)?;
        let description = self.pr2.model.path.clone();
        let index = |name: &str| {
            joints.get(name).copied().ok_or_else(|| {
                RobotError::Simulator(format!(
                    "PyBullet's copy of {} has no joint or link `{name}`",
                    description.display()
                ))
            })
        };
        for arm in Arm::BOTH {
            let chain = self.pr2.arm(arm);
            for (k, j) in chain.joints.iter().enumerate() {
                self.arm_joints[arm.index()][k] = index(&j.name)?;
                self.arm_speed_limits[arm.index()][k] = j.velocity_limit;
            }
            for (k, name) in arm.finger_joints().iter().enumerate() {
                self.fingers[arm.index()][k] = index(name)?;
            }
            self.tools[arm.index()] = index(&arm.tool_frame())?;
            self.palms[arm.index()] = index(&arm.palm_link())?;
        }
        let torso = index("torso_lift_joint")?;
        let [pan, tilt] = self.config.head_pan_tilt_rad;
        for (joint, value) in
            [(torso, self.config.torso_m), (index("head_pan_joint")?, pan), (index("head_tilt_joint")?, tilt)]
        {
            self.call(py, "resetJointState", (self.robot, joint, value), None)?;
            self.hold_joint(py, joint, value, ARM_FORCE_NM * 10.0, 1.0)?;
        }
        for arm in Arm::BOTH {
            self.reset_arm_in(py, arm, &self.pr2.home_configuration(arm, self.config.torso_m)?)?;
            let open = finger_angle_for_opening(f64::INFINITY);
            for &f in &self.fingers[arm.index()] {
                self.call(py, "resetJointState", (self.robot, f, open), None)?;
                self.hold_joint(py, f, open, FINGER_FORCE_NM, FINGER_SPEED_RAD_S)?;
            }
        }
        Ok(())
    }

    /// Joint (and child link) indices by joint name and by link name.
    fn joint_table(&self, py: Python<'_>) -> Result<HashMap<String, i32>, RobotError> {
        let n: i32 =
            self.call(py, "getNumJoints", (self.robot,), None)?.extract().map_err(python_error("getNumJoints"))?;
        let mut table = HashMap::new();
        for j in 0..n {
            let info = self.call(py, "getJointInfo", (self.robot, j), None)?;
            let text = |k: usize| -> Result<String, RobotError> {
                let bytes: Vec<u8> =
                    info.get_item(k).and_then(|b| b.extract()).map_err(python_error("getJointInfo"))?;
                Ok(String::from_utf8_lossy(&bytes).into_owned())
            };
            table.insert(text(1)?, j);
            table.insert(text(12)?, j);
        }
        Ok(table)
    }

    fn hold_joint(&self, py: Python<'_>, joint: i32, target: f64, force: f64, speed: f64) -> Result<(), RobotError> {
        let control = self.constant(py, "POSITION_CONTROL")?;
        self.call(
            py,
            "setJointMotorControl2",
            (self.robot, joint, control),
            Some(kwargs!(py; "targetPosition" => target, "force" => force, "maxVelocity" => speed)),
        )?;
        Ok(())
    }

    /// A static or dynamic body of one primitive shape; returns its id.
    fn add_body<'py>(
        &self,
        py: Python<'py>,
        shape: &str,
        size: &Bound<'py, PyDict>,
        rgba: [f64; 4],
        mass_kg: f64,
        position: [f64; 3],
        orientation: [f64; 4],
    ) -> Result<i32, RobotError> {
        let kind = self.constant(py, shape)?;
        let collision =
            self.call(py, "createCollisionShape", (kind,), Some(size.copy().map_err(python_error(shape))?))?;
        let visual_args = size.copy().map_err(python_error(shape))?;
        visual_args.set_item("rgbaColor", rgba).map_err(python_error(shape))?;
        if shape == "GEOM_CAPSULE" {
            // Visual capsules take `length` where collision ones take `height`; drawn a
            // little longer, neighbouring capsules overlap into one smooth rope.
            if let Some(h) = visual_args.get_item("height").map_err(python_error(shape))? {
                let r: f64 = size.get_item("radius").ok().flatten().and_then(|r| r.extract().ok()).unwrap_or(0.0);
                let h: f64 = h.extract().map_err(python_error(shape))?;
                visual_args.set_item("length", h + 2.0 * r).map_err(python_error(shape))?;
                visual_args.del_item("height").map_err(python_error(shape))?;
            }
        }
        let visual = self.call(py, "createVisualShape", (kind,), Some(visual_args))?;
        self.call(
            py,
            "createMultiBody",
            (),
            Some(kwargs!(py;
                "baseMass" => mass_kg,
                "baseCollisionShapeIndex" => collision,
                "baseVisualShapeIndex" => visual,
                "basePosition" => position,
                "baseOrientation" => orientation,
            )),
        )?
        .extract()
        .map_err(python_error("createMultiBody"))
    }

    fn reset_arm_in(&self, py: Python<'_>, arm: Arm, q: &[f64]) -> Result<(), RobotError> {
        self.pr2.arm(arm).check("arm joint positions", q, 1e-6)?;
        for (k, &v) in q.iter().enumerate() {
            let joint = self.arm_joints[arm.index()][k];
            self.call(py, "resetJointState", (self.robot, joint, v), None)?;
            self.hold_joint(py, joint, v, ARM_FORCE_NM, self.arm_speed_limits[arm.index()][k])?;
        }
        Ok(())
    }

    /// `world_from_link` of a robot link: its URDF frame, or with `at_com` its centre of
    /// mass frame (the one PyBullet's constraints use).
    fn link_pose(&self, py: Python<'_>, body: i32, link: i32, at_com: bool) -> Result<Isometry3<f64>, RobotError> {
        let state =
            self.call(py, "getLinkState", (body, link), Some(kwargs!(py; "computeForwardKinematics" => true)))?;
        let first = if at_com { 0 } else { 4 };
        let item = |i: usize| state.get_item(i).map_err(python_error("getLinkState"));
        let position: [f64; 3] = item(first)?.extract().map_err(python_error("getLinkState"))?;
        let orientation: [f64; 4] = item(first + 1)?.extract().map_err(python_error("getLinkState"))?;
        Ok(isometry(position, orientation))
    }

    fn body_pose(&self, py: Python<'_>, body: i32) -> Result<Isometry3<f64>, RobotError> {
        let state = self.call(py, "getBasePositionAndOrientation", (body,), None)?;
        let (position, orientation): ([f64; 3], [f64; 4]) =
            state.extract().map_err(python_error("getBasePositionAndOrientation"))?;
        Ok(isometry(position, orientation))
    }

    fn release(&mut self, py: Python<'_>, arm: Arm) -> Result<(), RobotError> {
        if let Some((_, constraints)) = self.grasps[arm.index()].take() {
            for c in constraints {
                self.call(py, "removeConstraint", (c,), None)?;
            }
        }
        Ok(())
    }

    /// The rope capsule whose axis passes closest to the tool frame within the grasp
    /// region, if any.
    fn rope_link_between_pads(
        &self,
        py: Python<'_>,
        world_from_tool: &Isometry3<f64>,
        opening_m: f64,
    ) -> Result<Option<usize>, RobotError> {
        let Some(rope) = &self.rope else { return Ok(None) };
        let mut best: Option<(f64, usize)> = None;
        for (k, &body) in rope.bodies.iter().enumerate() {
            let world_from_link = self.body_pose(py, body)?;
            let axis = world_from_link.rotation * Vector3::z() * (rope.link_length_m / 2.0);
            let centre = world_from_link.translation.vector;
            let tool = world_from_tool.translation.vector;
            let t = ((tool - centre).dot(&axis) / axis.norm_squared()).clamp(-1.0, 1.0);
            let closest = world_from_tool.inverse_transform_point(&Point3::from(centre + axis * t));
            let [x, y, z] = GRASP_REGION_M;
            let half_open = opening_m / 2.0;
            let inside = (x[0]..=x[1]).contains(&closest.x)
                && (y[0] - half_open..=y[1] + half_open).contains(&closest.y)
                && (z[0]..=z[1]).contains(&closest.z);
            let distance = closest.coords.norm();
            if inside && best.is_none_or(|(d, _)| distance < d) {
                best = Some((distance, k));
            }
        }
        Ok(best.map(|(_, k)| k))
    }

    /// Towel nodes within the grasp region: index and position.
    fn towel_nodes_between_pads(
        &self,
        world_from_tool: &Isometry3<f64>,
        opening_m: f64,
    ) -> Result<Vec<(usize, Point3<f64>)>, RobotError> {
        let Some(nodes) = self.towel_nodes()? else { return Ok(Vec::new()) };
        let [x, y, z] = GRASP_REGION_M;
        let half_open = opening_m / 2.0 + 0.01;
        Ok(nodes
            .into_iter()
            .enumerate()
            .filter(|(_, p)| {
                let q = world_from_tool.inverse_transform_point(p);
                (x[0]..=x[1]).contains(&q.x)
                    && (y[0] - half_open..=y[1] + half_open).contains(&q.y)
                    && (z[0] - 0.01..=z[1] + 0.01).contains(&q.z)
            })
            .collect())
    }

    fn write_towel_mesh(&self, spec: &TowelSpec) -> Result<PathBuf, RobotError> {
        let n = spec.nodes_per_side;
        let path = self.cache_dir.join(format!("towel-{n}-{:.4}.obj", spec.size_m));
        let spacing = spec.size_m / (n - 1) as f64;
        let mut obj = String::new();
        for i in 0..n {
            for j in 0..n {
                let _ = writeln!(obj, "v {:.6} {:.6} 0", i as f64 * spacing, j as f64 * spacing);
            }
        }
        for i in 0..n - 1 {
            for j in 0..n - 1 {
                let a = i * n + j + 1;
                let (b, c, d) = (a + 1, a + n, a + n + 1);
                let _ = writeln!(obj, "f {a} {c} {b}\nf {b} {c} {d}");
            }
        }
        let err = |e: std::io::Error| RobotError::Simulator(format!("writing the towel mesh {}: {e}", path.display()));
        std::fs::create_dir_all(&self.cache_dir).map_err(err)?;
        let partial = path.with_extension(format!("obj.{}.partial", std::process::id()));
        std::fs::write(&partial, obj).map_err(err)?;
        std::fs::rename(&partial, &path).map_err(err)?;
        Ok(path)
    }

    fn remove_towel_handle(&mut self, py: Python<'_>) -> Result<(), RobotError> {
        if let Some((body, anchors)) = self.towel.as_mut().and_then(|t| t.handle.take()) {
            for a in anchors {
                self.call(py, "removeConstraint", (a,), None)?;
            }
            self.call(py, "removeBody", (body,), None)?;
        }
        Ok(())
    }
}

fn isometry(position: [f64; 3], xyzw: [f64; 4]) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(position[0], position[1], position[2]),
        UnitQuaternion::from_quaternion(Quaternion::new(xyzw[3], xyzw[0], xyzw[1], xyzw[2])),
    )
}

fn xyzw(q: &UnitQuaternion<f64>) -> [f64; 4] {
    [q.i, q.j, q.k, q.w]
}

impl Simulator for PyBullet {
    fn time_step_secs(&self) -> f64 {
        self.config.time_step_secs
    }

    fn time_secs(&self) -> f64 {
        self.steps as f64 * self.config.time_step_secs
    }

    fn reset(&mut self) -> Result<(), RobotError> {
        (self.rope, self.towel, self.grasps, self.steps) = (None, None, [None, None], 0);
        with_python(|py| self.build(py))
    }

    fn step(&mut self, steps: usize) -> Result<(), RobotError> {
        with_python(|py| {
            let step = self.p.bind(py).getattr("stepSimulation").map_err(python_error("stepSimulation"))?;
            let kwargs = kwargs!(py; "physicsClientId" => self.client);
            for _ in 0..steps {
                step.call((), Some(&kwargs)).map_err(python_error("stepSimulation"))?;
            }
            Ok(())
        })?;
        self.steps += steps as u64;
        Ok(())
    }

    fn pr2(&self) -> &Pr2 {
        &self.pr2
    }

    fn torso_m(&self) -> f64 {
        self.config.torso_m
    }

    fn arm_joints(&self, arm: Arm) -> Result<Vec<f64>, RobotError> {
        with_python(|py| {
            let states = self.call(py, "getJointStates", (self.robot, self.arm_joints[arm.index()].to_vec()), None)?;
            let states: Vec<(f64, f64, Bound<'_, PyAny>, f64)> =
                states.extract().map_err(python_error("getJointStates"))?;
            Ok(states.into_iter().map(|s| s.0).collect())
        })
    }

    fn reset_arm(&mut self, arm: Arm, q: &[f64]) -> Result<(), RobotError> {
        with_python(|py| self.reset_arm_in(py, arm, q))
    }

    fn command_arm(&mut self, arm: Arm, q: &[f64]) -> Result<(), RobotError> {
        self.pr2.arm(arm).check("arm joint targets", q, 1e-6)?;
        with_python(|py| {
            for (k, &v) in q.iter().enumerate() {
                self.hold_joint(
                    py,
                    self.arm_joints[arm.index()][k],
                    v,
                    ARM_FORCE_NM,
                    self.arm_speed_limits[arm.index()][k],
                )?;
            }
            Ok(())
        })
    }

    fn command_gripper(&mut self, arm: Arm, opening_m: f64) -> Result<(), RobotError> {
        if !opening_m.is_finite() {
            return Err(RobotError::Simulator(format!("gripper opening {opening_m} is not finite")));
        }
        with_python(|py| {
            if opening_m > self.gripper_opening(arm)? {
                self.release(py, arm)?;
            }
            let angle = finger_angle_for_opening(opening_m);
            for &f in &self.fingers[arm.index()] {
                self.hold_joint(py, f, angle, FINGER_FORCE_NM, FINGER_SPEED_RAD_S)?;
            }
            Ok(())
        })
    }

    fn gripper_opening(&self, arm: Arm) -> Result<f64, RobotError> {
        with_python(|py| {
            let state = self.call(py, "getJointState", (self.robot, self.fingers[arm.index()][0]), None)?;
            let angle: f64 = state.get_item(0).and_then(|v| v.extract()).map_err(python_error("getJointState"))?;
            Ok(opening_for_finger_angle(angle))
        })
    }

    fn close_gripper(&mut self, arm: Arm) -> Result<Option<Held>, RobotError> {
        if let Some((held, _)) = self.grasps[arm.index()] {
            return Ok(Some(held));
        }
        let opening = self.gripper_opening(arm)?;
        let held = with_python(|py| {
            let world_from_tool = self.link_pose(py, self.robot, self.tools[arm.index()], false)?;
            let palm = self.palms[arm.index()];
            let world_from_palm = self.link_pose(py, self.robot, palm, true)?;
            if let Some(k) = self.rope_link_between_pads(py, &world_from_tool, opening)? {
                let body = self.rope.as_ref().map_or(-1, |r| r.bodies[k]);
                let palm_from_link = world_from_palm.inverse() * self.body_pose(py, body)?;
                let fixed = self.constant(py, "JOINT_FIXED")?;
                let c: i32 = self
                    .call(
                        py,
                        "createConstraint",
                        (self.robot, palm, body, -1, fixed, [0.0, 0.0, 0.0]),
                        Some(kwargs!(py;
                            "parentFramePosition" => palm_from_link.translation.vector.as_slice().to_vec(),
                            "parentFrameOrientation" => xyzw(&palm_from_link.rotation),
                            "childFramePosition" => [0.0, 0.0, 0.0],
                            "childFrameOrientation" => [0.0, 0.0, 0.0, 1.0],
                        )),
                    )?
                    .extract()
                    .map_err(python_error("createConstraint"))?;
                self.call(py, "changeConstraint", (c,), Some(kwargs!(py; "maxForce" => GRASP_FORCE_N)))?;
                return Ok(Some((Held::RopeLink(k), vec![c])));
            }
            let nodes = self.towel_nodes_between_pads(&world_from_tool, opening)?;
            if let (Some(towel), false) = (&self.towel, nodes.is_empty()) {
                let mut anchors = Vec::new();
                for &(n, position) in &nodes {
                    let in_palm = world_from_palm.inverse_transform_point(&position);
                    let a: i32 = self
                        .call(
                            py,
                            "createSoftBodyAnchor",
                            (towel.body, n, self.robot, palm, in_palm.coords.as_slice().to_vec()),
                            None,
                        )?
                        .extract()
                        .map_err(python_error("createSoftBodyAnchor"))?;
                    anchors.push(a);
                }
                return Ok(Some((Held::TowelNodes(nodes.len()), anchors)));
            }
            Ok(None)
        })?;
        // The fingers close on whatever they hold (or fully).
        let angle = finger_angle_for_opening(0.0);
        with_python(|py| {
            for &f in &self.fingers[arm.index()] {
                self.hold_joint(py, f, angle, FINGER_FORCE_NM, FINGER_SPEED_RAD_S)?;
            }
            Ok(())
        })?;
        self.grasps[arm.index()] = held;
        Ok(self.held(arm))
    }

    fn held(&self, arm: Arm) -> Option<Held> {
        self.grasps[arm.index()].as_ref().map(|(h, _)| *h)
    }

    fn add_rope(&mut self, spec: &RopeSpec, centre_line: &[Point3<f64>]) -> Result<(), RobotError> {
        if centre_line.len() != spec.links + 1 || spec.links < 2 {
            return Err(RobotError::Simulator(format!(
                "a rope of {} links needs {} centre-line points, got {}",
                spec.links,
                spec.links + 1,
                centre_line.len()
            )));
        }
        let rope = with_python(|py| {
            let half = spec.link_length_m / 2.0;
            let height = (spec.link_length_m - 2.0 * spec.radius_m).max(1e-4);
            let mass = spec.mass_kg / spec.links as f64;
            let rgba = [spec.rgb[0], spec.rgb[1], spec.rgb[2], 1.0];
            let mut bodies = Vec::with_capacity(spec.links);
            for w in centre_line.windows(2) {
                let direction = w[1] - w[0];
                let rotation = UnitQuaternion::rotation_between(&Vector3::z(), &direction)
                    .unwrap_or_else(|| UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI));
                let centre = nalgebra::center(&w[0], &w[1]);
                let body = self.add_body(
                    py,
                    "GEOM_CAPSULE",
                    &kwargs!(py; "radius" => spec.radius_m, "height" => height),
                    rgba,
                    mass,
                    [centre.x, centre.y, centre.z],
                    xyzw(&rotation),
                )?;
                self.call(
                    py,
                    "changeDynamics",
                    (body, -1),
                    Some(kwargs!(py;
                        "lateralFriction" => spec.friction,
                        "rollingFriction" => 1e-3,
                        "spinningFriction" => 1e-3,
                        "linearDamping" => 0.4,
                        "angularDamping" => 0.4,
                    )),
                )?;
                bodies.push(body);
            }
            let p2p = self.constant(py, "JOINT_POINT2POINT")?;
            for pair in bodies.windows(2) {
                let c = self.call(
                    py,
                    "createConstraint",
                    (pair[0], -1, pair[1], -1, p2p, [0.0, 0.0, 0.0], [0.0, 0.0, half], [0.0, 0.0, -half]),
                    None,
                )?;
                self.call(py, "changeConstraint", (c,), Some(kwargs!(py; "maxForce" => 200.0)))?;
                self.call(py, "setCollisionFilterPair", (pair[0], pair[1], -1, -1, 0), None)?;
            }
            Ok(Rope { bodies, link_length_m: spec.link_length_m })
        })?;
        self.rope = Some(rope);
        Ok(())
    }

    fn rope_centre_line(&self) -> Result<Option<Vec<Point3<f64>>>, RobotError> {
        let Some(rope) = &self.rope else { return Ok(None) };
        with_python(|py| {
            let half = rope.link_length_m / 2.0;
            let mut ends = Vec::with_capacity(rope.bodies.len());
            for &b in &rope.bodies {
                let pose = self.body_pose(py, b)?;
                ends.push((pose * Point3::new(0.0, 0.0, -half), pose * Point3::new(0.0, 0.0, half)));
            }
            let mut line = Vec::with_capacity(ends.len() + 1);
            line.push(ends[0].0);
            for w in ends.windows(2) {
                line.push(nalgebra::center(&w[0].1, &w[1].0));
            }
            line.push(ends[ends.len() - 1].1);
            Ok(Some(line))
        })
    }

    fn add_towel(&mut self, spec: &TowelSpec, world_from_towel: &Isometry3<f64>) -> Result<(), RobotError> {
        if spec.nodes_per_side < 2 || !spec.size_m.is_finite() || spec.size_m <= 0.0 {
            return Err(RobotError::Simulator(format!(
                "a towel needs 2 or more nodes per side and a positive size, got {} nodes and {} m",
                spec.nodes_per_side, spec.size_m
            )));
        }
        let mesh = self.write_towel_mesh(spec)?;
        let body = with_python(|py| {
            let body: i32 = self
                .call(
                    py,
                    "loadSoftBody",
                    (mesh.to_string_lossy().into_owned(),),
                    Some(kwargs!(py;
                        "basePosition" => world_from_towel.translation.vector.as_slice().to_vec(),
                        "baseOrientation" => xyzw(&world_from_towel.rotation),
                        "scale" => 1.0,
                        "mass" => spec.mass_kg,
                        "useNeoHookean" => 0,
                        "useBendingSprings" => 1,
                        "useMassSpring" => 1,
                        "springElasticStiffness" => 40.0,
                        "springDampingStiffness" => 0.1,
                        "springBendingStiffness" => 2.0,
                        "springDampingAllDirections" => 1,
                        "useSelfCollision" => 1,
                        "frictionCoeff" => 0.8,
                        "useFaceContact" => 1,
                        "collisionMargin" => 0.004,
                    )),
                )?
                .extract()
                .map_err(python_error("loadSoftBody"))?;
            let rgba = [spec.rgb[0], spec.rgb[1], spec.rgb[2], 1.0];
            self.call(py, "changeVisualShape", (body, -1), Some(kwargs!(py; "rgbaColor" => rgba, "flags" => 0)))?;
            Ok(body)
        })?;
        self.towel = Some(Towel { body, nodes: spec.nodes_per_side * spec.nodes_per_side, handle: None });
        Ok(())
    }

    fn towel_nodes(&self) -> Result<Option<Vec<Point3<f64>>>, RobotError> {
        let Some(towel) = &self.towel else { return Ok(None) };
        with_python(|py| {
            let flag = self.constant(py, "MESH_DATA_SIMULATION_MESH")?;
            let data = self.call(py, "getMeshData", (towel.body, -1), Some(kwargs!(py; "flags" => flag)))?;
            let vertices: Vec<[f64; 3]> =
                data.get_item(1).and_then(|v| v.extract()).map_err(python_error("getMeshData"))?;
            if vertices.len() != towel.nodes {
                return Err(RobotError::Simulator(format!(
                    "the towel has {} simulated nodes, {} expected",
                    vertices.len(),
                    towel.nodes
                )));
            }
            Ok(Some(vertices.into_iter().map(Point3::from).collect()))
        })
    }

    fn hold_towel_nodes(&mut self, nodes: &[usize], handle: &Point3<f64>) -> Result<(), RobotError> {
        let Some(towel) = &self.towel else { return Err(RobotError::Simulator("there is no towel to hold".into())) };
        if let Some(&bad) = nodes.iter().find(|&&n| n >= towel.nodes) {
            return Err(RobotError::Simulator(format!(
                "towel node {bad} out of range (the towel has {})",
                towel.nodes
            )));
        }
        let body = towel.body;
        with_python(|py| {
            self.remove_towel_handle(py)?;
            if nodes.is_empty() {
                return Ok(());
            }
            let grip = self.add_body(
                py,
                "GEOM_SPHERE",
                &kwargs!(py; "radius" => 0.005),
                [0.0, 0.0, 0.0, 0.0],
                0.0,
                [handle.x, handle.y, handle.z],
                [0.0, 0.0, 0.0, 1.0],
            )?;
            self.call(py, "setCollisionFilterGroupMask", (grip, -1, 0, 0), None)?;
            let world = self.towel_nodes()?.unwrap_or_default();
            let mut anchors = Vec::with_capacity(nodes.len());
            for &n in nodes {
                let offset = world[n] - handle;
                let a: i32 = self
                    .call(py, "createSoftBodyAnchor", (body, n, grip, -1, offset.as_slice().to_vec()), None)?
                    .extract()
                    .map_err(python_error("createSoftBodyAnchor"))?;
                anchors.push(a);
            }
            if let Some(t) = self.towel.as_mut() {
                t.handle = Some((grip, anchors));
            }
            Ok(())
        })
    }

    fn move_towel_handle(&mut self, handle: &Point3<f64>) -> Result<(), RobotError> {
        let Some((grip, _)) = self.towel.as_ref().and_then(|t| t.handle.as_ref()) else {
            return Err(RobotError::Simulator("no towel nodes are held".into()));
        };
        with_python(|py| {
            self.call(
                py,
                "resetBasePositionAndOrientation",
                (*grip, [handle.x, handle.y, handle.z], [0.0, 0.0, 0.0, 1.0]),
                None,
            )?;
            Ok(())
        })
    }

    fn clear_objects(&mut self) -> Result<(), RobotError> {
        with_python(|py| {
            for arm in Arm::BOTH {
                self.release(py, arm)?;
            }
            self.remove_towel_handle(py)?;
            let mut bodies: Vec<i32> = self.rope.take().map(|r| r.bodies).unwrap_or_default();
            bodies.extend(self.towel.take().map(|t| t.body));
            for b in bodies {
                self.call(py, "removeBody", (b,), None)?;
            }
            Ok(())
        })
    }

    fn capture(&mut self) -> Result<CameraFrame, RobotError> {
        let spec = self.config.camera;
        let [pan, tilt] = self.config.head_pan_tilt_rad;
        let world_from_camera = self.pr2.camera_pose(self.config.torso_m, pan, tilt);
        let k = spec.intrinsics;
        with_python(|py| {
            let renderer = self.constant(py, "ER_TINY_RENDERER")?;
            let flags = self.constant(py, "ER_SEGMENTATION_MASK_OBJECT_AND_LINKINDEX")?;
            let image = self.call(
                py,
                "getCameraImage",
                (k.width, k.height),
                Some(kwargs!(py;
                    "viewMatrix" => gl_view(&world_from_camera).to_vec(),
                    "projectionMatrix" => k.gl_projection(spec.near_m, spec.far_m).to_vec(),
                    "renderer" => renderer,
                    "flags" => flags,
                    "shadow" => 0,
                    "lightDirection" => LIGHT_DIRECTION,
                )),
            )?;
            let item = |i: usize| image.get_item(i).map_err(python_error("getCameraImage"));
            let rgba = PyBuffer::<u8>::get(&item(2)?)
                .and_then(|b| b.to_vec(py))
                .map_err(python_error("getCameraImage rgb"))?;
            let depth = PyBuffer::<f32>::get(&item(3)?)
                .and_then(|b| b.to_vec(py))
                .map_err(python_error("getCameraImage depth"))?;
            let segmentation = PyBuffer::<i32>::get(&item(4)?)
                .and_then(|b| b.to_vec(py))
                .map_err(python_error("getCameraImage segmentation"))?;
            let pixels = (k.width * k.height) as usize;
            if rgba.len() != 4 * pixels || depth.len() != pixels || segmentation.len() != pixels {
                return Err(RobotError::Simulator(format!(
                    "getCameraImage returned an image of the wrong size ({} bytes for {pixels} pixels)",
                    rgba.len()
                )));
            }
            Ok(CameraFrame {
                intrinsics: k,
                world_from_camera,
                rgb: rgba.chunks_exact(4).flat_map(|p| [p[0], p[1], p[2]]).collect(),
                depth_m: depth.into_iter().map(|d| linear_depth(d, spec.near_m, spec.far_m)).collect(),
                segmentation: segmentation
                    .into_iter()
                    .map(|s| (s >= 0).then(|| (s & ((1 << 24) - 1), (s >> 24) - 1)))
                    .collect(),
            })
        })
        .map(|mut frame| {
            if let Some(towel) = &self.towel {
                frame.shade_body(towel.body, &Vector3::from(LIGHT_DIRECTION));
            }
            frame
        })
    }

    fn object_ids(&self) -> ObjectIds {
        ObjectIds {
            table: Some(self.table),
            robot: Some(self.robot),
            rope_links: self.rope.as_ref().map(|r| r.bodies.clone()).unwrap_or_default(),
            towel: self.towel.as_ref().map(|t| t.body),
        }
    }
}

impl Drop for PyBullet {
    fn drop(&mut self) {
        // Nothing useful can be done with an error while dropping: the client is gone
        // either way when the process ends.
        let _ = with_python(|py| self.call(py, "disconnect", (), None).map(|_| ()));
    }
}
