//! Base paths: polylines in the floor plane, discretized into SE(2) poses.

/// A base pose in the floor plane of `map`: position and heading.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose2 {
    /// x, metres.
    pub x_m: f64,
    /// y, metres.
    pub y_m: f64,
    /// Heading about z, radians (x forward).
    pub yaw_rad: f64,
}

/// A path with the arc length at each vertex computed once: its length in
/// O(1) and a windowed projection whose cost is that of the segments in the
/// window (found by binary search), not of the whole path. Built off the
/// tick; used on it, allocation-free.
#[derive(Clone, Debug, PartialEq)]
pub struct PathIndex {
    points_m: Vec<[f64; 2]>,
    /// Arc length at each vertex.
    s_m: Vec<f64>,
}

impl PathIndex {
    /// Index `path`.
    pub fn new(path: &BasePath) -> Self {
        let mut s_m = Vec::with_capacity(path.points_m.len());
        let mut s = 0.0;
        for (i, p) in path.points_m.iter().enumerate() {
            if i > 0 {
                let q = path.points_m[i - 1];
                s += (p[0] - q[0]).hypot(p[1] - q[1]);
            }
            s_m.push(s);
        }
        Self {
            points_m: path.points_m.clone(),
            s_m,
        }
    }

    /// Total length, metres.
    pub fn length_m(&self) -> f64 {
        self.s_m.last().copied().unwrap_or(0.0)
    }

    /// The same as [`BasePath::pose_at`], to the bit, with the segment found
    /// by binary search.
    pub fn pose_at(&self, s_m: f64) -> Pose2 {
        let n = self.points_m.len();
        if n < 2 {
            return BasePath::start_pose(&self.points_m);
        }
        let s = s_m.max(0.0);
        // The first segment that ends at or after s (the last if none does).
        let i = self.s_m[1..].partition_point(|e| *e < s).min(n - 2);
        on_segment(&self.points_m[i..i + 2], s - self.s_m[i])
    }

    /// The same as [`BasePath::project_between`] (the nearest point of the
    /// path between arc lengths `from_m` and `to_m`: its arc length and the
    /// distance to it), visiting only the segments that overlap the window.
    pub fn project_between(&self, x_m: f64, y_m: f64, from_m: f64, to_m: f64) -> (f64, f64) {
        let mut best = (from_m.max(0.0).min(self.length_m()), f64::INFINITY);
        if self.points_m.len() < 2 {
            return best;
        }
        // The first segment that ends at or after `from_m`.
        let first = self.s_m.partition_point(|s| *s < from_m).saturating_sub(1);
        for i in first..self.points_m.len() - 1 {
            let (a, b) = (self.points_m[i], self.points_m[i + 1]);
            let s0 = self.s_m[i];
            if s0 > to_m {
                break;
            }
            let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
            // As `BasePath::project_between` computes it, to the bit.
            let len = dx.hypot(dy);
            let (lo, hi) = (from_m.max(s0), to_m.min(s0 + len));
            if len > 0.0 && lo <= hi {
                let t = (((x_m - a[0]) * dx + (y_m - a[1]) * dy) / (len * len))
                    .clamp((lo - s0) / len, (hi - s0) / len);
                let (px, py) = (a[0] + t * dx, a[1] + t * dy);
                let d = (x_m - px).hypot(y_m - py);
                if d < best.1 {
                    best = (s0 + t * len, d);
                }
            }
        }
        best
    }
}

/// A patrol path: a polyline the base walks.
#[derive(Clone, Debug, PartialEq)]
pub struct BasePath {
    /// Name, unique in its scene.
    pub name: String,
    /// Vertices, metres; at least two, consecutive ones distinct.
    pub points_m: Vec<[f64; 2]>,
}

