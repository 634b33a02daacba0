//! Top-down pictures of a scene (PNG or SVG): asset footprints shaded by
//! height, base paths, their discretized poses, and overlays such as an
//! executed camera path; axes in metres, a scale bar, and a legend of the
//! targets, the paths and the overlay's entries.

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;

use lhvp_world::{Pose2, Role, Scene};

use crate::error::{LoadError, LoadErrorKind};

/// Colour of target `i`: light, so that the saturated colours drawn over
/// the scene (paths, methods) stand out from every one of them.
const PALETTE: [Rgb; 8] = [
    (141, 211, 199),
    (237, 201, 72),
    (190, 186, 218),
    (251, 128, 114),
    (128, 177, 211),
    (253, 180, 98),
    (179, 222, 105),
    (252, 205, 229),
];

/// Colour of path `i`: dark, unlike any target's.
const PATH_PALETTE: [Rgb; 4] = [(40, 40, 40), (128, 0, 128), (0, 100, 100), (140, 70, 0)];

/// Register the font the pictures' text is drawn in (DejaVu Sans, built
/// in), once.
pub fn register_fonts() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let _ = plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            dejavu::sans::regular(),
        );
    });
}

/// An sRGB colour.
pub type Rgb = (u8, u8, u8);

/// A polyline in the floor plane, metres.
pub type Polyline = Vec<[f64; 2]>;

/// Extra things to draw over the scene.
#[derive(Clone, Debug, Default)]
pub struct Overlay {
    /// Base paths to draw with their discretized poses (each its own
    /// colour, in order).
    pub paths: Vec<(usize, Vec<Pose2>)>,
    /// Filled polygons in the floor plane, metres, with a colour: drawn
    /// translucent, under the polylines and points.
    pub polygons: Vec<(Polyline, Rgb)>,
    /// Polylines in the floor plane, metres, with a colour.
    pub polylines: Vec<(Polyline, Rgb)>,
    /// Points, metres, with a colour.
    pub points: Vec<([f64; 2], Rgb)>,
    /// What the overlay's colours mean, for the legend.
    pub legend: Vec<(String, Rgb)>,
}

/// Left and bottom margins (axis labels), top margin, legend width, px.
const LEFT: i32 = 56;
const BOTTOM: i32 = 40;
const TOP: i32 = 16;
const LEGEND_W: i32 = 260;

struct View {
    min: [f32; 2],
    scale: f32,
    height: i32,
    /// The round step of the ticks and the scale bar's length, m.
    step_m: f32,
}

impl View {
    fn px(&self, x: f32, y: f32) -> (i32, i32) {
        (
            LEFT + ((x - self.min[0]) * self.scale) as i32,
            self.height - BOTTOM - ((y - self.min[1]) * self.scale) as i32,
        )
    }
}

