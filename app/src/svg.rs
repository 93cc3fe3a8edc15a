//! A top view of a registration as SVG: clouds and trajectories on the table plane,
//! for a look at a result without a viewer.

use std::fmt::Write as _;

use lfd_registration::Point;

/// One layer of the picture.
pub enum Layer<'a> {
    /// Points as dots of one colour each (CSS colours), radius in pixels.
    Points { points: &'a [Point], colors: Vec<&'static str>, radius: f64, hollow: bool },
    /// A polyline through the points.
    Path { points: Vec<Point>, color: &'static str },
}

/// The layers drawn in order (x right, y up), scaled to fit `width_px`, with a legend.
pub fn top_view(layers: &[Layer<'_>], legend: &[(&str, &str)], width_px: f64) -> String {
    let all = layers.iter().flat_map(|l| match l {
        Layer::Points { points, .. } => points.to_vec(),
        Layer::Path { points, .. } => points.clone(),
    });
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for p in all {
        for k in 0..2 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    let span = (hi[0] - lo[0]).max(hi[1] - lo[1]).max(1e-9);
    let margin = 20.0;
    let scale = (width_px - 2.0 * margin) / span;
    let height_px = (hi[1] - lo[1]) * scale + 2.0 * margin + 18.0 * legend.len() as f64;
    let map = |p: &Point| (margin + (p[0] - lo[0]) * scale, margin + (hi[1] - p[1]) * scale);
    let mut svg = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{width_px:.0}\" height=\"{height_px:.0}\" font-family=\"sans-serif\" font-size=\"12\">\n<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n"
    );
    for layer in layers {
        match layer {
            Layer::Points { points, colors, radius, hollow } => {
                for (p, c) in points.iter().zip(colors) {
                    let (x, y) = map(p);
                    let style = if *hollow { format!("fill=\"none\" stroke=\"{c}\"") } else { format!("fill=\"{c}\"") };
                    let _ = writeln!(svg, "<circle cx=\"{x:.1}\" cy=\"{y:.1}\" r=\"{radius}\" {style}/>");
                }
            }
            Layer::Path { points, color } => {
                let d: Vec<String> = points.iter().map(&map).map(|(x, y)| format!("{x:.1},{y:.1}")).collect();
                let _ = writeln!(
                    svg,
                    "<polyline points=\"{}\" fill=\"none\" stroke=\"{color}\" stroke-width=\"2\"/>",
                    d.join(" ")
                );
            }
        }
    }
    let base = (hi[1] - lo[1]) * scale + 2.0 * margin;
    for (k, (color, text)) in legend.iter().enumerate() {
        let y = base + 18.0 * k as f64;
        let _ = writeln!(
            svg,
            "<circle cx=\"{:.1}\" cy=\"{:.1}\" r=\"5\" fill=\"{color}\"/><text x=\"{:.1}\" y=\"{:.1}\">{text}</text>",
            margin,
            y - 4.0,
            margin + 12.0,
            y
        );
    }
    svg.push_str("</svg>\n");
    svg
}
