//! The patch CNN: its size, a save/load round trip, bad model files, and a seeded
//! training run whose loss falls.

use lfd_appearance::PATCH;
use lfd_appearance::cnn::{PatchNet, TrainParams, accuracy, channel_stats, sidecar_path, train};
use rand::{Rng, SeedableRng};

/// Patches of noise, with (class 0) or without (class 1) a bright bar ending at the centre
/// (like a rope's end) in a random direction: a class that turning does not change.
fn patches_with_ends(count: usize, seed: u64) -> (Vec<u8>, Vec<i64>) {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let (mut bytes, mut labels) = (Vec::new(), Vec::new());
    for _ in 0..count {
        let class = rng.random_range(0..2);
        let angle: f64 = rng.random_range(0.0..std::f64::consts::TAU);
        for y in 0..PATCH {
            for x in 0..PATCH {
                let (dx, dy) = (x as f64 - 32.0, y as f64 - 32.0);
                let along = dx * angle.cos() + dy * angle.sin();
                let across = -dx * angle.sin() + dy * angle.cos();
                let on = class == 0 && along > 0.0 && across.abs() < 4.0;
                let v: u8 = if on { rng.random_range(200..=255) } else { rng.random_range(0..80) };
                bytes.extend_from_slice(&[v, v / 2, 30]);
            }
        }
        labels.push(class);
    }
    (bytes, labels)
}

fn classes(n: usize) -> Vec<String> {
    (0..n).map(|k| format!("class {k}")).collect()
}

#[test]
fn the_paper_cnn_has_the_expected_size() {
    let model = PatchNet::new(classes(4), [0.5; 3], [0.25; 3], 0);
    // conv1 23,296 + conv2 51,232 + fc6 131,328 + fc7 65,792 + fc8 1,028.
    assert_eq!(model.parameter_count(), 272_676);
}

#[test]
fn save_and_load_give_identical_outputs_and_bad_files_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("model.safetensors");
    let model = PatchNet::new(classes(3), [0.4, 0.5, 0.6], [0.2, 0.25, 0.3], 7);
    let (patches, _) = patches_with_ends(20, 1);
    let before = model.probabilities(&patches, 20).unwrap();
    model.save(&path).unwrap();
    let loaded = PatchNet::load(&path).unwrap();
    assert_eq!(loaded.info, model.info);
    assert_eq!(loaded.probabilities(&patches, 20).unwrap(), before);
    // A sidecar claiming another class count does not match the weights.
    let mut info: serde_json::Value = serde_json::from_slice(&std::fs::read(sidecar_path(&path)).unwrap()).unwrap();
    info["classes"] = serde_json::json!(["a", "b", "c", "d", "e"]);
    std::fs::write(sidecar_path(&path), serde_json::to_vec(&info).unwrap()).unwrap();
    let err = PatchNet::load(&path).unwrap_err();
    assert!(err.to_string().contains("model.safetensors") && err.to_string().contains("weights"), "{err}");
    // A corrupted weights file and a missing one.
    model.save(&path).unwrap();
    let mut bytes = std::fs::read(&path).unwrap();
    bytes.truncate(bytes.len() / 2);
    std::fs::write(&path, bytes).unwrap();
    assert!(PatchNet::load(&path).unwrap_err().to_string().contains("model.safetensors"));
    assert!(PatchNet::load(&dir.path().join("absent.safetensors")).is_err());
    assert!(model.probabilities(&patches[..100], 20).is_err());
    // Saved under any name, a model loads back; a tensor of another type or shape is
    // refused by name instead of converted or broadcast.
    let other = dir.path().join("model.weights");
    model.save(&other).unwrap();
    assert_eq!(PatchNet::load(&other).unwrap().probabilities(&patches, 20).unwrap(), before);
    for (tensor, changed, words) in [
        ("fc8.bias", tch::Tensor::to_kind as fn(&tch::Tensor, tch::Kind) -> tch::Tensor, "Double"),
        ("fc8.weight", |t: &tch::Tensor, _| t.narrow(0, 0, 1), "[1, 256]"),
    ] {
        model.save(&other).unwrap();
        let tensors: Vec<(String, tch::Tensor)> = tch::Tensor::read_safetensors(&other)
            .unwrap()
            .into_iter()
            .map(|(name, t)| if name == tensor { (name, changed(&t, tch::Kind::Double)) } else { (name, t) })
            .collect();
        tch::Tensor::write_safetensors(&tensors, &other).unwrap();
        let err = PatchNet::load(&other).unwrap_err().to_string();
        assert!(err.contains(&format!("tensor `{tensor}`")) && err.contains(words), "{err}");
    }
}

#[test]
fn seeded_training_lowers_the_loss_and_learns() {
    let (train_x, train_y) = patches_with_ends(256, 2);
    let (valid_x, valid_y) = patches_with_ends(64, 3);
    let (mean, std) = channel_stats(&train_x);
    let mut model = PatchNet::new(classes(2), mean, std, 0);
    let chance = accuracy(&model, &valid_x, &valid_y).unwrap();
    let params = TrainParams { epochs: 4, batch: 32, learning_rate: 1e-3, final_learning_rate: 1e-4, seed: 0 };
    let history = train(&mut model, (&train_x, &train_y), (&valid_x, &valid_y), &params, |_, _| {}).unwrap();
    assert_eq!(history.len(), 4);
    assert!(history[3].loss < history[0].loss, "{history:?}");
    let learnt = accuracy(&model, &valid_x, &valid_y).unwrap();
    assert!(learnt > 0.9 && learnt >= chance, "accuracy {learnt} (untrained {chance})");
}

#[test]
fn the_learning_rate_falls_along_half_a_cosine() {
    let params = TrainParams { epochs: 10, learning_rate: 1e-3, final_learning_rate: 1e-5, ..TrainParams::default() };
    let rates: Vec<f64> = (0..10).map(|e| params.learning_rate_at(e)).collect();
    assert!((rates[0] - 1e-3).abs() < 1e-12, "{rates:?}");
    assert!((rates[5] - f64::midpoint(1e-3, 1e-5)).abs() < 1e-12, "halfway, half way down: {rates:?}");
    assert!(rates.windows(2).all(|w| w[1] < w[0]), "{rates:?}");
    assert!(rates[9] > 1e-5 && rates[9] < 4e-5, "{rates:?}");
    let constant = TrainParams { final_learning_rate: 1e-3, ..params };
    assert!((0..10).all(|e| (constant.learning_rate_at(e) - 1e-3).abs() < 1e-15));
}
