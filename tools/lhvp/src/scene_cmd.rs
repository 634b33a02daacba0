//! `lhvp scene info` and `lhvp scene render`.

use crate::output::out;
use std::path::Path;

use anyhow::{Context, Result, bail};
use lhvp_io::{Overlay, load_robot, load_scene, render_top_down};
use lhvp_world::clearance::Occupancy2d;
use lhvp_world::{AssetSource, Role, SurfaceSamples, VoxelGrid};

pub fn info(scene_arg: &str, spacing_m: f64, json: bool) -> Result<()> {
    crate::output::set_json(json);
    let loaded = load_scene(scene_arg)?;
    let scene = &loaded.scene;
    let mut doc = serde_json::json!({
        "scene": scene.name,
        "file": loaded.file,
        "description": scene.description,
    });
    let (mut assets, mut targets, mut paths) = (Vec::new(), Vec::new(), Vec::new());
    out!("scene `{}` from {}", scene.name, loaded.file);
    if !scene.description.is_empty() {
        out!("  {}", scene.description);
    }
    out!();
    out!("assets:");
    for a in &scene.assets {
        let kind = match &a.source {
            AssetSource::Procedural(k) => k.name().to_string(),
            AssetSource::Mesh { file } => format!("mesh {file}"),
        };
        let role = match (a.role, a.target_id) {
            (Role::Target, Some(id)) => format!("target {id}"),
            _ => "obstacle".into(),
        };
        let b = a.aabb();
        let open = a.open_parts();
        if open > 0 {
            tracing::warn!(
                "{}: asset `{}` has {open} open parts (voxelized as shells)",
                loaded.file,
                a.name
            );
        }
        assets.push(serde_json::json!({
            "name": a.name, "role": role, "source": kind, "parts": a.parts.len(),
            "triangles": a.triangle_count(), "open_parts": open,
            "aabb_min": [b.min.x, b.min.y, b.min.z], "aabb_max": [b.max.x, b.max.y, b.max.z],
        }));
        out!(
            "  {:<14} {:<10} {:<20} {:>3} parts {:>6} tris  x {:>5.2}..{:>5.2} y {:>5.2}..{:>5.2} z {:>4.2}..{:>4.2}{}",
            a.name,
            role,
            kind,
            a.parts.len(),
            a.triangle_count(),
            b.min.x,
            b.max.x,
            b.min.y,
            b.max.y,
            b.min.z,
            b.max.z,
            if open > 0 {
                format!("  WARNING: {open} open parts (voxelized as shells)")
            } else {
                String::new()
            }
        );
    }
    let g = scene.grid;
    let gmax = g.max();
    out!();
    out!(
        "voxel grid: {} x {} x {} = {} voxels of {:.3} m over x {:.2}..{:.2} y {:.2}..{:.2} z {:.2}..{:.2}",
        g.dims[0],
        g.dims[1],
        g.dims[2],
        g.voxel_count(),
        g.voxel_size_m,
        g.min.x,
        gmax.x,
        g.min.y,
        gmax.y,
        g.min.z,
        gmax.z
    );
    let grid = VoxelGrid::from_scene(scene);
    let (free, obstacle, target) = grid.census();
    out!("  free {free}, obstacle (floor included) {obstacle}, target {target}");
    doc["grid"] = serde_json::json!({
        "dims": g.dims, "voxels": g.voxel_count(), "voxel_size_m": g.voxel_size_m,
        "min": [g.min.x, g.min.y, g.min.z], "max": [gmax.x, gmax.y, gmax.z],
        "free": free, "obstacle": obstacle, "target": target,
    });
    let samples = SurfaceSamples::new(scene, 400.0, 0);
    out!("target surfaces:");
    for a in scene.targets() {
        let Some(id) = a.target_id else { continue };
        let r = grid.target_surface(id);
        let sr = &samples.target_ranges[id as usize];
        let area: f32 = a.parts.iter().map(|p| p.area()).sum();
        targets.push(serde_json::json!({
            "name": a.name, "target_id": id, "surface_voxels": r.end - r.start,
            "surface_samples": sr.end - sr.start, "area_m2": area,
        }));
        out!(
            "  {:<14} {:>6} surface voxels  {:>6} surface samples (400 / m^2)  mesh area {:>6.2} m^2",
            a.name,
            r.end - r.start,
            sr.end - sr.start,
            area
        );
    }
    out!();
    let robot = load_robot(None)?;
    let half = [
        robot.base_footprint_m[0] / 2.0,
        robot.base_footprint_m[1] / 2.0,
    ];
    let occ = Occupancy2d::new(&grid, 0.05, robot.base_height_m as f32);
    out!(
        "paths (poses every {spacing_m} m; clearance of a {:.2} x {:.2} m body up to {:.2} m):",
        robot.base_footprint_m[0],
        robot.base_footprint_m[1],
        robot.base_height_m
    );
    for p in &scene.paths {
        let poses = p.discretize(spacing_m);
        let (c, at) = occ.path_clearance(p, half, 0.05);
        if c < 0.0 {
            tracing::warn!(
                "{}: path `{}`: the body collides at ({:.2}, {:.2})",
                loaded.file,
                p.name,
                at.x_m,
                at.y_m
            );
        }
        paths.push(serde_json::json!({
            "name": p.name, "length_m": p.length_m(), "poses": poses.len(),
            "spacing_m": spacing_m, "clearance_m": c, "clearance_at": [at.x_m, at.y_m],
        }));
        out!(
            "  {:<10} {:>6.2} m, {:>3} poses, clearance {:>5.2} m at ({:.2}, {:.2}){}",
            p.name,
            p.length_m(),
            poses.len(),
            c,
            at.x_m,
            at.y_m,
            if c < 0.0 { "  COLLIDES" } else { "" }
        );
    }
    doc["assets"] = assets.into();
    doc["targets"] = targets.into();
    doc["paths"] = paths.into();
    crate::output::json(&doc);
    Ok(())
}

