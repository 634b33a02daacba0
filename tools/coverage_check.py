#!/usr/bin/env python3
"""Recompute a run folder's exact coverage with a separate implementation.

trimesh + Embree over the run folder's interface files only: `scene.obj`
(one object per asset, `# role Target` or `# role Obstacle`),
`camera_poses.csv` (the optical frame in map at every camera frame) and the
camera intrinsics and coverage settings in `summary.json`. Samples are
drawn afresh (area-uniform, by numpy), rays are cast by Embree, and samples
are registered with a k-d tree (scipy), so nothing is shared with lhvp's
Rust evaluator but the definition:

  a target surface sample is captured when a point the camera observed
  (first hit of a pixel ray, between the near and far depth, every asset
  and the floor z = 0 occluding) lies within the registration distance.

Usage: coverage_check.py RUN_DIR [--stride N] [--tolerance POINTS]
Prints both means and exits non-zero when they differ by more than the
tolerance (percentage points; default 3).
"""

import argparse
import json
import sys
from pathlib import Path

import numpy as np
import trimesh
from scipy.spatial import cKDTree
from trimesh.ray.ray_pyembree import RayMeshIntersector


def read_obj(path):
    """Assets of scene.obj: name -> (role, vertices, faces)."""
    assets = {}
    verts = []
    cur = None
    for line in Path(path).read_text().splitlines():
        if line.startswith("o "):
            cur = line[2:].strip()
            assets[cur] = {"role": None, "faces": []}
        elif line.startswith("# role ") and cur is not None:
            assets[cur]["role"] = line[len("# role "):].strip()
        elif line.startswith("v "):
            verts.append([float(x) for x in line.split()[1:4]])
        elif line.startswith("f ") and cur is not None:
            assets[cur]["faces"].append([int(x.split("/")[0]) - 1 for x in line.split()[1:4]])
    verts = np.asarray(verts, dtype=np.float64)
    out = {}
    for name, a in assets.items():
        f = np.asarray(a["faces"], dtype=np.int64)
        out[name] = (a["role"], verts, f)
    return out


def sample_surface(verts, faces, density, rng):
    """Area-uniform samples with their outward normals, without faces
    resting on the floor."""
    tri = verts[faces]
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    area = 0.5 * np.linalg.norm(n, axis=1)
    unit = n / np.maximum(2.0 * area[:, None], 1e-12)
    on_floor = (tri[:, :, 2].max(axis=1) < 1e-3) & (unit[:, 2] < -0.5)
    keep = (~on_floor) & (area > 0)
    tri, area = tri[keep], area[keep]
    count = int(round(area.sum() * density))
    k = rng.choice(len(tri), size=count, p=area / area.sum())
    r1 = np.sqrt(rng.random(count))[:, None]
    r2 = rng.random(count)[:, None]
    t = tri[k]
    points = t[:, 0] * (1 - r1) + t[:, 1] * (r1 * (1 - r2)) + t[:, 2] * (r1 * r2)
    return points, unit[keep][k]


def closed_parts(assets):
    """Every closed (watertight) connected part of every asset."""
    parts = []
    for _, (_, v, f) in assets.items():
        m = trimesh.Trimesh(vertices=v, faces=f, process=True)
        parts.extend(m.split(only_watertight=True))
    return parts


def visible(points, normals, parts):
    """Samples not buried inside another closed part (a nozzle's end in a
    shell): a point just outside the surface must be outside every part."""
    probe = points + normals * 1e-3
    keep = np.ones(len(points), dtype=bool)
    for p in parts:
        lo, hi = p.bounds
        near = np.all((probe >= lo) & (probe <= hi), axis=1) & keep
        if near.any():
            idx = np.nonzero(near)[0]
            keep[idx[p.contains(probe[idx])]] = False
    return points[keep]