/// A round step for ticks and the scale bar: about a tenth of `span_m`.
fn nice_step(span_m: f32) -> f32 {
    let raw = (span_m / 8.0).max(1e-3);
    let p = 10f32.powf(raw.log10().floor());
    [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .map(|k| k * p)
        .find(|s| *s >= raw)
        .unwrap_or(10.0 * p)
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
    let plot_w = 1000u32;
    let scale = (plot_w as f32 - LEFT as f32 - 16.0) / w_m;
    let width = plot_w + LEGEND_W as u32;
    let height = ((h_m * scale) as u32 + (TOP + BOTTOM) as u32).max(360);
    let view = View {
        min: [g.min.x, g.min.y],
        scale,
        height: height as i32,
        step_m: nice_step(w_m.max(h_m)),
    };
    register_fonts();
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
    axes(area, scene, v)?;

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
    for (k, (pi, poses)) in overlay.paths.iter().enumerate() {
        let Some(path) = scene.paths.get(*pi) else {
            continue;
        };
        let c = PATH_PALETTE[k % PATH_PALETTE.len()];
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
    scale_bar(area, scene, v)?;
    legend(area, scene, overlay, v)
}

/// Ticks and labels in metres along the bottom and the left edge.
fn axes<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    scene: &Scene,
    v: &View,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let g = scene.grid;
    let gmax = g.max();
    let step = v.step_m;
    let font = ("sans-serif", 13).into_font().color(&BLACK);
    let label = |t: f32| {
        if step >= 1.0 {
            format!("{t:.0}")
        } else {
            format!("{t:.1}")
        }
    };
    let mut t = (g.min.x / step).ceil() * step;
    while t <= gmax.x + 1e-4 {
        let (x, y) = v.px(t, g.min.y);
        area.draw(&PathElement::new(vec![(x, y), (x, y + 5)], BLACK))?;
        area.draw(&Text::new(label(t), (x - 8, y + 8), font.clone()))?;
        t += step;
    }
    let mut t = (g.min.y / step).ceil() * step;
    while t <= gmax.y + 1e-4 {
        let (x, y) = v.px(g.min.x, t);
        area.draw(&PathElement::new(vec![(x - 5, y), (x, y)], BLACK))?;
        area.draw(&Text::new(label(t), (x - 40, y - 7), font.clone()))?;
        t += step;
    }
    let (x0, y0) = v.px(g.min.x, g.min.y);
    let (x1, _) = v.px(gmax.x, g.min.y);
    area.draw(&Text::new("x (m)", ((x0 + x1) / 2, y0 + 24), font.clone()))?;
    area.draw(&Text::new("y (m)", (4, TOP), font))?;
    Ok(())
}

/// A bar of a round length in the bottom-left corner, labelled.
fn scale_bar<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    scene: &Scene,
    v: &View,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let g = scene.grid;
    let len = v.step_m;
    let (x0, y0) = v.px(g.min.x, g.min.y);
    let (x0, y0) = (x0 + 12, y0 - 14);
    let x1 = x0 + (len * v.scale) as i32;
    area.draw(&Rectangle::new(
        [(x0, y0 - 3), (x1, y0 + 3)],
        BLACK.filled(),
    ))?;
    area.draw(&Text::new(
        if len >= 1.0 {
            format!("{len:.0} m")
        } else {
            format!("{:.0} cm", len * 100.0)
        },
        (x1 + 6, y0 - 7),
        ("sans-serif", 13).into_font().color(&BLACK),
    ))?;
    Ok(())
}

/// The targets' colours, obstacles, the paths drawn and the overlay's own
/// entries, right of the map.
fn legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    scene: &Scene,
    overlay: &Overlay,
    v: &View,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let g = scene.grid;
    let (x, _) = v.px(g.max().x, g.min.y);
    let x = x + 16;
    let mut y = TOP + 4;
    let font = ("sans-serif", 13).into_font().color(&BLACK);
    let mut entries: Vec<(String, Rgb, bool)> = Vec::new();
    for a in scene.assets.iter().filter(|a| a.role == Role::Target) {
        if let Some(id) = a.target_id {
            entries.push((a.name.clone(), PALETTE[id as usize % PALETTE.len()], false));
        }
    }
    if scene.assets.iter().any(|a| a.role != Role::Target) {
        entries.push(("obstacle".into(), (110, 110, 110), false));
    }
    for (k, (pi, _)) in overlay.paths.iter().enumerate() {
        if let Some(p) = scene.paths.get(*pi) {
            entries.push((
                format!("path {} and its poses", p.name),
                PATH_PALETTE[k % PATH_PALETTE.len()],
                true,
            ));
        }
    }
    entries.extend(overlay.legend.iter().map(|(n, c)| (n.clone(), *c, true)));
    for (name, c, line) in entries {
        let colour = RGBColor(c.0, c.1, c.2);
        if line {
            area.draw(&PathElement::new(
                vec![(x, y + 7), (x + 18, y + 7)],
                colour.stroke_width(3),
            ))?;
        } else {
            area.draw(&Rectangle::new([(x, y), (x + 18, y + 14)], colour.filled()))?;
        }
        area.draw(&Text::new(name, (x + 26, y), font.clone()))?;
        y += 20;
    }
    Ok(())
}
