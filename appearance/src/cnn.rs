//! The patch classifier: the paper's CNN (3) of Tables I-II, in tch (libtorch).
//!
//! conv1 64 filters 11x11 stride 4 (64x64 -> 14x14), ReLU; conv2 32 filters 5x5
//! (-> 10x10), ReLU; max-pool 3x3 stride 2 (-> 4x4); fc6 256, fc7 256 (ReLU, dropout 0.5
//! in training); fc8 one output per class. No padding and no pool after conv1. With 4
//! classes it has 272,676 parameters.
//!
//! A model is two files: the weights as safetensors, and a JSON sidecar beside it
//! (`<model>.json`) with the classes, the input normalisation and how it was trained.

// libtorch sizes tensors in i64; the counts cast here are patch and class counts, far
// below 2^63.
#![allow(clippy::cast_possible_wrap)]

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use tch::nn::{self, ModuleT, OptimizerConfig};
use tch::{Device, Kind, Tensor};

use crate::error::AppearanceError;
use crate::patch::PATCH;

/// What a model is, beside its weights.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModelInfo {
    /// Architecture name.
    pub architecture: String,
    /// Class names, in output order.
    pub classes: Vec<String>,
    /// Per-channel mean of the training patches (RGB in 0..1).
    pub mean: [f32; 3],
    /// Per-channel standard deviation.
    pub std: [f32; 3],
    /// How it was trained (free-form: data, epochs, accuracy).
    pub training: serde_json::Value,
}

/// The network's layers.
#[derive(Debug)]
struct Net {
    conv1: nn::Conv2D,
    conv2: nn::Conv2D,
    fc6: nn::Linear,
    fc7: nn::Linear,
    fc8: nn::Linear,
}

impl Net {
    fn new(p: &nn::Path, classes: i64) -> Self {
        let stride4 = nn::ConvConfig { stride: 4, ..nn::ConvConfig::default() };
        Self {
            conv1: nn::conv2d(p / "conv1", 3, 64, 11, stride4),
            conv2: nn::conv2d(p / "conv2", 64, 32, 5, nn::ConvConfig::default()),
            fc6: nn::linear(p / "fc6", 32 * 4 * 4, 256, nn::LinearConfig::default()),
            fc7: nn::linear(p / "fc7", 256, 256, nn::LinearConfig::default()),
            fc8: nn::linear(p / "fc8", 256, classes, nn::LinearConfig::default()),
        }
    }
}

impl ModuleT for Net {
    fn forward_t(&self, x: &Tensor, train: bool) -> Tensor {
        x.apply(&self.conv1)
            .relu()
            .apply(&self.conv2)
            .relu()
            .max_pool2d([3, 3], [2, 2], [0, 0], [1, 1], false)
            .flatten(1, -1)
            .apply(&self.fc6)
            .relu()
            .dropout(0.5, train)
            .apply(&self.fc7)
            .relu()
            .dropout(0.5, train)
            .apply(&self.fc8)
    }
}

/// The convolutions' weights reordered once into oneDNN's blocked layout, for inference
/// (what `torch.jit.optimize_for_inference` does to a frozen model): the activations stay
/// in that layout from the input to the pool, and no weight is reordered per batch.
struct Packed {
    conv1: (Tensor, Tensor),
    conv2: (Tensor, Tensor),
}

impl Net {
    /// The packed convolutions, or `None` when this libtorch has no oneDNN.
    fn packed(&self) -> Option<Packed> {
        if !tch::utils::has_mkldnn() {
            return None;
        }
        let pack = |conv: &nn::Conv2D, stride: i64| {
            let weight =
                conv.ws.to_mkldnn().mkldnn_reorder_conv2d_weight([0, 0], [stride, stride], [1, 1], 1, None::<&[i64]>);
            let bias = conv
                .bs
                .as_ref()
                .map_or_else(|| Tensor::zeros([conv.ws.size()[0]], (Kind::Float, Device::Cpu)), Tensor::shallow_clone);
            (weight, bias.to_mkldnn())
        };
        Some(Packed { conv1: pack(&self.conv1, 4), conv2: pack(&self.conv2, 1) })
    }

