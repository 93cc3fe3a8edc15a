//! The towel's ten classes (paper section IV), derived from the simulated cloth: where a
//! point lies on the cloth (corner, edge, interior), how sharply the cloth bends around it
//! (fold, wrinkle), and what the camera sees beyond it (the table or another part of the
//! towel).

use crate::AppearanceError;

/// The towel's classes, in the order of the CNN's outputs (the paper's order).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TowelClass {
    /// A corner with the table beyond it.
    CornerAgainstBackground = 0,
    /// A corner lying on the towel.
    CornerAgainstTowel = 1,
    /// A corner with both the table and the towel beyond it.
    CornerAgainstBackgroundAndTowel = 2,
    /// An edge with the table beyond it.
    EdgeAgainstBackground = 3,
    /// An edge lying on the towel.
    EdgeAgainstTowel = 4,
    /// A fold (the cloth turning over) with the table beyond it.
    FoldAgainstBackground = 5,
    /// A fold with the towel beyond it.
    FoldAgainstInterior = 6,
    /// Interior where the cloth lies flat.
    FlatInterior = 7,
    /// Interior where the cloth is wrinkled.
    WrinkledInterior = 8,
    /// Not on the towel.
    Background = 9,
}

impl TowelClass {
    /// All classes, by index.
    pub const ALL: [TowelClass; 10] = [
        TowelClass::CornerAgainstBackground,
        TowelClass::CornerAgainstTowel,
        TowelClass::CornerAgainstBackgroundAndTowel,
        TowelClass::EdgeAgainstBackground,
        TowelClass::EdgeAgainstTowel,
        TowelClass::FoldAgainstBackground,
        TowelClass::FoldAgainstInterior,
        TowelClass::FlatInterior,
        TowelClass::WrinkledInterior,
        TowelClass::Background,
    ];

    /// Its name.
    #[must_use]
    pub fn name(self) -> &'static str {
        [
            "corner-background",
            "corner-towel",
            "corner-both",
            "edge-background",
            "edge-towel",
            "fold-background",
            "fold-interior",
            "flat",
            "wrinkled",
            "background",
        ][self as usize]
    }
}

/// Distance on the cloth from a corner within which a point is a corner, metres.
pub const CORNER_M: f64 = 0.03;
/// Distance on the cloth from the border within which a point is an edge, metres.
pub const EDGE_M: f64 = 0.015;
/// Width of the band beyond the corner and edge radii where a point is left unlabelled
/// (its patch shows both classes).
pub const MARGIN_M: f64 = 0.02;
/// Distance on the cloth within which a fold is looked for ([`TowelMesh::bend_deg`]),
/// metres.
pub const FOLD_RADIUS_M: f64 = 0.04;
/// Distance on the cloth within which wrinkles are looked for: the surface the point's
/// own patch shows, metres.
pub const WRINKLE_RADIUS_M: f64 = 0.02;
/// Bend within [`FOLD_RADIUS_M`] above which the cloth has turned over: a fold, where the
/// camera sees the cloth's outline there, degrees.
pub const FOLD_DEG: f64 = 120.0;
/// Bend within [`WRINKLE_RADIUS_M`] above which interior is wrinkled, degrees.
pub const WRINKLED_DEG: f64 = 30.0;
/// Bend within [`WRINKLE_RADIUS_M`] below which interior is flat, degrees.
pub const FLAT_DEG: f64 = 15.0;
/// Radius around a point in which the camera's view is examined, metres at the point's
/// depth.
pub const AROUND_M: f64 = 0.03;
/// Towel seen around a point counts as another part of the towel (a layer beneath or
/// above, not the point's own neighbourhood) when it lies this far away on the cloth,
/// metres.
pub const OTHER_M: f64 = 0.06;
/// Share of the view around a point above which the table, or another part of the
/// towel, is beyond it.
pub const BEYOND_SHARE: f64 = 0.1;

/// The cloth as the simulation left it: an `n`×`n` grid of nodes, spaced evenly when
/// flat, split into two triangles per cell as the simulated mesh is.
#[derive(Debug, Clone, PartialEq)]
pub struct TowelMesh {
    n: usize,
    spacing_m: f64,
    nodes: Vec<[f64; 3]>,
}

/// A point of the cloth in material coordinates: metres from node (0, 0) along the grid's
/// rows and columns, as if the towel were flat.
pub type Material = [f64; 2];

