//! Demos written and read back, values refused at write and at read, damaged files
//! reported, recordings recovered, and the library's index.

mod common;

use lfd_demos::{DemoError, DemoWriter, Library, read_demo, recover};
use proptest::prelude::*;
use rand::{Rng, SeedableRng};

proptest! {
    #![proptest_config(ProptestConfig::with_cases(12))]
    #[test]
    fn a_demo_reads_back_equal_field_by_field(seed in 0u64..1000, points in 0usize..500, classes in 0usize..5, samples in 0usize..40) {
        let dir = tempfile::tempdir().unwrap();
        let demo = common::demo(seed, 16, 12, points, classes, samples);
        let path = common::write(&dir.path().join("d.mcap"), &demo).unwrap();
        common::assert_same(&read_demo(&path).unwrap(), &demo);
        prop_assert!(!dir.path().join("d.mcap.partial").exists());
    }
}

#[test]
fn segments_split_at_gripper_events() {
    let demo = common::demo(1, 8, 6, 10, 0, 35);
    let segments = demo.segments();
    // Both arms open for samples 0-9, closed 10-19, open 20-29, closed 30-34: events at
    // samples 10, 20 and 30 (both arms at once), so four segments.
    assert_eq!(segments.len(), 4, "{segments:?}");
    assert_eq!(segments[1].starts_with, "left close, right close");
    assert_eq!(segments[2].starts_with, "left open, right open");
    assert_eq!(segments[0].start_ns, 1);
    assert_eq!(segments[3].end_ns, demo.duration_ns());
}

#[test]
fn marks_read_back_in_order_and_start_segments() {
    let dir = tempfile::tempdir().unwrap();
    let demo = common::demo(3, 8, 6, 10, 0, 8);
    let path = dir.path().join("d.mcap");
    let mut w = DemoWriter::create(&path, demo.info.clone(), demo.scene.clone(), &common::specs(&demo)).unwrap();
    for (k, (l, r)) in demo.arms[0].samples.iter().zip(&demo.arms[1].samples).enumerate() {
        w.push("left", l.clone()).unwrap();
        w.push("right", r.clone()).unwrap();
        if k == 3 {
            w.mark(l.time_ns, "reach").unwrap();
        }
        if k == 5 {
            w.mark(l.time_ns, "").unwrap();
        }
    }
    let read = read_demo(&w.finish().unwrap()).unwrap();
    let times: Vec<u64> = read.marks.iter().map(|m| m.time_ns).collect();
    assert_eq!(times, [demo.arms[0].samples[3].time_ns, demo.arms[0].samples[5].time_ns]);
    assert_eq!(read.marks[0].label, "reach");
    let starts: Vec<String> = read.segments().into_iter().map(|s| s.starts_with).collect();
    assert_eq!(starts, ["start", "mark reach", "mark"]);
    // A demo whose marks are out of order is refused, naming the field.
    let mut bad = read.clone();
    bad.marks.reverse();
    let err = bad.validate().unwrap_err();
    assert!(err.to_string().contains("marks[1].time_ns"), "{err}");
}