    /// Inference through the packed convolutions: the same function as `forward_t(x,
    /// false)`.
    fn infer(&self, packed: &Packed, x: &Tensor) -> Tensor {
        let conv = |x: &Tensor, (w, b): &(Tensor, Tensor), stride: i64| {
            x.mkldnn_convolution(w, Some(b), [0, 0], [stride, stride], [1, 1], 1).relu_()
        };
        let features = conv(&conv(&x.to_mkldnn(), &packed.conv1, 4), &packed.conv2, 1)
            .max_pool2d([3, 3], [2, 2], [0, 0], [1, 1], false)
            .to_dense(Kind::Float, false)
            .flatten(1, -1);
        features.apply(&self.fc6).relu().apply(&self.fc7).relu().apply(&self.fc8)
    }
}

/// How inference runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Engine {
    /// libtorch's layers as trained, weights in their stored layout.
    Plain,
    /// The convolutions' weights packed for oneDNN once per call (the default).
    Packed,
}

/// A patch classifier with its weights.
#[derive(Debug)]
pub struct PatchNet {
    vs: nn::VarStore,
    net: Net,
    /// What it is.
    pub info: ModelInfo,
}

/// The architecture's name in sidecars.
pub const ARCHITECTURE: &str = "huang2015-cnn3";

impl PatchNet {
    /// A freshly initialised network for `classes` (seeded for repeatable training).
    #[must_use]
    pub fn new(classes: Vec<String>, mean: [f32; 3], std: [f32; 3], seed: i64) -> Self {
        tch::manual_seed(seed);
        let vs = nn::VarStore::new(Device::Cpu);
        let net = Net::new(&vs.root(), classes.len() as i64);
        Self {
            vs,
            net,
            info: ModelInfo {
                architecture: ARCHITECTURE.into(),
                classes,
                mean,
                std,
                training: serde_json::Value::Null,
            },
        }
    }

    /// Number of trainable parameters.
    #[must_use]
    pub fn parameter_count(&self) -> i64 {
        self.vs.trainable_variables().iter().map(Tensor::numel).sum::<usize>() as i64
    }

    /// The normalised NCHW float tensor of `count` patches (row-major RGB bytes): each
    /// byte `b` of channel `c` becomes `(b / 255 - mean_c) / std_c`, looked up, in one
    /// pass.
    pub fn input(&self, patches: &[u8], count: usize) -> Tensor {
        use rayon::prelude::*;
        let table: [[f32; 256]; 3] = std::array::from_fn(|c| {
            std::array::from_fn(|b| {
                (f32::from(u8::try_from(b).unwrap_or(u8::MAX)) / 255.0 - self.info.mean[c]) / self.info.std[c]
            })
        });
        let pixels = PATCH * PATCH;
        let mut values = vec![0.0f32; count * 3 * pixels];
        values.par_chunks_exact_mut(3 * pixels).zip(patches.par_chunks_exact(3 * pixels)).for_each(|(out, patch)| {
            for (p, rgb) in patch.chunks_exact(3).enumerate() {
                for c in 0..3 {
                    out[c * pixels + p] = table[c][usize::from(rgb[c])];
                }
            }
        });
        Tensor::from_slice(&values).view([count as i64, 3, PATCH as i64, PATCH as i64])
    }

    /// Class probabilities of `count` patches, row-major `count × classes`, computed in
    /// batches of 256, through convolutions packed for oneDNN when libtorch has it.
    ///
    /// # Errors
    /// [`AppearanceError::Length`] when `patches` is not `count` patches,
    /// [`AppearanceError::Inference`] when libtorch cannot hand the probabilities back.
    pub fn probabilities(&self, patches: &[u8], count: usize) -> Result<Vec<f32>, AppearanceError> {
        self.probabilities_by(Engine::Packed, patches, count)
    }

    /// [`PatchNet::probabilities`] computed by `engine` (`Packed` falls back to `Plain`
    /// without oneDNN); `lfd bench appearance` compares the two.
    ///
    /// # Errors
    /// As [`PatchNet::probabilities`].
    pub fn probabilities_by(&self, engine: Engine, patches: &[u8], count: usize) -> Result<Vec<f32>, AppearanceError> {
        let per = PATCH * PATCH * 3;
        if patches.len() != count * per {
            return Err(AppearanceError::Length { what: "patch bytes", expected: count * per, got: patches.len() });
        }
        let _guard = tch::no_grad_guard();
        let packed = match engine {
            Engine::Packed => self.net.packed(),
            Engine::Plain => None,
        };
        let mut out = Vec::with_capacity(count * self.info.classes.len());
        for start in (0..count).step_by(256) {
            let n = 256.min(count - start);
            let x = self.input(&patches[start * per..(start + n) * per], n);
            let logits = match &packed {
                Some(packed) => self.net.infer(packed, &x),
                None => self.net.forward_t(&x, false),
            };
            let p = logits.softmax(-1, Kind::Float).flatten(0, -1);
            out.extend(values(&p, format_args!("class probabilities of patches {start}..{}", start + n))?);
        }
        Ok(out)
    }