impl TowelMesh {
    /// The mesh of `nodes` (row-major by grid coordinate) of a towel with
    /// `nodes_per_side` nodes along each side of length `size_m`.
    ///
    /// # Errors
    /// [`AppearanceError::Length`] when there are not `nodes_per_side²` nodes,
    /// [`AppearanceError::Parameter`] for fewer than 2 nodes a side or a size that is not
    /// positive.
    pub fn new(nodes: &[[f64; 3]], nodes_per_side: usize, size_m: f64) -> Result<Self, AppearanceError> {
        if nodes_per_side < 2 || !(size_m.is_finite() && size_m > 0.0) {
            return Err(AppearanceError::Parameter {
                what: "towel",
                message: format!("{nodes_per_side} nodes a side, {size_m} m: 2 or more nodes and a positive size"),
            });
        }
        let expected = nodes_per_side * nodes_per_side;
        if nodes.len() != expected {
            return Err(AppearanceError::Length { what: "towel nodes", expected, got: nodes.len() });
        }
        Ok(Self { n: nodes_per_side, spacing_m: size_m / (nodes_per_side - 1) as f64, nodes: nodes.to_vec() })
    }

    /// Side length of the flat towel, metres.
    #[must_use]
    pub fn size_m(&self) -> f64 {
        self.spacing_m * (self.n - 1) as f64
    }

    /// The triangles: node indices, counter-clockwise in material coordinates.
    fn triangles(&self) -> impl Iterator<Item = [usize; 3]> + '_ {
        let n = self.n;
        (0..n - 1).flat_map(move |i| {
            (0..n - 1).flat_map(move |j| {
                let (a, b, c, d) = (i * n + j, i * n + j + 1, (i + 1) * n + j, (i + 1) * n + j + 1);
                [[a, c, b], [b, c, d]]
            })
        })
    }

    fn material_of(&self, node: usize) -> Material {
        [(node / self.n) as f64 * self.spacing_m, (node % self.n) as f64 * self.spacing_m]
    }

    /// The material coordinates of the point of the cloth nearest `p`.
    #[must_use]
    pub fn material(&self, p: [f64; 3]) -> Material {
        let mut best = (f64::INFINITY, [0.0; 2]);
        for t in self.triangles() {
            let [a, b, c] = t.map(|k| self.nodes[k]);
            let (q, w) = closest_on_triangle(p, a, b, c);
            let d = dist2(p, q);
            if d < best.0 {
                let m = t.map(|k| self.material_of(k));
                best = (d, std::array::from_fn(|k| w[0] * m[0][k] + w[1] * m[1][k] + w[2] * m[2][k]));
            }
        }
        best.1
    }

    /// Distance on the cloth from `at` to the nearest corner.
    #[must_use]
    pub fn to_corner_m(&self, at: Material) -> f64 {
        let l = self.size_m();
        [[0.0, 0.0], [0.0, l], [l, l], [l, 0.0]]
            .iter()
            .map(|c| (at[0] - c[0]).hypot(at[1] - c[1]))
            .fold(f64::INFINITY, f64::min)
    }

    /// Distance on the cloth from `at` to the border.
    #[must_use]
    pub fn to_edge_m(&self, at: Material) -> f64 {
        let l = self.size_m();
        at[0].min(at[1]).min(l - at[0]).min(l - at[1]).max(0.0)
    }

    /// How far the cloth turns within `radius_m` (on the cloth) of `at`: the largest angle
    /// between the normals of two triangles whose centres lie that close, degrees (0 flat,
    /// 180 folded flat onto itself).
    #[must_use]
    pub fn bend_deg(&self, at: Material, radius_m: f64) -> f64 {
        let normals: Vec<[f64; 3]> = self
            .triangles()
            .filter(|t| {
                let m = t.map(|k| self.material_of(k));
                let centre = [0, 1].map(|k| (m[0][k] + m[1][k] + m[2][k]) / 3.0);
                (centre[0] - at[0]).hypot(centre[1] - at[1]) <= radius_m
            })
            .filter_map(|t| {
                let [a, b, c] = t.map(|k| self.nodes[k]);
                let n = cross(sub(b, a), sub(c, a));
                let len = dot(n, n).sqrt();
                (len > 1e-12).then(|| n.map(|x| x / len))
            })
            .collect();
        let mut lowest = 1.0_f64;
        for (i, a) in normals.iter().enumerate() {
            for b in &normals[i + 1..] {
                lowest = lowest.min(dot(*a, *b));
            }
        }
        lowest.clamp(-1.0, 1.0).acos().to_degrees()
    }
}

