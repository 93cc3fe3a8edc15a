//! The PR2 world in PyBullet: grasping a rope and a towel, and the head camera.

use lfd_robot::pr2::{Arm, Pr2, pointing_down};
use lfd_robot::sim::pybullet::PyBullet;
use lfd_robot::sim::{Held, RopeSpec, Simulator, TowelSpec, WorldConfig};
use lfd_robot::teleop::{MotionParams, close_gripper, move_tool, open_gripper, tool_pose};
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};

fn world() -> PyBullet {
    PyBullet::new(Pr2::builtin().expect("built-in PR2"), WorldConfig::default()).expect("PyBullet world")
}

fn above(p: Point3<f64>, height_m: f64) -> Isometry3<f64> {
    Isometry3::from_parts(Translation3::new(p.x, p.y, p.z + height_m), pointing_down())
}

#[test]
fn bare_table_cloud_lies_on_the_table_plane() {
    let mut sim = world();
    sim.step(10).unwrap();
    let frame = sim.capture().unwrap();
    let cloud = frame.cloud();
    let table = sim.object_ids().table;
    let spec = WorldConfig::default().table;
    // Pixels of the table body over its top face (its front face is in view too).
    let over_top = |p: &Point3<f64>| {
        p.x > spec.x_m[0] + 0.01 && p.x < spec.x_m[1] - 0.01 && p.y > spec.y_m[0] + 0.01 && p.y < spec.y_m[1] - 0.01
    };
    let on_table: Vec<f64> = cloud
        .points
        .iter()
        .zip(&cloud.pixels)
        .filter(|(p, px)| {
            frame.segmentation[(px[1] * frame.intrinsics.width + px[0]) as usize].map(|s| s.0) == table && over_top(p)
        })
        .map(|(p, _)| (p.z - spec.top_z_m).abs())
        .collect();
    assert!(on_table.len() > 20_000, "the camera sees {} table points", on_table.len());
    let within = on_table.iter().filter(|&&d| d < 0.005).count() as f64 / on_table.len() as f64;
    eprintln!("{:.2} % of {} table points within 5 mm of the plane", 100.0 * within, on_table.len());
    assert!(within >= 0.95, "{:.1} % of table points within 5 mm of its plane", 100.0 * within);
}

#[test]
fn pr2_grasps_a_rope_segment_and_lifts_it_20_cm() {
    let mut sim = world();
    let spec = RopeSpec::default();
    let z = WorldConfig::default().table.top_z_m + spec.radius_m + 0.001;
    let line: Vec<Point3<f64>> =
        (0..=spec.links).map(|i| Point3::new(0.6, -0.5 + i as f64 * spec.link_length_m, z)).collect();
    sim.add_rope(&spec, &line).unwrap();
    sim.step(120).unwrap();
    let params = MotionParams::default();
    let arm = Arm::Right;
    let grasp_point = sim.rope_centre_line().unwrap().unwrap()[12];
    // Fingers across the rope: the rope runs along y, so turn the tool a quarter turn.
    let across = |p: Point3<f64>, h: f64| {
        let mut pose = above(p, h);
        pose.rotation =
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::FRAC_PI_2) * pose.rotation;
        pose
    };
    open_gripper(&mut sim, arm).unwrap();
    move_tool(&mut sim, arm, &across(grasp_point, 0.10), &params).unwrap();
    move_tool(&mut sim, arm, &across(grasp_point, 0.013), &params).unwrap();
    let held = close_gripper(&mut sim, arm).unwrap();
    assert!(matches!(held, Some(Held::RopeLink(k)) if (10..=14).contains(&k)), "held {held:?}");
    move_tool(&mut sim, arm, &across(grasp_point, 0.213), &params).unwrap();
    sim.step(240).unwrap();
    let line = sim.rope_centre_line().unwrap().unwrap();
    let lifted = line[12].z - grasp_point.z;
    assert!(lifted > 0.18, "the grasped point rose {lifted:.3} m");
    assert!(tool_pose(&sim, arm).unwrap().translation.z - line[12].z < 0.03, "the rope slipped out of the gripper");
}