#[test]
fn bad_values_are_refused_at_write_with_the_field_named() {
    let dir = tempfile::tempdir().unwrap();
    let demo = common::demo(2, 8, 6, 10, 2, 5);
    let mut short_image = demo.clone();
    short_image.scene.rgb.pop();
    let mut bad_id = demo.clone();
    bad_id.info.id = "../escape".into();
    let mut bad_cloud = demo.clone();
    bad_cloud.scene.cloud.rgb.pop();
    // A camera whose image, depth and cloud a reader would refuse to take in (its
    // images are never made: the size is refused first).
    let mut huge = demo.clone();
    (huge.scene.camera.width, huge.scene.camera.height) = (16_384, 8_192);
    for (what, d, field) in [
        ("image", short_image, "scene.rgb"),
        ("id", bad_id, "id"),
        ("cloud", bad_cloud, "scene.cloud.rgb"),
        ("huge", huge, "bytes of image, depth and cloud (16384x8192 pixels, 10 points): at most"),
    ] {
        let err = DemoWriter::create(
            &dir.path().join(format!("{what}.mcap")),
            d.info.clone(),
            d.scene.clone(),
            &common::specs(&d),
        )
        .err()
        .unwrap();
        assert!(err.to_string().contains(field), "{what}: {err}");
    }
    let mut w =
        DemoWriter::create(&dir.path().join("ok.mcap"), demo.info.clone(), demo.scene.clone(), &common::specs(&demo))
            .unwrap();
    let good = demo.arms[0].samples[1].clone();
    w.push("left", good.clone()).unwrap();
    let mut nan = good.clone();
    nan.time_ns += 10;
    nan.world_from_tool.translation[1] = f64::NAN;
    let mut early = good.clone();
    early.time_ns -= 1;
    let mut joints = good.clone();
    joints.time_ns += 10;
    joints.joints.pop();
    let mut skew = good.clone();
    skew.time_ns += 10;
    skew.world_from_tool.rotation_xyzw = [0.0, 0.0, 0.0, 2.0];
    for (sample, field) in [(nan, "world_from_tool"), (early, "time_ns"), (joints, "joints"), (skew, "unit quaternion")]
    {
        let err = w.push("left", sample).unwrap_err();
        assert!(matches!(err, DemoError::Field { .. }) && err.to_string().contains(field), "{err}");
    }
    assert!(w.push("middle", good).unwrap_err().to_string().contains("middle"));
    w.finish().unwrap();
}

#[test]
fn demos_are_never_overwritten() {
    let dir = tempfile::tempdir().unwrap();
    let demo = common::demo(3, 8, 6, 10, 0, 5);
    let path = common::write(&dir.path().join("d.mcap"), &demo).unwrap();
    let before = std::fs::read(&path).unwrap();
    let err = common::write(&path, &common::demo(4, 8, 6, 10, 0, 5)).unwrap_err();
    assert!(matches!(err, DemoError::Exists { .. }), "{err}");
    assert_eq!(std::fs::read(&path).unwrap(), before);
}

/// A file whose `lfd.demo` metadata says format version `version`.
fn with_version(path: &std::path::Path, version: &str) {
    let mut w = mcap::Writer::new(std::io::BufWriter::new(std::fs::File::create(path).expect("writing the test file")))
        .expect("writing the test file");
    let metadata = std::collections::BTreeMap::from([("format_version".to_owned(), version.to_owned())]);
    w.write_metadata(&mcap::records::Metadata { name: "lfd.demo".into(), metadata }).expect("writing the test file");
    w.finish().expect("writing the test file");
}

#[test]
fn damaged_files_are_rejected_naming_the_file_and_the_problem() {
    let dir = tempfile::tempdir().unwrap();
    let demo = common::demo(5, 64, 48, 2000, 2, 200);
    let path = common::write(&dir.path().join("d.mcap"), &demo).unwrap();
    let bytes = std::fs::read(&path).unwrap();
    assert!(bytes.len() > 16 * 4096, "a file of several 4 KiB blocks ({} bytes)", bytes.len());
    let damaged = dir.path().join("damaged.mcap");
    for cut in (0..bytes.len()).step_by(4096) {
        std::fs::write(&damaged, &bytes[..cut]).unwrap();
        let err = read_demo(&damaged).unwrap_err();
        assert!(err.to_string().contains("damaged.mcap"), "cut at {cut}: {err}");
        assert!(matches!(err, DemoError::Corrupt { .. }), "cut at {cut}: {err}");
    }
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
    let mut rejected = 0;
    for _ in 0..200 {
        let mut flipped = bytes.clone();
        for _ in 0..rng.random_range(1..4) {
            let i = rng.random_range(0..flipped.len());
            flipped[i] ^= 1 << rng.random_range(0..8);
        }
        std::fs::write(&damaged, &flipped).unwrap();
        // A flip in padding-free data is either caught or, in a byte nothing reads (the
        // summary's offsets table, say), harmless; it is never a panic or a wrong demo.
        match read_demo(&damaged) {
            Err(e) => {
                assert!(e.to_string().contains("damaged.mcap"), "{e}");
                rejected += 1;
            }
            Ok(read) => common::assert_same(&read, &demo),
        }
    }
    eprintln!("{rejected} of 200 files with bit flips rejected");
    assert!(rejected > 150, "only {rejected} of 200 damaged files were rejected");
    let err = read_demo(&dir.path().join("absent.mcap")).unwrap_err();
    assert!(matches!(err, DemoError::Io { .. }) && err.to_string().contains("absent.mcap"));
    with_version(&damaged, "7");
    let err = read_demo(&damaged).unwrap_err();
    assert!(matches!(err, DemoError::Version { ref found, .. } if found == "7"), "{err}");
}