/// What a camera pixel near a towel point shows.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Seen {
    /// The table, another object, or nothing.
    Background,
    /// The towel, at these material coordinates.
    Towel(Material),
}

/// Shares of the camera's view around a point that show what lies beyond it.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Around {
    /// Share showing the table (or anything but the towel).
    pub background: f64,
    /// Share showing a part of the towel [`OTHER_M`] or more away on the cloth: a layer
    /// beneath the point, or one lying on it.
    pub towel: f64,
}

/// Looks at the pixels within `radius_px` of `centre`, whose point lies at `at` on the
/// cloth; `seen` tells what a pixel (u, v) shows, `None` outside the image.
#[must_use]
pub fn around(centre: [u32; 2], radius_px: f64, at: Material, seen: impl Fn(i64, i64) -> Option<Seen>) -> Around {
    let r = radius_px.max(1.0);
    let reach = r.ceil() as i64;
    let (u0, v0) = (i64::from(centre[0]), i64::from(centre[1]));
    let (mut count, mut background, mut towel) = (0usize, 0usize, 0usize);
    for dv in -reach..=reach {
        for du in -reach..=reach {
            if ((du * du + dv * dv) as f64) > r * r {
                continue;
            }
            match seen(u0 + du, v0 + dv) {
                None => continue,
                Some(Seen::Background) => background += 1,
                Some(Seen::Towel(m)) => towel += usize::from((m[0] - at[0]).hypot(m[1] - at[1]) >= OTHER_M),
            }
            count += 1;
        }
    }
    let share = |k: usize| k as f64 / count.max(1) as f64;
    Around { background: share(background), towel: share(towel) }
}

/// Where a towel point lies and what surrounds it: the inputs of [`towel_class`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TowelPlace {
    /// Distance on the cloth to the nearest corner, metres.
    pub to_corner_m: f64,
    /// Distance on the cloth to the border, metres.
    pub to_edge_m: f64,
    /// [`TowelMesh::bend_deg`] within [`FOLD_RADIUS_M`].
    pub fold_deg: f64,
    /// [`TowelMesh::bend_deg`] within [`WRINKLE_RADIUS_M`].
    pub wrinkle_deg: f64,
    /// What the camera sees around it.
    pub around: Around,
}

