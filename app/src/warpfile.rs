//! `warp.json`: a fitted TPS (and its inverse, when bidirectional) as a file.
//!
//! `f(x) = linear · x + translation + sum_i coefficients_i * (-|x - control_points_i|)`.

use std::path::Path;

use anyhow::{Context, Result, bail, ensure};
use lfd_registration::{Registration, Tps};
use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

/// The file's only `type`.
const TYPE: &str = "tps3";

/// One map of the file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WarpFile {
    /// Always `"tps3"`.
    #[serde(rename = "type")]
    pub kind: String,
    /// Control points `x_i`.
    pub control_points: Vec<[f64; 3]>,
    /// Kernel coefficients `a_i`.
    pub coefficients: Vec<[f64; 3]>,
    /// Linear part, row-major.
    pub linear: [[f64; 3]; 3],
    /// Translation.
    pub translation: [f64; 3],
    /// `sum_d a_d^T K a_d` of this map, in the clouds' units.
    pub bending_cost: f64,
    /// RMS distance (clouds' units) between mapped points and their (soft) targets.
    pub residual: f64,
    /// Annealing iterations (0 for a fit to known correspondences).
    pub iterations: usize,
    /// The inverse map of a bidirectional registration.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub backward: Option<Box<WarpFile>>,
}

impl WarpFile {
    /// The file form of `tps`.
    pub fn new(tps: &Tps, residual: f64, iterations: usize, backward: Option<WarpFile>) -> Self {
        Self {
            kind: TYPE.to_owned(),
            control_points: tps.control_points.clone(),
            coefficients: tps.coefficients.clone(),
            linear: std::array::from_fn(|i| std::array::from_fn(|j| tps.linear[(i, j)])),
            translation: tps.translation.into(),
            bending_cost: tps.bending_cost(),
            residual,
            iterations,
            backward: backward.map(Box::new),
        }
    }

    /// Both maps of a registration, with their residuals.
    pub fn from_registration(reg: &Registration) -> Self {
        let backward = reg
            .backward
            .as_ref()
            .zip(reg.residual_backward_m)
            .map(|(g, residual)| Self::new(g, residual, reg.iterations, None));
        Self::new(&reg.forward, reg.residual_m, reg.iterations, backward)
    }

    /// The map, after checking the file's consistency.
    pub fn tps(&self) -> Result<Tps> {
        ensure!(self.kind == TYPE, "field type: expected \"{TYPE}\", found \"{}\"", self.kind);
        ensure!(
            self.control_points.len() == self.coefficients.len(),
            "fields control_points and coefficients: expected the same length, found {} and {}",
            self.control_points.len(),
            self.coefficients.len()
        );
        let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
        for (field, ok) in [
            ("control_points", self.control_points.iter().all(|p| finite(p))),
            ("coefficients", self.coefficients.iter().all(|p| finite(p))),
            ("linear", self.linear.iter().all(|r| finite(r))),
            ("translation", finite(&self.translation)),
        ] {
            if !ok {
                bail!("field {field}: expected finite numbers");
            }
        }
        Ok(Tps {
            control_points: self.control_points.clone(),
            coefficients: self.coefficients.clone(),
            linear: Matrix3::from_fn(|i, j| self.linear[i][j]),
            translation: Vector3::from(self.translation),
        })
    }

    /// Reads and checks a warp file.
    pub fn read(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).with_context(|| format!("reading warp {}", path.display()))?;
        let file: Self = serde_json::from_str(&text).with_context(|| format!("parsing warp {}", path.display()))?;
        file.tps().with_context(|| format!("warp {}", path.display()))?;
        if let Some(b) = &file.backward {
            b.tps().with_context(|| format!("warp {}: field backward", path.display()))?;
        }
        Ok(file)
    }

    /// The file's bytes.
    pub fn to_bytes(&self) -> Result<Vec<u8>> {
        Ok(serde_json::to_string_pretty(self)?.into_bytes())
    }

    /// Writes the file atomically.
    pub fn write(&self, path: &Path) -> Result<()> {
        crate::output::write_atomic(path, &self.to_bytes()?).with_context(|| format!("writing warp {}", path.display()))
    }
}