pub fn render(scene_arg: &str, out: &Path, path: Option<&str>, spacing_m: f64) -> Result<()> {
    let loaded = load_scene(scene_arg)?;
    let scene = &loaded.scene;
    let mut overlay = Overlay::default();
    for (i, p) in scene.paths.iter().enumerate() {
        if path.is_none_or(|n| n == p.name) {
            overlay.paths.push((i, p.discretize(spacing_m)));
        }
    }
    if let Some(name) = path
        && overlay.paths.is_empty()
    {
        let names: Vec<&str> = scene.paths.iter().map(|p| p.name.as_str()).collect();
        bail!(
            "scene `{}` has no path `{name}` (paths: {})",
            scene.name,
            names.join(", ")
        );
    }
    render_top_down(scene, &overlay, out)?;
    out!("wrote {}", out.display());
    Ok(())
}

pub fn generate(size_m: &[f32], assets: usize, seed: u64, out: &Path) -> Result<()> {
    let [w, h] = size_m else {
        bail!("--size-m takes two numbers, W and H (metres)");
    };
    let spec = lhvp_world::generate::SiteSpec {
        size_m: [*w, *h],
        assets,
        seed,
    };
    let site = lhvp_world::generate::generate_site(&spec)?;
    // The robot body's clearance along the patrol, in the plane from the
    // footprints; and as `scene info` checks it, on the voxel grid, when
    // the grid is small enough to build.
    let robot = load_robot(None)?;
    let half = [
        robot.base_footprint_m[0] / 2.0,
        robot.base_footprint_m[1] / 2.0,
    ];
    let body = (half[0] * half[0] + half[1] * half[1]).sqrt() as f32;
    if site.min_clearance_m < body {
        bail!(
            "the generated patrol passes {:.2} m from an asset's footprint, less than the body's {body:.2} m half-diagonal",
            site.min_clearance_m
        );
    }
    std::fs::write(out, &site.toml).map_err(|e| {
        crate::output::coded(
            crate::output::Status::Failure,
            format!("cannot write {}: {e}", out.display()),
        )
    })?;
    let loaded = load_scene(&out.to_string_lossy()).with_context(|| {
        format!(
            "wrote {}, but it does not load as a scene (voxel grids are dense today: a site this large needs a sparse one)",
            out.display()
        )
    })?;
    let scene = &loaded.scene;
    let voxels = scene.grid.voxel_count();
    let voxel_check = if voxels <= lhvp_world::scene::MAX_GRID_VOXELS {
        let grid = VoxelGrid::from_scene(scene);
        let occ = Occupancy2d::new(&grid, 0.05, robot.base_height_m as f32);
        let (c, at) = occ.path_clearance(&scene.paths[0], half, 0.05);
        if c < 0.0 {
            bail!(
                "{}: the body collides along the patrol at ({:.2}, {:.2})",
                out.display(),
                at.x_m,
                at.y_m
            );
        }
        format!("{c:.2} m on the voxel grid")
    } else {
        format!("not checked on the voxel grid ({voxels} voxels)")
    };
    out!(
        "wrote {}: {} assets in {} bands of {} cells, a {:.0} m serpentine patrol; clearance {:.2} m from the footprints (body half-diagonal {body:.2} m), {voxel_check}",
        out.display(),
        scene.assets.len(),
        site.bands,
        site.cells_per_band,
        site.patrol_m,
        site.min_clearance_m
    );
    Ok(())
}