#[test]
fn pr2_grasps_a_towel_corner_and_lifts_it() {
    let mut sim = world();
    let spec = TowelSpec::default();
    let top = WorldConfig::default().table.top_z_m;
    let corner = Isometry3::from_parts(Translation3::new(0.5, -0.35, top + 0.01), UnitQuaternion::identity());
    sim.add_towel(&spec, &corner).unwrap();
    sim.step(240).unwrap();
    let nodes = sim.towel_nodes().unwrap().unwrap();
    let first = nodes[0];
    let params = MotionParams::default();
    let arm = Arm::Right;
    open_gripper(&mut sim, arm).unwrap();
    move_tool(&mut sim, arm, &above(first, 0.10), &params).unwrap();
    move_tool(&mut sim, arm, &above(first, 0.012), &params).unwrap();
    let held = close_gripper(&mut sim, arm).unwrap();
    assert!(matches!(held, Some(Held::TowelNodes(n)) if n >= 1), "held {held:?}");
    move_tool(&mut sim, arm, &above(first, 0.25), &params).unwrap();
    sim.step(240).unwrap();
    let nodes = sim.towel_nodes().unwrap().unwrap();
    assert!(nodes[0].z - first.z > 0.2, "the corner rose {:.3} m", nodes[0].z - first.z);
    let far = nodes[nodes.len() - 1];
    assert!((far.z - top).abs() < 0.03, "the far corner should stay on the table, at {:.3}", far.z);
}

#[test]
fn generated_rope_scenes_have_the_configuration_their_step_asks_for() {
    use lfd_robot::scene::{Surface, Task, Truth, generate, rope::RopeStep};
    let mut sim = world();
    let table = WorldConfig::default().table;
    let seeds = 20;
    for step in RopeStep::ALL {
        let (mut made, mut first_try) = (0, 0);
        for seed in 0..seeds {
            let Ok(scene) = generate(&mut sim, Task::Rope, &step.number().to_string(), seed, &table) else { continue };
            let Truth::Rope(truth) = &scene.truth else { panic!("a rope scene") };
            // Whatever the generator returns is what was asked.
            assert!(truth.is_as_asked(step) && truth.knot_determinant == 1, "{step:?} seed {seed}: {}", truth.pattern);
            let rope_points = scene.cloud.surface.iter().filter(|s| **s == Surface::Rope).count();
            assert!(rope_points > 300, "the camera sees {rope_points} rope points");
            assert!(
                scene
                    .cloud
                    .rope_s_m
                    .iter()
                    .zip(&scene.cloud.surface)
                    .all(|(s, k)| (*k == Surface::Rope) == (*s >= 0.0))
            );
            made += 1;
            first_try += usize::from(scene.attempts == 1);
        }
        eprintln!("{step:?}: {made} of {seeds} seeds made, {first_try} on the first layout");
        assert!(made * 100 >= 95 * seeds as usize, "{step:?}: only {made} of {seeds} seeds gave a scene");
    }
}

#[test]
fn the_same_seed_gives_the_same_scene_after_a_reset() {
    use lfd_robot::scene::{Task, Truth, generate};
    let mut sim = world();
    let table = WorldConfig::default().table;
    let line = |sim: &mut PyBullet| {
        let scene = generate(sim, Task::Rope, "2", 9, &table).unwrap();
        let Truth::Rope(t) = scene.truth else { panic!("a rope scene") };
        (t.centre_line, scene.frame.rgb)
    };
    let first = line(&mut sim);
    // Move an arm and grasp nothing, then reset: the world is as built.
    let home = sim.pr2().home_configuration(Arm::Left, sim.torso_m()).unwrap();
    sim.command_arm(Arm::Left, &[0.5, 0.0, 0.0, -0.5, 0.0, -0.5, 0.0]).unwrap();
    sim.step(100).unwrap();
    sim.reset().unwrap();
    assert!(sim.time_secs().abs() < 1e-12 && sim.rope_centre_line().unwrap().is_none());
    let again = sim.arm_joints(Arm::Left).unwrap();
    assert!(home.iter().zip(&again).all(|(a, b)| (a - b).abs() < 1e-9));
    assert_eq!(line(&mut sim), first, "same seed, same rope and same image");
}

