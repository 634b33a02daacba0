//! Top-down pictures of a scene (PNG or SVG): asset footprints shaded by
//! height, base paths, their discretized poses, and overlays such as an
//! executed camera path.

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;

use lhvp_world::{Pose2, Role, Scene};

use crate::error::{LoadError, LoadErrorKind};

/// Colour of path `i`, and of target `i`.
const PALETTE: [Rgb; 8] = [
    (31, 119, 180),
    (255, 127, 14),
    (44, 160, 44),
    (214, 39, 40),
    (148, 103, 189),
    (140, 86, 75),
    (227, 119, 194),
    (23, 190, 207),
];

/// An sRGB colour.
pub type Rgb = (u8, u8, u8);

/// A polyline in the floor plane, metres.
pub type Polyline = Vec<[f64; 2]>;

/// Extra things to draw over the scene.
#[derive(Clone, Debug, Default)]
pub struct Overlay {
    /// Base paths to draw with their discretized poses (the path index picks
    /// the colour).
    pub paths: Vec<(usize, Vec<Pose2>)>,
    /// Filled polygons in the floor plane, metres, with a colour: drawn
    /// translucent, under the polylines and points.
    pub polygons: Vec<(Polyline, Rgb)>,
    /// Polylines in the floor plane, metres, with a colour.
    pub polylines: Vec<(Polyline, Rgb)>,
    /// Points, metres, with a colour.
    pub points: Vec<([f64; 2], Rgb)>,
}

struct View {
    min: [f32; 2],
    scale: f32,
    height: i32,
    margin: i32,
}

impl View {
    fn px(&self, x: f32, y: f32) -> (i32, i32) {
        (
            self.margin + ((x - self.min[0]) * self.scale) as i32,
            self.height - self.margin - ((y - self.min[1]) * self.scale) as i32,
        )
    }
}

fn io_err(out: &Path, e: impl std::fmt::Display) -> LoadError {
    LoadError::new(out.display().to_string(), LoadErrorKind::Io(e.to_string()))
}

/// Draw `scene` from above into `out` (`.png` or `.svg`).
pub fn render_top_down(scene: &Scene, overlay: &Overlay, out: &Path) -> Result<(), LoadError> {
    let g = scene.grid;
    let gmax = g.max();
    let w_m = gmax.x - g.min.x;
    let h_m = gmax.y - g.min.y;
    let width = 1000u32;
    let margin = 20i32;
    let scale = (width as f32 - 2.0 * margin as f32) / w_m;
    let height = (h_m * scale) as u32 + 2 * margin as u32;
    let view = View {
        min: [g.min.x, g.min.y],
        scale,
        height: height as i32,
        margin,
    };
    let ext = out
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    match ext.as_str() {
        "png" => {
            let area = BitMapBackend::new(out, (width, height)).into_drawing_area();
            draw(&area, scene, overlay, &view).map_err(|e| io_err(out, e))?;
            area.present().map_err(|e| io_err(out, e))
        }
        "svg" => {
            let area = SVGBackend::new(out, (width, height)).into_drawing_area();
            draw(&area, scene, overlay, &view).map_err(|e| io_err(out, e))?;
            area.present().map_err(|e| io_err(out, e))
        }
        _ => Err(LoadError::new(
            out.display().to_string(),
            LoadErrorKind::Invalid {
                key: "--out".into(),
                message: "the picture must end in .png or .svg".into(),
            },
        )),
    }
}