#[test]
fn an_abandoned_recording_recovers_to_the_samples_it_flushed() {
    let dir = tempfile::tempdir().unwrap();
    let demo = common::demo(6, 16, 12, 100, 0, 60);
    let path = dir.path().join("d.mcap");
    let mut w = DemoWriter::create(&path, demo.info.clone(), demo.scene.clone(), &common::specs(&demo)).unwrap();
    for s in &demo.arms[0].samples[..40] {
        w.push("left", s.clone()).unwrap();
    }
    let marked = [demo.arms[0].samples[10].time_ns, demo.arms[0].samples[30].time_ns];
    w.mark(marked[0], "reach").unwrap();
    w.mark(marked[1], "").unwrap();
    w.flush().unwrap();
    // While the writer lives, its recording is not recovered from under it.
    assert!(matches!(recover(w.partial_path()), Err(DemoError::Busy { .. })));
    drop(w);
    assert!(!path.exists());
    let recovered = recover(&dir.path().join("d.mcap.partial")).unwrap();
    assert_eq!(recovered.samples, 40);
    // Named by the id its metadata holds.
    assert_eq!(recovered.path, dir.path().join("demo-6.mcap"));
    let read = read_demo(&recovered.path).unwrap();
    assert_eq!(read.arms[0].samples, demo.arms[0].samples[..40]);
    assert!(read.arms[1].samples.is_empty());
    // The segment marks survive with the samples.
    let marks: Vec<(u64, &str)> = read.marks.iter().map(|m| (m.time_ns, m.label.as_str())).collect();
    assert_eq!(marks, [(marked[0], "reach"), (marked[1], "")]);
    assert!(read.info.notes.contains("recovered"));
    assert!(!dir.path().join("d.mcap.partial").exists());
    // A partial file that lost even its scene is reported, not turned into a demo.
    std::fs::write(dir.path().join("e.mcap.partial"), &std::fs::read(&recovered.path).unwrap()[..300]).unwrap();
    let err = recover(&dir.path().join("e.mcap.partial")).unwrap_err();
    assert!(err.to_string().contains("cannot recover"), "{err}");
    assert!(!dir.path().join("e.mcap").exists());
}

#[test]
fn the_library_lists_removes_to_trash_and_rebuilds_a_stale_index() {
    let dir = tempfile::tempdir().unwrap();
    let library = Library::new(dir.path());
    for seed in 0..5 {
        let mut demo = common::demo(seed, 8, 6, 20, 0, 10);
        demo.info.step = (1 + seed % 2).to_string();
        let mut w = library.record(demo.info.clone(), demo.scene.clone(), &common::specs(&demo)).unwrap();
        for s in &demo.arms[0].samples {
            w.push("left", s.clone()).unwrap();
        }
        w.finish().unwrap();
    }
    assert!(dir.path().join("rope-overhand/2/demo-1.mcap").is_file());
    let (entries, unreadable) = library.entries();
    assert_eq!(entries.len(), 5);
    assert!(unreadable.is_empty());
    assert!(dir.path().join("index.json").is_file());
    let again = library.find("demo-3").unwrap();
    assert_eq!(again.info.step, "2");
    assert!(again.duration_ns > 0 && again.messages > 5);
    // The same id cannot be recorded twice, even under another step.
    let mut clash = common::demo(3, 8, 6, 20, 0, 1);
    clash.info.step = "1".into();
    assert!(matches!(library.record(clash.info.clone(), clash.scene.clone(), &[]), Err(DemoError::Exists { .. })));
    // Remove goes to the trash; the index follows; a damaged index is rebuilt.
    let trashed = library.remove("demo-0").unwrap();
    assert!(trashed.starts_with(dir.path().join(".trash")) && trashed.is_file());
    std::fs::write(dir.path().join("index.json"), "{ not json").unwrap();
    let (entries, _) = library.entries();
    assert_eq!(entries.len(), 4);
    assert!(matches!(library.find("demo-0"), Err(DemoError::NotFound { .. })));
    // A file that is not a demo is reported, not listed.
    std::fs::write(dir.path().join("rope-overhand/1/junk.mcap"), b"junk").unwrap();
    let (entries, unreadable) = library.entries();
    assert_eq!((entries.len(), unreadable.len()), (4, 1));
    assert!(unreadable[0].error.to_string().contains("junk.mcap"));
}