impl BasePath {
    /// Total length, metres.
    pub fn length_m(&self) -> f64 {
        self.points_m
            .windows(2)
            .map(|w| (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]))
            .sum()
    }

    /// Poses every `spacing_m` of arc length from the start (the paper's
    /// `v_base · T_step`), heading along the segment each lies on; the end
    /// of the path is always the last pose. Returns an empty list for a
    /// non-positive spacing.
    pub fn discretize(&self, spacing_m: f64) -> Vec<Pose2> {
        if !(spacing_m > 0.0 && spacing_m.is_finite()) || self.points_m.len() < 2 {
            return Vec::new();
        }
        let total = self.length_m();
        let n = (total / spacing_m + 1e-9).floor() as usize;
        let mut out = Vec::with_capacity(n + 2);
        // One walk along the segments for all the poses, as pose_at finds
        // each (a pose_at per pose would walk from the start each time:
        // quadratic in a long path).
        let last_seg = self.points_m.len() - 2;
        let (mut i, mut s0) = (0, 0.0);
        let mut end = s0 + self.seg_len(0);
        for k in 0..=n {
            let s = k as f64 * spacing_m;
            while s > end && i < last_seg {
                i += 1;
                s0 = end;
                end = s0 + self.seg_len(i);
            }
            out.push(on_segment(&self.points_m[i..i + 2], s - s0));
        }
        let last = self.pose_at(total);
        let gap = out
            .last()
            .map(|p| (p.x_m - last.x_m).hypot(p.y_m - last.y_m))
            .unwrap_or(f64::INFINITY);
        if gap > 1e-6 {
            out.push(last);
        }
        out
    }

    /// Project a point onto the path: the arc length of the nearest point
    /// and the distance to it, metres.
    pub fn project(&self, x_m: f64, y_m: f64) -> (f64, f64) {
        let mut best = (0.0, f64::INFINITY);
        let mut s0 = 0.0;
        for w in self.points_m.windows(2) {
            let (dx, dy) = (w[1][0] - w[0][0], w[1][1] - w[0][1]);
            let len2 = dx * dx + dy * dy;
            let t = if len2 > 0.0 {
                (((x_m - w[0][0]) * dx + (y_m - w[0][1]) * dy) / len2).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let (px, py) = (w[0][0] + t * dx, w[0][1] + t * dy);
            let d = (x_m - px).hypot(y_m - py);
            if d < best.1 {
                best = (s0 + t * len2.sqrt(), d);
            }
            s0 += len2.sqrt();
        }
        best
    }

    /// Like [`BasePath::project`], but only onto the part of the path
    /// between arc lengths `from_m` and `to_m`: tracking progress from the
    /// last known arc length, so that where a path crosses or doubles back
    /// on itself the base is not taken to have jumped to the other pass.
    /// Allocation-free.
    pub fn project_between(&self, x_m: f64, y_m: f64, from_m: f64, to_m: f64) -> (f64, f64) {
        let mut best = (from_m.max(0.0).min(self.length_m()), f64::INFINITY);
        let mut s0 = 0.0;
        for w in self.points_m.windows(2) {
            let (dx, dy) = (w[1][0] - w[0][0], w[1][1] - w[0][1]);
            let len = dx.hypot(dy);
            let (lo, hi) = (from_m.max(s0), to_m.min(s0 + len));
            if len > 0.0 && lo <= hi {
                let t = (((x_m - w[0][0]) * dx + (y_m - w[0][1]) * dy) / (len * len))
                    .clamp((lo - s0) / len, (hi - s0) / len);
                let (px, py) = (w[0][0] + t * dx, w[0][1] + t * dy);
                let d = (x_m - px).hypot(y_m - py);
                if d < best.1 {
                    best = (s0 + t * len, d);
                }
            }
            s0 += len;
        }
        best
    }

    /// The path walked `laps` times over (at least once): each lap starts
    /// where the last ended, straight back to the first vertex if the path
    /// is open. A long patrol from a short path (soaks).
    pub fn repeated(&self, laps: usize) -> BasePath {
        let mut points_m = self.points_m.clone();
        for _ in 1..laps {
            for &p in &self.points_m {
                if points_m.last() != Some(&p) {
                    points_m.push(p);
                }
            }
        }
        BasePath {
            name: self.name.clone(),
            points_m,
        }
    }

    /// The first `len_m` of the path (the whole path if it is shorter).
    pub fn truncated(&self, len_m: f64) -> BasePath {
        let mut points_m = vec![self.points_m[0]];
        let mut left = len_m.max(0.0);
        for w in self.points_m.windows(2) {
            let len = (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]);
            if left >= len {
                points_m.push(w[1]);
                left -= len;
            } else {
                let t = left / len;
                if t > 0.0 {
                    points_m.push([
                        w[0][0] + t * (w[1][0] - w[0][0]),
                        w[0][1] + t * (w[1][1] - w[0][1]),
                    ]);
                }
                break;
            }
        }
        BasePath {
            name: self.name.clone(),
            points_m,
        }
    }

    /// The pose at arc length `s_m` (clamped to the path), heading along
    /// its segment: on the first segment that ends at or after `s_m`, at
    /// `s_m` less the arc length at the segment's start.
    pub fn pose_at(&self, s_m: f64) -> Pose2 {
        let n = self.points_m.len();
        if n < 2 {
            return Self::start_pose(&self.points_m);
        }
        let s = s_m.max(0.0);
        let (mut i, mut s0) = (0, 0.0);
        let mut end = s0 + self.seg_len(0);
        while s > end && i < n - 2 {
            i += 1;
            s0 = end;
            end = s0 + self.seg_len(i);
        }
        on_segment(&self.points_m[i..i + 2], s - s0)
    }

    fn seg_len(&self, i: usize) -> f64 {
        let (a, b) = (self.points_m[i], self.points_m[i + 1]);
        (b[0] - a[0]).hypot(b[1] - a[1])
    }

    fn start_pose(points_m: &[[f64; 2]]) -> Pose2 {
        let p = points_m.first().copied().unwrap_or([0.0, 0.0]);
        Pose2 {
            x_m: p[0],
            y_m: p[1],
            yaw_rad: 0.0,
        }
    }
}