#[test]
fn scripted_carries_make_a_loop_lay_the_end_over_it_and_knot_the_rope() {
    use lfd_robot::motion::LineParams;
    use lfd_robot::scene::rope::RopeStep;
    use lfd_robot::scene::{Task, generate};
    use lfd_robot::script::{CarryHeights, perform, plan, reachable_yaw};

    let mut sim = world();
    let table = WorldConfig::default().table;
    let line = LineParams::default();
    // Steps 1 and 2 get 8 scenes each and must be right in 4 of 5 performed carries;
    // step 3, whose strand has to land on a tail of a few centimetres, gets 24 and must be
    // right in 1 of 3 (5 of the 11 it performs are).
    for (step, scenes, (right, of)) in
        [(RopeStep::NoCrossing, 8, (4, 5)), (RopeStep::Loop, 8, (4, 5)), (RopeStep::ReadyToPull, 24, (1, 3))]
    {
        let heights = CarryHeights::of(step);
        let (mut performed, mut succeeded) = (0_usize, 0_usize);
        for seed in 1000..1000 + scenes {
            sim.reset().unwrap();
            generate(&mut sim, Task::Rope, &step.number().to_string(), seed, &table).unwrap();
            let rope = sim.rope_centre_line().unwrap().unwrap();
            let Some(carry) =
                plan(step, &rope).into_iter().find(|c| reachable_yaw(&sim, c, &table, &heights, &line.ik).is_some())
            else {
                continue;
            };
            let held = perform(&mut sim, &carry, &table, &heights, &line).unwrap();
            assert!(matches!(held, Held::RopeLink(_)), "{held:?}");
            sim.step(240).unwrap();
            performed += 1;
            let outcome = step.outcome(&sim.rope_centre_line().unwrap().unwrap());
            succeeded += usize::from(outcome.success);
            eprintln!("step {} seed {seed}: `{}` (goal `{}`)", step.number(), outcome.pattern, outcome.goal);
        }
        eprintln!("step {}: {succeeded} of {performed} carries succeeded", step.number());
        assert!(performed >= 4, "step {}: only {performed} of {scenes} scenes had a carry in reach", step.number());
        assert!(
            succeeded * of >= performed * right,
            "step {}: {succeeded} of {performed} carries succeeded",
            step.number()
        );
    }
}

#[test]
fn a_description_with_screw_joints_loads_and_leaves_no_copy_behind() {
    let dir = std::env::temp_dir().join(format!("lfd-screw-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let screw = r#"<link name="lead_screw_link"/>
      <joint name="lead_screw_joint" type="screw"><parent link="torso_lift_link"/><child link="lead_screw_link"/></joint>
    </robot>"#;
    let path = dir.join("pr2.urdf");
    std::fs::write(&path, lfd_robot::pr2::BUILTIN_URDF.replacen("</robot>", screw, 1)).unwrap();
    let mut sim = PyBullet::new(Pr2::from_file(&path).unwrap(), WorldConfig::default()).expect("PyBullet world");
    // Built again on reset, from a copy made anew.
    sim.reset().unwrap();
    sim.step(10).unwrap();
    let left: Vec<_> = std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().file_name()).collect();
    assert_eq!(left, [std::ffi::OsString::from("pr2.urdf")]);
    std::fs::remove_dir_all(&dir).unwrap();
}