#[test]
fn two_writers_on_one_library_keep_the_index_whole() {
    let dir = tempfile::tempdir().unwrap();
    let workers: Vec<_> = (0..2u64)
        .map(|w| {
            let root = dir.path().to_path_buf();
            std::thread::spawn(move || {
                let library = Library::new(root);
                for k in 0..8 {
                    let mut demo = common::demo(w * 100 + k, 8, 6, 30, 0, 12);
                    demo.info.step = (1 + k % 2).to_string();
                    let mut writer =
                        library.record(demo.info.clone(), demo.scene.clone(), &common::specs(&demo)).unwrap();
                    for s in &demo.arms[0].samples {
                        writer.push("left", s.clone()).unwrap();
                    }
                    writer.finish().unwrap();
                    // Each writer also lists, which rewrites the index, while the other writes.
                    let (entries, unreadable) = library.entries();
                    assert!(unreadable.is_empty());
                    assert!(entries.len() > k as usize);
                }
            })
        })
        .collect();
    for w in workers {
        w.join().unwrap();
    }
    let index: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("index.json")).unwrap()).unwrap();
    let (entries, _) = Library::new(dir.path()).entries();
    assert_eq!(entries.len(), 16);
    assert_eq!(index["entries"].as_array().unwrap().len(), 16);
    assert!(
        std::fs::read_dir(dir.path())
            .unwrap()
            .flatten()
            .all(|e| !e.file_name().to_string_lossy().starts_with(".index.json."))
    );
}

/// A copy of the demo file `from` in which the first message of `topic` is `replacement`
/// (written with the plain mcap crate, so every structure and CRC is valid).
fn with_message(from: &std::path::Path, to: &std::path::Path, topic: &str, replacement: &[u8]) {
    let bytes = std::fs::read(from).expect("reading the demo");
    let mut w = mcap::Writer::new(std::io::BufWriter::new(std::fs::File::create(to).expect("creating the copy")))
        .expect("a writer");
    let summary = mcap::Summary::read(&bytes).expect("a summary").expect("a summary");
    for index in &summary.metadata_indexes {
        w.write_metadata(&mcap::read::metadata(&bytes, index).expect("metadata")).expect("copying metadata");
    }
    let mut replaced = false;
    for message in mcap::MessageStream::new(&bytes).expect("messages") {
        let mut message = message.expect("a message");
        if message.channel.topic == topic && !replaced {
            message.data = std::borrow::Cow::Owned(replacement.to_vec());
            replaced = true;
        }
        w.write(&message).expect("copying a message");
    }
    w.finish().expect("finishing the copy");
}

#[test]
fn bad_values_in_a_well_formed_file_are_refused_at_read() {
    use foxglove::Encode;
    use foxglove::messages::{Pose, PoseInFrame, Quaternion, Vector3};
    let dir = tempfile::tempdir().unwrap();
    let demo = common::demo(8, 8, 6, 10, 0, 5);
    let good = common::write(&dir.path().join("demo-8.mcap"), &demo).unwrap();
    let bad = dir.path().join("bad").join("demo-8.mcap");
    std::fs::create_dir_all(bad.parent().unwrap()).unwrap();
    let nan_pose = PoseInFrame {
        timestamp: None,
        frame_id: "world".into(),
        pose: Some(Pose {
            position: Some(Vector3 { x: f64::NAN, y: 0.0, z: 0.0 }),
            orientation: Some(Quaternion { x: 0.0, y: 0.0, z: 0.0, w: 1.0 }),
        }),
    };
    let mut data = Vec::new();
    nan_pose.encode(&mut data).unwrap();
    with_message(&good, &bad, "/left/tool", &data);
    let err = read_demo(&bad).unwrap_err();
    assert!(err.to_string().contains("arms.left.samples[0].world_from_tool"), "{err}");
    with_message(
        &good,
        &bad.with_file_name("demo-8b.mcap"),
        "/right/state",
        br#"{"gripper_m": 0.08, "joints": [1.0]}"#,
    );
    let err = read_demo(&bad.with_file_name("demo-8b.mcap")).unwrap_err();
    assert!(err.to_string().contains("joints") && err.to_string().contains("1 values for 7 joint names"), "{err}");
    with_message(&good, &bad.with_file_name("demo-8c.mcap"), "/scene/image", b"\x08\x01");
    let err = read_demo(&bad.with_file_name("demo-8c.mcap")).unwrap_err();
    assert!(err.to_string().contains("/scene/image"), "{err}");
}