/// The pose `left` along segment `w` (clamped to it), heading along it.
fn on_segment(w: &[[f64; 2]], left: f64) -> Pose2 {
    let (dx, dy) = (w[1][0] - w[0][0], w[1][1] - w[0][1]);
    let len = dx.hypot(dy);
    let t = if len > 0.0 {
        (left / len).clamp(0.0, 1.0)
    } else {
        0.0
    };
    Pose2 {
        x_m: w[0][0] + t * dx,
        y_m: w[0][1] + t * dy,
        yaw_rad: dy.atan2(dx),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_path_repeated_walks_each_lap_with_no_repeated_vertex() {
        let open = l_path();
        let (first, last) = (open.points_m[0], open.points_m[open.points_m.len() - 1]);
        let back = (first[0] - last[0]).hypot(first[1] - last[1]);
        let three = open.repeated(3);
        assert!((three.length_m() - (3.0 * open.length_m() + 2.0 * back)).abs() < 1e-9);
        assert!(three.points_m.windows(2).all(|w| w[0] != w[1]));
        assert_eq!(open.repeated(0).points_m, open.points_m);
        let mut closed = open.clone();
        closed.points_m.push(open.points_m[0]);
        let two = closed.repeated(2);
        assert!((two.length_m() - 2.0 * closed.length_m()).abs() < 1e-9);
        assert!(two.points_m.windows(2).all(|w| w[0] != w[1]));
    }

    /// The pose at an arc length is one thing, however it is found: the
    /// poses of `discretize` (one walk), `pose_at` (a walk from the start)
    /// and the index's (a binary search) are the same to the bit, at every
    /// pose and between, on a path of many laps and segments of odd length.
    #[test]
    fn discretize_pose_at_and_the_index_agree_to_the_bit() {
        let path = BasePath {
            name: "odd".into(),
            points_m: vec![[0.0, 0.0], [1.3, 0.1], [1.3, 2.7], [-0.4, 2.2], [0.1, 0.9]],
        }
        .repeated(40);
        let index = PathIndex::new(&path);
        assert_eq!(index.length_m().to_bits(), path.length_m().to_bits());
        let spacing = 0.37;
        let poses = path.discretize(spacing);
        assert!(poses.len() > 100);
        for (k, p) in poses.iter().enumerate().take(poses.len() - 1) {
            let s = k as f64 * spacing;
            assert_eq!(*p, path.pose_at(s), "pose {k}");
            assert_eq!(*p, index.pose_at(s), "pose {k}");
        }
        assert_eq!(poses.last(), Some(&path.pose_at(path.length_m())));
        // Between poses, at vertices, before the start and past the end.
        let mut s = -1.0;
        while s < path.length_m() + 1.0 {
            assert_eq!(path.pose_at(s), index.pose_at(s), "at {s}");
            s += 0.0913;
        }
        for v in 0..path.points_m.len() {
            let at: f64 = path.points_m[..=v]
                .windows(2)
                .map(|w| (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]))
                .sum();
            let (p, q) = (path.pose_at(at), index.pose_at(at));
            assert_eq!(p, q, "vertex {v}");
            let want = path.points_m[v];
            assert!(
                (p.x_m - want[0]).abs() < 1e-9 && (p.y_m - want[1]).abs() < 1e-9,
                "vertex {v}: {p:?}"
            );
        }
    }

    /// A path of two points is one segment, one of one point its start;
    /// and a pose that falls exactly on a vertex heads along the segment
    /// that ends there, however it is found.
    #[test]
    fn short_paths_and_poses_on_vertices() {
        let two = BasePath {
            name: "two".into(),
            points_m: vec![[0.0, 0.0], [2.0, 0.0]],
        };
        for p in [two.pose_at(1.0), PathIndex::new(&two).pose_at(1.0)] {
            assert_eq!((p.x_m, p.y_m), (1.0, 0.0));
        }
        let one = BasePath {
            name: "one".into(),
            points_m: vec![[3.0, 4.0]],
        };
        for p in [one.pose_at(1.0), PathIndex::new(&one).pose_at(1.0)] {
            assert_eq!((p.x_m, p.y_m, p.yaw_rad), (3.0, 4.0, 0.0));
        }
        // l_path's corner at 2 m is pose 4 at 0.5 m spacing: heading +x.
        let poses = l_path().discretize(0.5);
        assert_eq!(poses[4], l_path().pose_at(2.0));
        assert_eq!(
            (poses[4].x_m, poses[4].y_m, poses[4].yaw_rad),
            (2.0, 0.0, 0.0)
        );
    }

    fn l_path() -> BasePath {
        BasePath {
            name: "l".into(),
            points_m: vec![[0.0, 0.0], [2.0, 0.0], [2.0, 1.5]],
        }
    }

    #[test]
    fn spacing_and_headings() {
        let poses = l_path().discretize(1.0);
        // 3.5 m: poses at 0, 1, 2, 3 and the end at 3.5.
        assert_eq!(poses.len(), 5);
        assert!((poses[1].x_m - 1.0).abs() < 1e-12 && poses[1].yaw_rad.abs() < 1e-12);
        assert!((poses[3].y_m - 1.0).abs() < 1e-12);
        assert!((poses[3].yaw_rad - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        assert!((poses[4].y_m - 1.5).abs() < 1e-12);
        for w in poses.windows(2) {
            let d = (w[1].x_m - w[0].x_m).hypot(w[1].y_m - w[0].y_m);
            assert!(d <= 1.0 + 1e-9);
        }
    }

    #[test]
    fn exact_multiple_has_no_duplicate_end() {
        let poses = l_path().discretize(0.5);
        assert_eq!(poses.len(), 8);
    }

    #[test]
    fn projection_finds_arc_length_and_offset() {
        let p = l_path();
        let (s, d) = p.project(1.2, 0.3);
        assert!((s - 1.2).abs() < 1e-12 && (d - 0.3).abs() < 1e-12);
        let (s, d) = p.project(2.4, 1.0);
        assert!((s - 3.0).abs() < 1e-12 && (d - 0.4).abs() < 1e-12);
        let (s, _) = p.project(-1.0, 0.0);
        assert_eq!(s, 0.0);
    }

    #[test]
    fn windowed_projection_stays_on_its_pass() {
        // Out and back along the x axis: the two passes coincide.
        let p = BasePath {
            name: "back".into(),
            points_m: vec![[0.0, 0.0], [4.0, 0.0], [0.0, 0.0]],
        };
        let (s, _) = p.project(1.0, 0.1);
        assert!((s - 1.0).abs() < 1e-12);
        let (s, d) = p.project_between(1.0, 0.1, 5.0, 8.0);
        assert!((s - 7.0).abs() < 1e-12 && (d - 0.1).abs() < 1e-12);
        // Outside the window the nearest point is its end.
        let (s, _) = p.project_between(3.5, 0.0, 0.0, 2.0);
        assert!((s - 2.0).abs() < 1e-12);
    }

    #[test]
    fn truncation_keeps_the_first_metres() {
        let t = l_path().truncated(2.5);
        assert!((t.length_m() - 2.5).abs() < 1e-12);
        assert_eq!(t.points_m.last(), Some(&[2.0, 0.5]));
        assert_eq!(l_path().truncated(10.0), l_path());
    }

    #[test]
    fn bad_spacing_gives_nothing() {
        assert!(l_path().discretize(0.0).is_empty());
        assert!(l_path().discretize(f64::NAN).is_empty());
    }
}
