//! A generated scene's patches with their classes from ground truth: every point that
//! survives preprocessing, plus a share of the background preprocessing removed.

use std::collections::HashSet;

use anyhow::Result;
use lfd_appearance::dataset::Sample;
use lfd_appearance::labels::towel::{AROUND_M, FOLD_RADIUS_M, Material, Seen, WRINKLE_RADIUS_M, around};
use lfd_appearance::labels::{RopeClass, TowelClass, TowelMesh, TowelPlace, rope_class, towel_class};
use lfd_appearance::{Downsampled, Image, PixelPoints, Preprocess, patches};
use lfd_robot::scene::{Scene, Surface, Task, Truth};
use lfd_robot::sim::Table;
use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use crate::pipeline::perceive::table_crop;

/// The class names of `task`, by index.
#[must_use]
pub fn class_names(task: Task) -> Vec<String> {
    match task {
        Task::Rope => RopeClass::ALL.iter().map(|c| c.name().to_owned()).collect(),
        Task::Towel => TowelClass::ALL.iter().map(|c| c.name().to_owned()).collect(),
    }
}

/// The index of the background class of `task`.
fn background(task: Task) -> usize {
    match task {
        Task::Rope => RopeClass::Background as usize,
        Task::Towel => TowelClass::Background as usize,
    }
}

/// The patches of one scene with their samples: every point that survives
/// preprocessing and has a class, plus `background_ratio` background patches (from the
/// table preprocessing removed) per object patch, drawn with `seed`.
///
/// # Errors
/// Preprocessing errors (a cloud that does not fit its image).
pub fn label_scene(scene: &Scene, table: &Table, background_ratio: f64, seed: u64) -> Result<(Vec<Sample>, Vec<u8>)> {
    let c = &scene.cloud;
    let positions: Vec<[f64; 3]> = c.cloud.points.iter().map(|p| [p.x, p.y, p.z]).collect();
    let cloud = PixelPoints { positions: &positions, rgb: &c.cloud.rgb, pixels: &c.cloud.pixels };
    let k = &scene.frame.intrinsics;
    let crop = Some(table_crop(table));
    let kept = Preprocess { crop, ..Preprocess::default() }.run(cloud, k.width, k.height)?;
    let everything =
        Preprocess { crop, background: Vec::new(), ..Preprocess::default() }.run(cloud, k.width, k.height)?;
    let class_of = classifier(scene, &positions)?;
    // Each voxel's pixel and class; voxels in a margin between classes have none.
    let labelled = |d: &Downsampled| -> Vec<([u32; 2], usize)> {
        d.representative
            .iter()
            .zip(&d.points)
            .zip(&d.pixels)
            .filter_map(|((&r, &p), &px)| class_of(r, p).map(|class| (px, class)))
            .collect()
    };
    let background = background(scene.task);
    let mut chosen = labelled(&kept);
    let object = chosen.iter().filter(|(_, cl)| *cl != background).count();
    let kept_pixels: HashSet<[u32; 2]> = kept.pixels.iter().copied().collect();
    let mut removed: Vec<([u32; 2], usize)> =
        labelled(&everything).into_iter().filter(|(px, cl)| *cl == background && !kept_pixels.contains(px)).collect();
    removed.shuffle(&mut ChaCha8Rng::seed_from_u64(seed));
    removed.truncate((object as f64 * background_ratio).round() as usize);
    chosen.extend(removed);
    let image = Image::new(k.width, k.height, &scene.frame.rgb)?;
    let pixels: Vec<[u32; 2]> = chosen.iter().map(|(px, _)| *px).collect();
    let bytes = patches(&image, &pixels)?;
    let samples = chosen.into_iter().map(|(pixel, class)| Sample { seed, step: scene.step, class, pixel }).collect();
    Ok((samples, bytes))
}

/// The class of cloud point `representative` (standing for a voxel whose mean is the
/// given position), `None` where ambiguous.
type Classifier<'a> = Box<dyn Fn(usize, [f64; 3]) -> Option<usize> + 'a>;

fn classifier<'a>(scene: &'a Scene, positions: &'a [[f64; 3]]) -> Result<Classifier<'a>> {
    let c = &scene.cloud;
    Ok(match &scene.truth {
        Truth::Rope(truth) => {
            let crossings: Vec<[f64; 2]> =
                truth.configuration.crossings.iter().map(|x| [x.position[0], x.position[1]]).collect();
            // rope_s runs along the rope's capsules at their nominal length; so does this.
            let length = scene.rope.length_m();
            Box::new(move |r, position| {
                let on_rope = c.surface[r] == Surface::Rope;
                rope_class(on_rope.then_some(c.rope_s_m[r]), length, position, &crossings).map(|cl| cl as usize)
            })
        }
        Truth::Towel(truth) => {
            let mesh = TowelMesh::new(&truth.nodes, truth.nodes_per_side, truth.size_m)?;
            let view = TowelView::new(scene, mesh, positions);
            Box::new(move |r, _| towel_class(view.place(r).as_ref()).map(|cl| cl as usize))
        }
    })
}

/// A towel scene as the labeller sees it: where every towel pixel lies on the cloth.
struct TowelView<'a> {
    scene: &'a Scene,
    mesh: TowelMesh,
    /// Material coordinates of each cloud point on the towel.
    materials: Vec<Option<Material>>,
    /// The cloud point of each pixel, row-major.
    index: Vec<Option<usize>>,
}

impl<'a> TowelView<'a> {
    fn new(scene: &'a Scene, mesh: TowelMesh, positions: &[[f64; 3]]) -> Self {
        let c = &scene.cloud;
        let k = &scene.frame.intrinsics;
        let materials = positions
            .par_iter()
            .zip(&c.surface)
            .map(|(&p, &s)| (s == Surface::Towel).then(|| mesh.material(p)))
            .collect();
        let mut index = vec![None; (k.width * k.height) as usize];
        for (i, px) in c.cloud.pixels.iter().enumerate() {
            index[(px[1] * k.width + px[0]) as usize] = Some(i);
        }
        Self { scene, mesh, materials, index }
    }

    /// What pixel (u, v) shows; `None` outside the image.
    fn seen(&self, u: i64, v: i64) -> Option<Seen> {
        let k = &self.scene.frame.intrinsics;
        let (width, height) = (i64::from(k.width), i64::from(k.height));
        if !(0..width).contains(&u) || !(0..height).contains(&v) {
            return None;
        }
        let at = self.index[usize::try_from(v * width + u).ok()?];
        Some(at.and_then(|i| self.materials[i]).map_or(Seen::Background, Seen::Towel))
    }

    /// Where cloud point `i` lies on the cloth and what the camera sees around it;
    /// `None` off the towel.
    fn place(&self, i: usize) -> Option<TowelPlace> {
        let at = self.materials[i]?;
        let frame = &self.scene.frame;
        let px = self.scene.cloud.cloud.pixels[i];
        let depth = f64::from(frame.depth_m[(px[1] * frame.intrinsics.width + px[0]) as usize]);
        Some(TowelPlace {
            to_corner_m: self.mesh.to_corner_m(at),
            to_edge_m: self.mesh.to_edge_m(at),
            fold_deg: self.mesh.bend_deg(at, FOLD_RADIUS_M),
            wrinkle_deg: self.mesh.bend_deg(at, WRINKLE_RADIUS_M),
            around: around(px, frame.intrinsics.fx * AROUND_M / depth, at, |u, v| self.seen(u, v)),
        })
    }
}