#[test]
fn a_writer_stopped_between_link_and_unlink_recovers_by_dropping_the_name() {
    let dir = tempfile::tempdir().unwrap();
    let demo = common::demo(9, 8, 6, 10, 0, 5);
    let path = common::write(&dir.path().join("demo-9.mcap"), &demo).unwrap();
    let before = std::fs::read(&path).unwrap();
    let partial = dir.path().join("demo-9.mcap.partial");
    std::fs::hard_link(&path, &partial).unwrap();
    let recovered = recover(&partial).unwrap();
    assert_eq!((recovered.path.as_path(), recovered.samples), (path.as_path(), 10));
    assert!(!partial.exists());
    assert_eq!(std::fs::read(&path).unwrap(), before);
}

#[test]
fn a_recording_amended_before_it_is_finished_reads_back_as_amended() {
    let dir = tempfile::tempdir().unwrap();
    let library = Library::new(dir.path());
    let demo = common::demo(7, 8, 6, 20, 0, 12);
    let mut w = library.record(demo.info.clone(), demo.scene.clone(), &common::specs(&demo)).unwrap();
    for s in &demo.arms[0].samples[..6] {
        w.push("left", s.clone()).unwrap();
    }
    // A task or step that cannot name a folder is refused and changes nothing.
    let err = library.amend(&mut w, "rope/overhand", "2", "").unwrap_err();
    assert!(err.to_string().contains("task"), "{err}");
    library.amend(&mut w, "rope-figure8", "3", "tucked under twice").unwrap();
    // The recording moved where the amended demo goes: cut short now, it recovers there.
    assert_eq!(w.partial_path(), dir.path().join("rope-figure8/3/demo-7.mcap.partial"));
    assert_eq!(library.partial_files(), [dir.path().join("rope-figure8/3/demo-7.mcap.partial")]);
    for s in &demo.arms[0].samples[6..] {
        w.push("left", s.clone()).unwrap();
    }
    let path = w.finish().unwrap();
    assert_eq!(path, dir.path().join("rope-figure8/3/demo-7.mcap"));
    let read = read_demo(&path).unwrap();
    assert_eq!((read.info.task.as_str(), read.info.step.as_str()), ("rope-figure8", "3"));
    assert_eq!(read.info.notes, "tucked under twice");
    assert_eq!((read.info.created_unix_ns, read.info.origin.as_deref()), (demo.info.created_unix_ns, Some("rope:1:7")));
    assert_eq!(read.arms[0].samples, demo.arms[0].samples);
    assert!(library.partial_files().is_empty());
    assert_eq!(library.find("demo-7").unwrap().info.task, "rope-figure8");
    // An amendment onto a place that holds the demo already is refused.
    let mut again = library.record(
        lfd_demos::DemoInfo { id: "demo-8".into(), ..demo.info.clone() },
        demo.scene.clone(),
        &common::specs(&demo),
    );
    let again = again.as_mut().unwrap();
    let finished = dir.path().join("rope-figure8/3/demo-8.mcap");
    std::fs::write(&finished, b"taken").unwrap();
    assert!(matches!(library.amend(again, "rope-figure8", "3", ""), Err(DemoError::Exists { .. })));
}

/// A scripted demo `demo-SEED` and a teleoperated one `demo-SEED+1` of the same task,
/// step and scene.
fn scripted_and_teleoperated(seed: u64) -> (lfd_demos::Demo, lfd_demos::Demo) {
    let scripted = common::demo(seed, 8, 6, 10, 0, 5);
    let id = format!("demo-{}", seed + 1);
    let teleop = lfd_demos::Demo {
        info: lfd_demos::DemoInfo { id, source: lfd_demos::Source::Teleop, ..scripted.info.clone() },
        ..scripted.clone()
    };
    (scripted, teleop)
}