    /// Logits in training mode (dropout on) for a normalised batch.
    fn train_logits(&self, x: &Tensor) -> Tensor {
        self.net.forward_t(x, true)
    }

    /// Saves the weights (safetensors) and the sidecar `<path>.json`.
    ///
    /// # Errors
    /// [`AppearanceError::Model`] when a file cannot be written. A save that fails or is
    /// interrupted after removing the sidecar of a model already at `path` leaves weights
    /// without a sidecar, which [`PatchNet::load`] refuses.
    pub fn save(&self, path: &Path) -> Result<(), AppearanceError> {
        let model_error = |e: String| AppearanceError::Model { path: path.to_path_buf(), message: e };
        // Both files go to temporary names first. The old sidecar is moved aside before the
        // weights are replaced (and back when they cannot be), and the new one is renamed
        // in last: no failure leaves a model other than the old or the new, and a crash
        // between the renames leaves weights without a sidecar, never with another's.
        let temporary = |p: &Path, what: &str| {
            let mut name = p.as_os_str().to_os_string();
            name.push(format!(".{}.{what}", std::process::id()));
            PathBuf::from(name)
        };
        let old = sidecar_path(path);
        let (weights, sidecar, aside) =
            (temporary(path, "partial.safetensors"), temporary(&old, "partial.safetensors"), temporary(&old, "old"));
        let result = (|| {
            self.vs.save(&weights).map_err(|e| model_error(e.to_string()))?;
            let text = serde_json::to_vec_pretty(&self.info).map_err(|e| model_error(e.to_string()))?;
            std::fs::write(&sidecar, text).map_err(|e| model_error(format!("writing the sidecar: {e}")))?;
            let moved_aside = match std::fs::rename(&old, &aside) {
                Ok(()) => true,
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => false,
                Err(e) => return Err(model_error(format!("moving the old sidecar aside: {e}"))),
            };
            if let Err(e) = std::fs::rename(&weights, path) {
                if moved_aside {
                    let _ = std::fs::rename(&aside, &old);
                }
                return Err(model_error(format!("renaming the weights: {e}")));
            }
            std::fs::rename(&sidecar, &old).map_err(|e| model_error(format!("renaming the sidecar: {e}")))?;
            if moved_aside {
                let _ = std::fs::remove_file(&aside);
            }
            Ok(())
        })();
        if result.is_err() {
            let _ = std::fs::remove_file(&weights);
            let _ = std::fs::remove_file(&sidecar);
        }
        result
    }

    /// Loads a model saved by [`PatchNet::save`].
    ///
    /// # Errors
    /// [`AppearanceError::Model`] for a missing, corrupted or mismatched file (another
    /// architecture, a sidecar `mean` that is not finite or a `std` that is not positive
    /// and finite, weights for another class count than the sidecar's, or a tensor of
    /// another type or shape), naming the entry or tensor.
    pub fn load(path: &Path) -> Result<Self, AppearanceError> {
        let model_error = |e: String| AppearanceError::Model { path: path.to_path_buf(), message: e };
        let sidecar = sidecar_path(path);
        let text = std::fs::read(&sidecar)
            .map_err(|e| model_error(format!("reading its sidecar {}: {e}", sidecar.display())))?;
        let info: ModelInfo =
            serde_json::from_slice(&text).map_err(|e| model_error(format!("sidecar {}: {e}", sidecar.display())))?;
        if info.architecture != ARCHITECTURE || info.classes.is_empty() {
            return Err(model_error(format!(
                "sidecar: architecture `{}` with {} classes; {ARCHITECTURE} expected",
                info.architecture,
                info.classes.len()
            )));
        }
        // The input normalisation divides by `std`: anything but a positive finite one, or
        // a mean that is not finite, would turn every probability into NaN. (A number
        // beyond an `f32` reads as infinite, or is refused as out of range, depending on
        // the JSON reader's features.)
        if let Some((i, m)) = info.mean.iter().enumerate().find(|(_, m)| !m.is_finite()) {
            return Err(model_error(format!("sidecar: mean[{i}] = {m}; a finite number expected")));
        }
        if let Some((i, s)) = info.std.iter().enumerate().find(|(_, s)| !(s.is_finite() && **s > 0.0)) {
            return Err(model_error(format!("sidecar: std[{i}] = {s}; a positive finite number expected")));
        }
        let mut model = Self::new(info.classes.clone(), info.mean, info.std, 0);
        model.info = info;
        // Read as safetensors whatever the file is called, and each tensor checked
        // against the network's own before it is copied in: another type or shape would
        // otherwise be converted or broadcast silently.
        let stored: std::collections::HashMap<String, Tensor> = Tensor::read_safetensors(path)
            .map_err(|e| model_error(format!("weights (safetensors expected): {e}")))?
            .into_iter()
            .collect();
        for (name, mut var) in model.vs.variables() {
            let t = stored.get(&name).ok_or_else(|| model_error(format!("weights: no tensor `{name}`")))?;
            if t.kind() != var.kind() || t.size() != var.size() {
                return Err(model_error(format!(
                    "weights: tensor `{name}` is {:?} {:?}, {:?} {:?} expected",
                    t.kind(),
                    t.size(),
                    var.kind(),
                    var.size()
                )));
            }
            tch::no_grad(|| var.f_copy_(t)).map_err(|e| model_error(format!("weights: tensor `{name}`: {e}")))?;
        }
        Ok(model)
    }
}