/// The class of a point (`None` off the towel), or `None` where it is ambiguous: in the
/// margin of a corner or an edge, a corner or edge the camera sees nothing beyond, a
/// point away from the border where the camera sees an outline but the cloth does not
/// turn over (its patch shows an edge it does not lie on), or a bend between flat and
/// wrinkled.
#[must_use]
pub fn towel_class(place: Option<&TowelPlace>) -> Option<TowelClass> {
    let Some(p) = place else { return Some(TowelClass::Background) };
    let (background, towel) = (p.around.background >= BEYOND_SHARE, p.around.towel >= BEYOND_SHARE);
    let mostly_background = p.around.background >= p.around.towel;
    if p.to_corner_m < CORNER_M {
        return match (background, towel) {
            (true, true) => Some(TowelClass::CornerAgainstBackgroundAndTowel),
            (true, false) => Some(TowelClass::CornerAgainstBackground),
            (false, true) => Some(TowelClass::CornerAgainstTowel),
            (false, false) => None,
        };
    }
    if p.to_edge_m < EDGE_M {
        return (background || towel).then_some(if mostly_background {
            TowelClass::EdgeAgainstBackground
        } else {
            TowelClass::EdgeAgainstTowel
        });
    }
    if p.to_corner_m < CORNER_M + MARGIN_M || p.to_edge_m < EDGE_M + MARGIN_M {
        return None;
    }
    if background || towel {
        return (p.fold_deg > FOLD_DEG).then_some(if mostly_background {
            TowelClass::FoldAgainstBackground
        } else {
            TowelClass::FoldAgainstInterior
        });
    }
    if p.wrinkle_deg > WRINKLED_DEG {
        Some(TowelClass::WrinkledInterior)
    } else if p.wrinkle_deg < FLAT_DEG {
        Some(TowelClass::FlatInterior)
    } else {
        None
    }
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

fn dist2(a: [f64; 3], b: [f64; 3]) -> f64 {
    let d = sub(a, b);
    dot(d, d)
}

/// The point of triangle `abc` nearest `p` and its barycentric weights (Ericson,
/// Real-Time Collision Detection, 5.1.5).
fn closest_on_triangle(p: [f64; 3], a: [f64; 3], b: [f64; 3], c: [f64; 3]) -> ([f64; 3], [f64; 3]) {
    let (ab, ac, ap) = (sub(b, a), sub(c, a), sub(p, a));
    let (d1, d2) = (dot(ab, ap), dot(ac, ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return (a, [1.0, 0.0, 0.0]);
    }
    let bp = sub(p, b);
    let (d3, d4) = (dot(ab, bp), dot(ac, bp));
    if d3 >= 0.0 && d4 <= d3 {
        return (b, [0.0, 1.0, 0.0]);
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let v = d1 / (d1 - d3);
        return (std::array::from_fn(|k| a[k] + v * ab[k]), [1.0 - v, v, 0.0]);
    }
    let cp = sub(p, c);
    let (d5, d6) = (dot(ab, cp), dot(ac, cp));
    if d6 >= 0.0 && d5 <= d6 {
        return (c, [0.0, 0.0, 1.0]);
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let w = d2 / (d2 - d6);
        return (std::array::from_fn(|k| a[k] + w * ac[k]), [1.0 - w, 0.0, w]);
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return (std::array::from_fn(|k| b[k] + w * (c[k] - b[k])), [0.0, 1.0 - w, w]);
    }
    let denom = 1.0 / (va + vb + vc);
    let (v, w) = (vb * denom, vc * denom);
    (std::array::from_fn(|k| a[k] + v * ab[k] + w * ac[k]), [1.0 - v - w, v, w])
}

#[cfg(test)]
mod tests {
    use super::*;

    const N: usize = 13;
    const SIZE: f64 = 0.32;

    /// A flat towel on a table at height 0.7, turned by `turn` radians about z, node (0, 0)
    /// at `origin`.
    fn flat(origin: [f64; 2], turn: f64) -> Vec<[f64; 3]> {
        let s = SIZE / (N - 1) as f64;
        let (sin, cos) = turn.sin_cos();
        (0..N * N)
            .map(|k| {
                let (x, y) = ((k / N) as f64 * s, (k % N) as f64 * s);
                [origin[0] + cos * x - sin * y, origin[1] + sin * x + cos * y, 0.7]
            })
            .collect()
    }

    /// A towel folded along row 6: rows beyond it laid back over the rows before, 1 cm up.
    fn folded() -> Vec<[f64; 3]> {
        let s = SIZE / (N - 1) as f64;
        (0..N * N)
            .map(|k| {
                let (i, j) = (k / N, k % N);
                let x = if i <= 6 { i as f64 * s } else { (12 - i) as f64 * s };
                [0.5 + x, j as f64 * s, if i <= 6 { 0.7 } else { 0.71 }]
            })
            .collect()
    }

    #[test]
    fn a_flat_towel_has_its_material_coordinates_and_no_bend() {
        let mesh = TowelMesh::new(&flat([0.5, -0.1], 0.4), N, SIZE).unwrap();
        let (sin, cos) = 0.4_f64.sin_cos();
        let (x, y) = (0.1, 0.23);
        let p = [0.5 + cos * x - sin * y, -0.1 + sin * x + cos * y, 0.703];
        let m = mesh.material(p);
        assert!((m[0] - x).abs() < 1e-9 && (m[1] - y).abs() < 1e-9, "{m:?}");
        assert!((mesh.to_edge_m(m) - 0.09).abs() < 1e-9);
        assert!((mesh.to_corner_m(m) - x.hypot(SIZE - y)).abs() < 1e-9);
        assert!(mesh.bend_deg(m, FOLD_RADIUS_M) < 1e-6);
        // Beyond the border, the nearest point is on the border.
        let outside = mesh.material([0.5 + cos * -0.05 - sin * 0.1, -0.1 + sin * -0.05 + cos * 0.1, 0.7]);
        assert!(outside[0].abs() < 1e-9 && (outside[1] - 0.1).abs() < 1e-9, "{outside:?}");
    }

    #[test]
    fn a_fold_bends_the_cloth_over() {
        let s = SIZE / (N - 1) as f64;
        let mesh = TowelMesh::new(&folded(), N, SIZE).unwrap();
        assert!(mesh.bend_deg([6.0 * s, 0.16], FOLD_RADIUS_M) > 150.0);
        assert!(mesh.bend_deg([1.5 * s, 0.16], FOLD_RADIUS_M) < 1e-6);
        assert!(mesh.bend_deg([10.5 * s, 0.16], FOLD_RADIUS_M) < 1e-6);
        // A point just above the upper layer lies on it, not on the layer beneath.
        let m = mesh.material([0.5 + 2.5 * s, 0.1, 0.712]);
        assert!((m[0] - 9.5 * s).abs() < 1e-9, "{m:?}");
    }

    #[test]
    fn the_view_around_a_point_is_shared_out() {
        // Left of column 10: table; right: the towel, at material (u, 0) for pixel u.
        let seen = |u: i64, v: i64| -> Option<Seen> {
            ((0..20).contains(&u) && (0..20).contains(&v)).then_some(if u < 10 {
                Seen::Background
            } else {
                Seen::Towel([u as f64 * 0.01, 0.0])
            })
        };
        let at = [0.1, 0.0];
        let a = around([10, 10], 3.0, at, seen);
        assert!((a.background - 11.0 / 29.0).abs() < 1e-12, "11 of the 29 pixels: {a:?}");
        assert!(a.towel.abs() < 1e-12, "towel within OTHER_M on the cloth is the point's own: {a:?}");
        // Far along the cloth from `at`, the same pixels are another part of the towel.
        let b = around([16, 10], 2.0, [0.5, 0.0], seen);
        assert!(b.background.abs() < 1e-12 && (b.towel - 1.0).abs() < 1e-12, "{b:?}");
        // Pixels outside the image do not count.
        let corner = around([0, 0], 3.0, at, seen);
        assert!((corner.background - 1.0).abs() < 1e-12, "{corner:?}");
    }

    #[test]
    fn classes_follow_the_cloth() {
        use TowelClass as C;
        // The local bend (for wrinkles) is at most the bend over the wider fold radius.
        let class = |to_corner_m, to_edge_m, fold_deg: f64, background, towel| {
            let (wrinkle_deg, around) = (fold_deg.min(60.0), Around { background, towel });
            towel_class(Some(&TowelPlace { to_corner_m, to_edge_m, fold_deg, wrinkle_deg, around }))
        };
        assert_eq!(towel_class(None), Some(C::Background));
        assert_eq!(class(0.01, 0.0, 0.0, 0.4, 0.0), Some(C::CornerAgainstBackground));
        assert_eq!(class(0.01, 0.0, 90.0, 0.0, 0.5), Some(C::CornerAgainstTowel));
        assert_eq!(class(0.01, 0.0, 0.0, 0.3, 0.3), Some(C::CornerAgainstBackgroundAndTowel));
        assert_eq!(class(0.01, 0.0, 0.0, 0.0, 0.0), None, "a corner with nothing beyond it is hidden");
        assert_eq!(class(0.1, 0.005, 0.0, 0.4, 0.0), Some(C::EdgeAgainstBackground));
        assert_eq!(class(0.1, 0.005, 0.0, 0.2, 0.3), Some(C::EdgeAgainstTowel));
        assert_eq!(class(0.045, 0.03, 0.0, 0.4, 0.0), None, "corner margin");
        assert_eq!(class(0.1, 0.03, 0.0, 0.4, 0.0), None, "edge margin");
        assert_eq!(class(0.1, 0.1, 170.0, 0.4, 0.0), Some(C::FoldAgainstBackground));
        assert_eq!(class(0.1, 0.1, 170.0, 0.0, 0.4), Some(C::FoldAgainstInterior));
        assert_eq!(class(0.1, 0.1, 100.0, 0.4, 0.0), None, "an outline where the cloth does not turn over");
        assert_eq!(class(0.1, 0.1, 5.0, 0.0, 0.2), None, "flat, beside a layer's edge");
        assert_eq!(class(0.1, 0.1, 170.0, 0.0, 0.0), Some(C::WrinkledInterior), "bent but no outline");
        assert_eq!(class(0.1, 0.1, 45.0, 0.0, 0.0), Some(C::WrinkledInterior));
        assert_eq!(class(0.1, 0.1, 5.0, 0.0, 0.0), Some(C::FlatInterior));
        assert_eq!(class(0.1, 0.1, 20.0, 0.0, 0.0), None, "between flat and wrinkled");
        assert_eq!(TowelClass::ALL.map(|c| c as usize), std::array::from_fn(|k| k));
    }

    #[test]
    fn a_mesh_of_the_wrong_size_is_refused() {
        assert!(matches!(
            TowelMesh::new(&flat([0.0, 0.0], 0.0)[1..], N, SIZE),
            Err(AppearanceError::Length { expected: 169, got: 168, .. })
        ));
        assert!(TowelMesh::new(&[[0.0; 3]], 1, SIZE).is_err());
        assert!(TowelMesh::new(&flat([0.0, 0.0], 0.0), N, f64::NAN).is_err());
    }
}