#[test]
fn an_unfinished_scripted_recording_is_discarded_to_be_performed_again_and_no_other() {
    let dir = tempfile::tempdir().unwrap();
    let library = Library::new(dir.path());
    let (scripted, teleop) = scripted_and_teleoperated(11);
    let mut live = library.record(scripted.info.clone(), scripted.scene.clone(), &common::specs(&scripted)).unwrap();
    live.flush().unwrap();
    // Not from under a live writer.
    assert!(matches!(
        library.discard_unfinished_scripted(&scripted.info.task, &scripted.info.step, &scripted.info.id),
        Err(DemoError::Busy { .. })
    ));
    drop(live);
    let partial = library.partial_files();
    assert_eq!(partial.len(), 1);
    assert!(library.discard_unfinished_scripted(&scripted.info.task, &scripted.info.step, &scripted.info.id).unwrap());
    assert!(library.partial_files().is_empty());
    assert!(
        !library.discard_unfinished_scripted(&scripted.info.task, &scripted.info.step, &scripted.info.id).unwrap(),
        "nothing left to discard"
    );
    // It records anew at once.
    let again = library.record(scripted.info.clone(), scripted.scene.clone(), &common::specs(&scripted)).unwrap();
    assert_eq!(library.finished("demo-11"), None);
    let path = again.finish().unwrap();
    assert_eq!(library.finished("demo-11"), Some(path));
    // A teleoperated recording cut short is kept for `recover`.
    drop(library.record(teleop.info.clone(), teleop.scene.clone(), &common::specs(&teleop)).unwrap());
    assert!(!library.discard_unfinished_scripted(&teleop.info.task, &teleop.info.step, &teleop.info.id).unwrap());
    assert_eq!(library.partial_files().len(), 1);
}

#[test]
fn recovering_the_library_leaves_a_scripted_recording_cut_short_and_says_why() {
    let dir = tempfile::tempdir().unwrap();
    let library = Library::new(dir.path());
    let (scripted, teleop) = scripted_and_teleoperated(13);
    for demo in [&scripted, &teleop] {
        let mut w = library.record(demo.info.clone(), demo.scene.clone(), &common::specs(demo)).unwrap();
        for s in &demo.arms[0].samples {
            w.push("left", s.clone()).unwrap();
        }
        w.flush().unwrap();
    }
    let partial = dir.path().join("rope-overhand/1/demo-13.mcap.partial");
    let recording = std::fs::read(&partial).unwrap();
    let results = library.recover_all();
    assert_eq!(results.len(), 2);
    for (from, result) in &results {
        match result {
            Err(e @ DemoError::Unjudged { path }) => {
                assert_eq!((from, path), (&partial, &partial));
                assert!(e.to_string().contains("demo-13.mcap.partial"), "{e}");
            }
            Ok(r) => assert_eq!(
                (r.path.as_path(), r.samples),
                (dir.path().join("rope-overhand/1/demo-14.mcap").as_path(), 5)
            ),
            Err(e) => panic!("{}: {e}", from.display()),
        }
    }
    // Left as it was, for the scripted run to perform again.
    assert_eq!(std::fs::read(&partial).unwrap(), recording);
    assert_eq!(library.finished("demo-13"), None);
}