/// The values of the one-dimensional `tensor`, or [`AppearanceError::Inference`] naming
/// `what` when libtorch cannot copy them out.
fn values(tensor: &Tensor, what: std::fmt::Arguments<'_>) -> Result<Vec<f32>, AppearanceError> {
    Vec::<f32>::try_from(tensor).map_err(|e| AppearanceError::Inference { message: format!("{what}: {e}") })
}

/// `<model>.json` beside the weights.
#[must_use]
pub fn sidecar_path(path: &Path) -> PathBuf {
    let mut name = path.as_os_str().to_os_string();
    name.push(".json");
    PathBuf::from(name)
}

/// Training settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrainParams {
    /// Passes over the training set.
    pub epochs: usize,
    /// Patches per step.
    pub batch: usize,
    /// Adam learning rate of the first epoch.
    pub learning_rate: f64,
    /// The learning rate the last epoch approaches: it falls from `learning_rate` along
    /// half a cosine (SGDR without restarts); equal to `learning_rate` (the default), it
    /// stays.
    pub final_learning_rate: f64,
    /// Seed of initialisation, shuffling and augmentation.
    pub seed: i64,
}

impl Default for TrainParams {
    fn default() -> Self {
        Self { epochs: 15, batch: 128, learning_rate: 1e-3, final_learning_rate: 1e-3, seed: 0 }
    }
}

impl TrainParams {
    /// The learning rate of `epoch` (from 0): cosine annealing from `learning_rate`
    /// towards `final_learning_rate`.
    #[must_use]
    pub fn learning_rate_at(&self, epoch: usize) -> f64 {
        let progress = epoch as f64 / self.epochs.max(1) as f64;
        self.final_learning_rate
            + 0.5 * (self.learning_rate - self.final_learning_rate) * (1.0 + (std::f64::consts::PI * progress).cos())
    }
}

/// One epoch's figures.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Epoch {
    /// Mean training loss.
    pub loss: f64,
    /// Validation accuracy.
    pub accuracy: f64,
}

/// Per-channel mean and standard deviation of patches (RGB, 0..1).
#[must_use]
pub fn channel_stats(patches: &[u8]) -> ([f32; 3], [f32; 3]) {
    let mut sum = [0.0f64; 3];
    let mut sq = [0.0f64; 3];
    for px in patches.chunks_exact(3) {
        for k in 0..3 {
            let v = f64::from(px[k]) / 255.0;
            sum[k] += v;
            sq[k] += v * v;
        }
    }
    let n = (patches.len() / 3).max(1) as f64;
    let mean = sum.map(|s| s / n);
    let std: [f64; 3] = std::array::from_fn(|k| (sq[k] / n - mean[k] * mean[k]).max(1e-6).sqrt());
    (mean.map(|m| m as f32), std.map(|s| s as f32))
}