fn draw<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    scene: &Scene,
    overlay: &Overlay,
    v: &View,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    area.fill(&WHITE)?;
    let g = scene.grid;
    let gmax = g.max();
    // Grid outline and 1 m grid lines.
    let light = RGBColor(230, 230, 230);
    let mut x = g.min.x.ceil();
    while x <= gmax.x {
        area.draw(&PathElement::new(
            vec![v.px(x, g.min.y), v.px(x, gmax.y)],
            light,
        ))?;
        x += 1.0;
    }
    let mut y = g.min.y.ceil();
    while y <= gmax.y {
        area.draw(&PathElement::new(
            vec![v.px(g.min.x, y), v.px(gmax.x, y)],
            light,
        ))?;
        y += 1.0;
    }
    area.draw(&Rectangle::new(
        [v.px(g.min.x, gmax.y), v.px(gmax.x, g.min.y)],
        RGBColor(120, 120, 120),
    ))?;

    // Asset triangles, low first, lighter when higher.
    struct Tri {
        z: f32,
        corners: [(i32, i32); 3],
        color: RGBColor,
    }
    let mut tris: Vec<Tri> = Vec::new();
    for a in &scene.assets {
        let base = match (a.role, a.target_id) {
            (Role::Target, Some(id)) => PALETTE[id as usize % PALETTE.len()],
            _ => (110, 110, 110),
        };
        for p in &a.parts {
            for t in 0..p.triangles.len() {
                let [p0, p1, p2] = p.triangle(t);
                let n = (p1 - p0).cross(p2 - p0);
                if n.z <= 0.0 {
                    continue;
                }
                let z = (p0.z + p1.z + p2.z) / 3.0;
                let k = (0.35 + 0.35 * (z / 2.5).min(1.0)).min(0.8);
                let c = RGBColor(
                    (base.0 as f32 * (1.0 - k) + 255.0 * k) as u8,
                    (base.1 as f32 * (1.0 - k) + 255.0 * k) as u8,
                    (base.2 as f32 * (1.0 - k) + 255.0 * k) as u8,
                );
                tris.push(Tri {
                    z,
                    corners: [v.px(p0.x, p0.y), v.px(p1.x, p1.y), v.px(p2.x, p2.y)],
                    color: c,
                });
            }
        }
    }
    tris.sort_by(|a, b| a.z.total_cmp(&b.z));
    for t in &tris {
        area.draw(&Polygon::new(t.corners.to_vec(), t.color.filled()))?;
    }

    // Paths and poses.
    for (pi, poses) in &overlay.paths {
        let Some(path) = scene.paths.get(*pi) else {
            continue;
        };
        let c = PALETTE[*pi % PALETTE.len()];
        let color = RGBColor(c.0, c.1, c.2);
        let pts: Vec<(i32, i32)> = path
            .points_m
            .iter()
            .map(|q| v.px(q[0] as f32, q[1] as f32))
            .collect();
        area.draw(&PathElement::new(pts, color.stroke_width(2)))?;
        for (k, p) in poses.iter().enumerate() {
            let at = v.px(p.x_m as f32, p.y_m as f32);
            let r = if k == 0 { 6 } else { 3 };
            area.draw(&Circle::new(at, r, color.filled()))?;
            let tip = v.px(
                (p.x_m + 0.35 * p.yaw_rad.cos()) as f32,
                (p.y_m + 0.35 * p.yaw_rad.sin()) as f32,
            );
            area.draw(&PathElement::new(vec![at, tip], color.stroke_width(2)))?;
        }
    }
    let pixels = |line: &Polyline| -> Vec<(i32, i32)> {
        line.iter()
            .map(|q| v.px(q[0] as f32, q[1] as f32))
            .collect()
    };
    for (poly, c) in &overlay.polygons {
        area.draw(&Polygon::new(
            pixels(poly),
            RGBColor(c.0, c.1, c.2).mix(0.15).filled(),
        ))?;
    }
    for (line, c) in &overlay.polylines {
        area.draw(&PathElement::new(
            pixels(line),
            RGBColor(c.0, c.1, c.2).stroke_width(1),
        ))?;
    }
    for (q, c) in &overlay.points {
        area.draw(&Circle::new(
            v.px(q[0] as f32, q[1] as f32),
            2,
            RGBColor(c.0, c.1, c.2).filled(),
        ))?;
    }
    Ok(())
}