#[test]
fn a_recovery_stopped_before_it_removed_the_recording_ends_on_the_next_try() {
    let dir = tempfile::tempdir().unwrap();
    let demo = common::demo(15, 8, 6, 10, 0, 12);
    let mut w = DemoWriter::create(
        &dir.path().join("demo-15.mcap"),
        demo.info.clone(),
        demo.scene.clone(),
        &common::specs(&demo),
    )
    .unwrap();
    for s in &demo.arms[0].samples[..8] {
        w.push("left", s.clone()).unwrap();
    }
    w.mark(demo.arms[0].samples[3].time_ns, "reach").unwrap();
    drop(w);
    let partial = dir.path().join("demo-15.mcap.partial");
    let recording = std::fs::read(&partial).unwrap();
    let first = recover(&partial).unwrap();
    let recovered = std::fs::read(&first.path).unwrap();
    // As if killed between finishing the demo and removing the recording.
    std::fs::write(&partial, &recording).unwrap();
    let again = recover(&partial).unwrap();
    assert_eq!((again.path.as_path(), again.samples), (first.path.as_path(), 8));
    assert!(!partial.exists());
    assert_eq!(std::fs::read(&first.path).unwrap(), recovered);
    // A demo of that id that no recovery of this recording wrote (another start, fewer
    // samples, or the very samples finished by the recorder) is never taken for it: the
    // recording stays.
    let mut finished = read_demo(&first.path).unwrap();
    finished.info.notes.clone_from(&demo.info.notes);
    let mut later = finished.clone();
    later.info.created_unix_ns += 1;
    let mut shorter = finished.clone();
    shorter.arms[0].samples.truncate(7);
    for (k, other) in [finished, later, shorter].iter().enumerate() {
        let sub = dir.path().join(k.to_string());
        std::fs::create_dir(&sub).unwrap();
        let mut w = DemoWriter::create(
            &sub.join("demo-15.mcap"),
            other.info.clone(),
            other.scene.clone(),
            &common::specs(other),
        )
        .unwrap();
        for s in &other.arms[0].samples {
            w.push("left", s.clone()).unwrap();
        }
        for m in &other.marks {
            w.mark(m.time_ns, &m.label).unwrap();
        }
        w.finish().unwrap();
        std::fs::write(sub.join("demo-15.mcap.partial"), &recording).unwrap();
        let err = recover(&sub.join("demo-15.mcap.partial")).unwrap_err();
        assert!(matches!(err, DemoError::Exists { .. }), "{err}");
        assert_eq!(std::fs::read(sub.join("demo-15.mcap.partial")).unwrap(), recording);
    }
}

/// `bytes` of a finished demo with its metadata index's offset set to `offset`, and the
/// summary's CRC made to match.
fn with_metadata_offset(bytes: &[u8], offset: u64) -> Vec<u8> {
    let mut out = bytes.to_vec();
    // ... summary | footer: opcode, length, summary_start, summary_offset_start, crc | magic
    let footer_at = out.len() - 8 - 29;
    let u64_at = |b: &[u8], at: usize| u64::from_le_bytes(b[at..at + 8].try_into().expect("8 bytes"));
    let summary_start = u64_at(&out, footer_at + 9) as usize;
    let mut at = summary_start;
    while out[at] != mcap::records::op::METADATA_INDEX {
        at += 9 + u64_at(&out, at + 1) as usize;
        assert!(at < footer_at, "no metadata index in the summary");
    }
    out[at + 9..at + 17].copy_from_slice(&offset.to_le_bytes());
    let crc = crc32fast::hash(&out[summary_start..footer_at + 25]);
    out[footer_at + 25..footer_at + 29].copy_from_slice(&crc.to_le_bytes());
    out
}

#[test]
fn a_metadata_index_pointing_outside_the_data_section_is_reported_not_followed() {
    let dir = tempfile::tempdir().unwrap();
    let library = Library::new(dir.path());
    let demo = common::demo(16, 8, 6, 10, 0, 5);
    let path = library.record(demo.info.clone(), demo.scene.clone(), &common::specs(&demo)).unwrap().finish().unwrap();
    let bytes = std::fs::read(&path).unwrap();
    let summary_start = u64::from_le_bytes(bytes[bytes.len() - 28..bytes.len() - 20].try_into().unwrap());
    // An offset whose end overflows, one in the summary, one past the end of the file.
    for offset in [u64::MAX - 3, summary_start, bytes.len() as u64 + 100] {
        std::fs::write(&path, with_metadata_offset(&bytes, offset)).unwrap();
        let (entries, unreadable) = library.entries();
        assert!(entries.is_empty(), "offset {offset}");
        assert_eq!(unreadable.len(), 1, "offset {offset}");
        let err = &unreadable[0].error;
        assert!(matches!(err, DemoError::Corrupt { .. }), "offset {offset}: {err}");
        assert!(err.to_string().contains("demo-16.mcap") && err.to_string().contains("metadata index"), "{err}");
    }
}