/// Trains `model` on `train` patches with `labels`, checking `valid` after each epoch,
/// and keeps the weights of the best epoch. Augments with flips and quarter turns (patch
/// classes do not depend on orientation). `progress` sees each epoch.
///
/// # Errors
/// [`AppearanceError::Length`] when patches and labels disagree.
pub fn train(
    model: &mut PatchNet,
    train: (&[u8], &[i64]),
    valid: (&[u8], &[i64]),
    params: &TrainParams,
    mut progress: impl FnMut(usize, Epoch),
) -> Result<Vec<Epoch>, AppearanceError> {
    let per = PATCH * PATCH * 3;
    for (what, (bytes, labels)) in [("training patches", train), ("validation patches", valid)] {
        if bytes.len() != labels.len() * per {
            return Err(AppearanceError::Length { what, expected: labels.len() * per, got: bytes.len() });
        }
    }
    tch::manual_seed(params.seed);
    let mut optimizer = nn::Adam::default()
        .build(&model.vs, params.learning_rate)
        .map_err(|e| AppearanceError::Model { path: PathBuf::new(), message: e.to_string() })?;
    let x_all = model.input(train.0, train.1.len());
    let y_all = Tensor::from_slice(train.1);
    let mut best: Option<(f64, Vec<(String, Tensor)>)> = None;
    let mut history = Vec::new();
    for epoch in 0..params.epochs {
        optimizer.set_lr(params.learning_rate_at(epoch));
        let order = Tensor::randperm(train.1.len() as i64, (Kind::Int64, Device::Cpu));
        let (mut total, mut batches) = (0.0, 0);
        for start in (0..train.1.len()).step_by(params.batch) {
            let n = params.batch.min(train.1.len() - start) as i64;
            let idx = order.narrow(0, start as i64, n);
            let mut x = x_all.index_select(0, &idx);
            let y = y_all.index_select(0, &idx);
            // Random quarter turn and flip, one per batch.
            let turns = Tensor::randint(4, [1], (Kind::Int64, Device::Cpu)).int64_value(&[0]);
            x = x.rot90(turns, [2, 3]);
            if Tensor::randint(2, [1], (Kind::Int64, Device::Cpu)).int64_value(&[0]) == 1 {
                x = x.flip([3]);
            }
            let loss = model.train_logits(&x).cross_entropy_for_logits(&y);
            optimizer.backward_step(&loss);
            total += loss.double_value(&[]);
            batches += 1;
        }
        let accuracy = accuracy(model, valid.0, valid.1)?;
        let e = Epoch { loss: total / f64::from(batches.max(1)), accuracy };
        progress(epoch, e);
        history.push(e);
        if best.as_ref().is_none_or(|(a, _)| accuracy > *a) {
            let snapshot = model.vs.variables().into_iter().map(|(k, v)| (k, v.detach().copy())).collect();
            best = Some((accuracy, snapshot));
        }
    }
    if let Some((_, weights)) = best {
        let _guard = tch::no_grad_guard();
        let mut variables = model.vs.variables();
        for (name, value) in weights {
            if let Some(v) = variables.get_mut(&name) {
                v.copy_(&value);
            }
        }
    }
    Ok(history)
}

/// The fraction of `labels` the model's most probable class matches.
///
/// # Errors
/// As [`PatchNet::probabilities`].
pub fn accuracy(model: &PatchNet, patches: &[u8], labels: &[i64]) -> Result<f64, AppearanceError> {
    let k = model.info.classes.len();
    let p = model.probabilities(patches, labels.len())?;
    let right = labels.iter().enumerate().filter(|&(i, &y)| argmax(&p[i * k..(i + 1) * k]) == y as usize).count();
    Ok(right as f64 / labels.len().max(1) as f64)
}