def quat_to_matrix(w, x, y, z):
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run_dir")
    ap.add_argument("--stride", type=int, default=None, help="pixel stride (default: the run's)")
    ap.add_argument("--tolerance", type=float, default=3.0, help="allowed difference, points")
    ap.add_argument("--seed", type=int, default=12345)
    a = ap.parse_args()
    run = Path(a.run_dir)
    summary = json.loads((run / "summary.json").read_text())
    cam = summary["camera"]
    exact = summary.get("coverage_exact")
    if exact is None:
        sys.exit(f"{run}/summary.json has no coverage_exact to compare with")
    spec = exact["spec"]
    reg = float(spec["registration_m"])
    density = float(spec["density_per_m2"])
    stride = a.stride or int(spec["pixel_stride"])

    assets = read_obj(run / "scene.obj")
    all_f = [f for (_, _, f) in assets.values()]
    verts = next(iter(assets.values()))[1]
    faces = np.concatenate(all_f)
    # The floor, z = 0, occludes too.
    lo, hi = verts.min(axis=0) - 50.0, verts.max(axis=0) + 50.0
    floor_v = np.array([[lo[0], lo[1], 0.0], [hi[0], lo[1], 0.0], [hi[0], hi[1], 0.0], [lo[0], hi[1], 0.0]])
    fv0 = len(verts)
    mesh = trimesh.Trimesh(
        vertices=np.vstack([verts, floor_v]),
        faces=np.vstack([faces, [[fv0, fv0 + 1, fv0 + 2], [fv0, fv0 + 2, fv0 + 3]]]),
        process=False,
    )
    rays = RayMeshIntersector(mesh)

    rng = np.random.default_rng(a.seed)
    parts = closed_parts(assets)
    targets = []
    for n, (role, v, f) in assets.items():
        if role == "Target":
            pts, nrm = sample_surface(v, f, density, rng)
            targets.append((n, visible(pts, nrm, parts)))

    u = np.arange(0.5 * stride, cam["width_px"], stride)
    v = np.arange(0.5 * stride, cam["height_px"], stride)
    uu, vv = np.meshgrid(u, v)
    d = np.stack([(uu - cam["cx"]) / cam["fx"], (vv - cam["cy"]) / cam["fy"], np.ones_like(uu)], axis=-1).reshape(-1, 3)
    d /= np.linalg.norm(d, axis=1, keepdims=True)

    poses = np.loadtxt(run / "camera_poses.csv", delimiter=",", skiprows=1, ndmin=2)
    result = {}
    for mode, rows in [("all_images", poses), ("viewpoint_images", poses[poses[:, 8] != 0])]:
        points = []
        for p in rows:
            R = quat_to_matrix(p[4], p[5], p[6], p[7])
            dirs = d @ R.T
            origins = np.repeat(p[1:4][None, :], len(dirs), axis=0)
            loc, ray_idx, _ = rays.intersects_location(origins, dirs, multiple_hits=False)
            dist = np.linalg.norm(loc - origins[ray_idx], axis=1)
            ok = (dist >= cam["depth_min_m"]) & (dist <= cam["depth_max_m"])
            points.append(loc[ok])
        pts = np.concatenate(points) if points else np.zeros((0, 3))
        tree = cKDTree(pts) if len(pts) else None
        per = {}
        for name, s in targets:
            if tree is None:
                per[name] = 0.0
                continue
            dd, _ = tree.query(s, k=1, distance_upper_bound=reg)
            per[name] = float(np.mean(np.isfinite(dd)))
        result[mode] = per

    worst = 0.0
    for mode in ["all_images", "viewpoint_images"]:
        mine = np.mean(list(result[mode].values())) * 100
        theirs = exact[mode]["mean"] * 100
        diff = abs(mine - theirs)
        worst = max(worst, diff)
        per = ", ".join(f"{n} {100 * c:.1f}%" for n, c in result[mode].items())
        print(f"{mode}: trimesh+Embree mean {mine:.2f}%, lhvp {theirs:.2f}%, difference {diff:.2f} points ({per})")
    print(f"pixel stride {stride}, registration {reg} m, {density} samples/m^2")
    if worst > a.tolerance:
        sys.exit(f"the two implementations differ by {worst:.2f} points (> {a.tolerance})")


if __name__ == "__main__":
    main()