/// Index of the largest value.
#[must_use]
pub fn argmax(values: &[f32]) -> usize {
    values.iter().enumerate().max_by(|a, b| a.1.total_cmp(b.1)).map_or(0, |(i, _)| i)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_input_is_the_normalised_nchw_tensor() {
        let model = PatchNet::new(["a", "b"].map(String::from).into(), [0.2, 0.5, 0.7], [0.1, 0.3, 0.2], 0);
        let count = 3;
        let bytes: Vec<u8> = (0..count * PATCH * PATCH * 3).map(|i| u8::try_from(i * 37 % 256).unwrap_or(0)).collect();
        let reference = (Tensor::from_slice(&bytes)
            .view([count as i64, PATCH as i64, PATCH as i64, 3])
            .permute([0, 3, 1, 2])
            .to_kind(Kind::Float)
            / 255.0
            - Tensor::from_slice(&model.info.mean).view([1, 3, 1, 1]))
            / Tensor::from_slice(&model.info.std).view([1, 3, 1, 1]);
        let input = model.input(&bytes, count);
        assert_eq!(input.size(), [3, 3, 64, 64]);
        let largest = (input - reference).abs().max().double_value(&[]);
        assert!(largest < 1e-6, "largest difference {largest}");
    }

    #[test]
    fn a_tensor_that_cannot_be_read_back_is_an_error_naming_it() {
        let err = values(&Tensor::zeros([2, 3], (Kind::Float, Device::Cpu)), format_args!("patches 0..2")).unwrap_err();
        assert!(matches!(err, AppearanceError::Inference { .. }), "{err}");
        assert!(err.to_string().contains("patches 0..2") && err.to_string().contains("2 dimensions"), "{err}");
        assert_eq!(values(&Tensor::from_slice(&[0.25f32, 0.75]), format_args!("p")).unwrap(), [0.25, 0.75]);
    }

    #[test]
    fn a_sidecar_normalisation_that_would_give_nan_is_refused_by_entry() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("model.safetensors");
        PatchNet::new(["a", "b"].map(String::from).into(), [0.5; 3], [0.25; 3], 0).save(&path).unwrap();
        let sidecar: serde_json::Value = serde_json::from_slice(&std::fs::read(sidecar_path(&path)).unwrap()).unwrap();
        for (field, index, value, expected) in [
            ("std", 1, 0.0_f64, "std[1] = 0; a positive finite number expected"),
            ("std", 2, -0.25, "std[2] = -0.25; a positive finite number expected"),
            ("std", 0, 1e39, "std[0] = inf; a positive finite number expected"),
            ("mean", 2, -1e39, "mean[2] = -inf; a finite number expected"),
        ] {
            let mut changed = sidecar.clone();
            changed[field][index] = serde_json::json!(value);
            std::fs::write(sidecar_path(&path), serde_json::to_vec(&changed).unwrap()).unwrap();
            let err = PatchNet::load(&path).unwrap_err().to_string();
            // Beyond an f32, the JSON reader may refuse the number itself.
            let beyond_f32 = value.abs() > f64::from(f32::MAX);
            let refused = err.contains(expected) || (beyond_f32 && err.contains("number out of range"));
            assert!(err.contains("model.safetensors") && refused, "{field}[{index}]: {err}");
        }
    }

    #[test]
    fn a_save_that_fails_over_a_model_leaves_the_old_one_as_it_was() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("model.safetensors");
        // A directory in the weights' place makes their rename fail after both files are
        // written and the old sidecar is moved aside.
        std::fs::create_dir(&path).unwrap();
        std::fs::write(path.join("keep"), b"x").unwrap();
        std::fs::write(sidecar_path(&path), b"{}").unwrap();
        let model = PatchNet::new(["a", "b"].map(String::from).into(), [0.5; 3], [0.25; 3], 0);
        let err = model.save(&path).unwrap_err().to_string();
        assert!(err.contains("renaming the weights"), "{err}");
        assert_eq!(std::fs::read(sidecar_path(&path)).unwrap(), b"{}", "the old sidecar is back");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 2, "temporary files left behind");
        // Saved where nothing is in the way, the new model replaces the old whole.
        std::fs::remove_dir_all(&path).unwrap();
        model.save(&path).unwrap();
        assert_eq!(PatchNet::load(&path).unwrap().info.classes, model.info.classes);
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 2, "temporary files left behind");
    }

    #[test]
    fn packed_inference_computes_what_the_network_does() {
        let model = PatchNet::new(["a", "b", "c"].map(String::from).into(), [0.5; 3], [0.25; 3], 3);
        let Some(packed) = model.net.packed() else {
            panic!("this libtorch has no oneDNN: inference would fall back to the plain network");
        };
        tch::manual_seed(4);
        let x = Tensor::randn([37, 3, 64, 64], (Kind::Float, Device::Cpu));
        let _guard = tch::no_grad_guard();
        let plain = model.net.forward_t(&x, false);
        let fast = model.net.infer(&packed, &x);
        assert_eq!(fast.size(), [37, 3]);
        let largest = (plain - fast).abs().max().double_value(&[]);
        assert!(largest < 1e-4, "largest difference {largest}");
    }
}
