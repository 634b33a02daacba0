//! An independent check of a setpoint stream, written for the tests alone:
//! it shares no code with `lhvp-motion` (whose `SetpointChecker` the tick
//! and the mock arm run). Limits are read straight from the robot's files:
//! velocity, acceleration and jerk from `limits.toml`, positions from the
//! URDF's `<limit lower upper>`. Every stamped sample is checked against
//! them, and so are the finite differences between consecutive samples:
//! the change of position over the elapsed time (a velocity), of velocity
//! (an acceleration) and of acceleration (a jerk), so a stream whose
//! reported derivatives lie about its positions is caught too.

#![allow(dead_code)]

use std::path::Path;

/// One joint's limits.
#[derive(Clone, Copy, Debug)]
pub struct Lim {
    pub lower: f64,
    pub upper: f64,
    pub v: f64,
    pub a: f64,
    pub j: f64,
}

/// The limits of the joints named in `limits.toml`, in the URDF's order of
/// those joints (the chain's order for a serial arm). (A test's fixture: the
/// pure crates' fence on file IO is for their library code.)
#[allow(clippy::disallowed_methods)]
pub fn read_limits(urdf: &Path, limits_toml: &Path) -> Vec<Lim> {
    let urdf_text =
        std::fs::read_to_string(urdf).unwrap_or_else(|e| panic!("{}: {e}", urdf.display()));
    let toml_text = std::fs::read_to_string(limits_toml)
        .unwrap_or_else(|e| panic!("{}: {e}", limits_toml.display()));
    let t: toml::Table = toml::from_str(&toml_text).unwrap_or_else(|e| panic!("{e}"));
    let joints = t["joint"]
        .as_table()
        .unwrap_or_else(|| panic!("no [joint] table"));
    let num = |j: &toml::Value, k: &str| j[k].as_float().unwrap_or_else(|| panic!("{k} missing"));
    let attr = |s: &str, name: &str| -> f64 {
        let key = format!("{name}=\"");
        let at = s.find(&key).unwrap_or_else(|| panic!("no {name} in {s}")) + key.len();
        let end = s[at..]
            .find('"')
            .unwrap_or_else(|| panic!("unclosed {name}"))
            + at;
        s[at..end].parse().unwrap_or_else(|e| panic!("{name}: {e}"))
    };
    let mut out: Vec<(usize, Lim)> = Vec::new();
    for (name, j) in joints {
        let key = format!("<joint name=\"{name}\"");
        let at = urdf_text
            .find(&key)
            .unwrap_or_else(|| panic!("{name} not in the URDF"));
        let body = &urdf_text[at..];
        let body = &body[..body
            .find("</joint>")
            .unwrap_or_else(|| panic!("unclosed joint"))];
        let lim = &body[body
            .find("<limit")
            .unwrap_or_else(|| panic!("{name}: no <limit>"))..];
        out.push((
            at,
            Lim {
                lower: attr(lim, "lower"),
                upper: attr(lim, "upper"),
                v: num(j, "max_velocity_rps"),
                a: num(j, "max_acceleration_rps2"),
                j: num(j, "max_jerk_rps3"),
            },
        ));
    }
    out.sort_by_key(|(at, _)| *at);
    out.into_iter().map(|(_, l)| l).collect()
}

/// The Spot of `hw/spot/`.
pub fn spot_limits() -> Vec<Lim> {
    let hw = Path::new(env!("CARGO_MANIFEST_DIR")).join("../hw/spot");
    let hw = if hw.exists() {
        hw
    } else {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../hw/spot")
    };
    read_limits(&hw.join("robot.urdf"), &hw.join("limits.toml"))
}

/// A sample of the stream: time (s), position, velocity, acceleration.
#[derive(Clone, Debug)]
pub struct Sample {
    pub t_s: f64,
    pub q: Vec<f64>,
    pub qd: Vec<f64>,
    pub qdd: Vec<f64>,
}

/// What broke, and where.
#[derive(Clone, Debug, PartialEq)]
pub struct Broken {
    pub index: usize,
    pub joint: usize,
    pub what: &'static str,
    pub value: f64,
    pub limit: f64,
}

/// Check `stream` against `lims`, with a relative tolerance `rel` on the
/// dynamic limits (Ruckig's samples touch them), for stamps written to a
/// resolution of `t_res_s`. Returns every break.
pub fn check(stream: &[Sample], lims: &[Lim], rel: f64, t_res_s: f64) -> Vec<Broken> {
    let mut out = Vec::new();
    let mut push = |index, joint, what, value: f64, limit: f64| {
        // NaN breaks too.
        if value.abs().partial_cmp(&limit) != Some(std::cmp::Ordering::Less) && value.abs() != limit
        {
            out.push(Broken {
                index,
                joint,
                what,
                value,
                limit,
            });
        }
    };
    for (k, s) in stream.iter().enumerate() {
        assert_eq!(s.q.len(), lims.len(), "sample {k}: joint count");
        for (i, l) in lims.iter().enumerate() {
            let mid = 0.5 * (l.lower + l.upper);
            let half = 0.5 * (l.upper - l.lower) + 1e-9;
            push(k, i, "position", s.q[i] - mid, half);
            push(k, i, "velocity", s.qd[i], l.v * (1.0 + rel));
            push(k, i, "acceleration", s.qdd[i], l.a * (1.0 + rel));
        }
        if k == 0 {
            continue;
        }
        let p = &stream[k - 1];
        let dt = s.t_s - p.t_s;
        assert!(
            dt > 0.0,
            "sample {k}: time does not advance ({} -> {})",
            p.t_s,
            s.t_s
        );
        for (i, l) in lims.iter().enumerate() {
            // Mean-value bounds: a difference quotient over any interval is
            // a value the derivative took inside it.
            push(
                k,
                i,
                "position change",
                (s.q[i] - p.q[i]) / dt,
                l.v * (1.0 + rel) + 1e-9,
            );
            push(
                k,
                i,
                "velocity change",
                (s.qd[i] - p.qd[i]) / dt,
                l.a * (1.0 + rel) + 1e-9,
            );
            push(
                k,
                i,
                "jerk",
                (s.qdd[i] - p.qdd[i]) / dt,
                l.j * (1.0 + rel) + 1e-9,
            );
            // The reported velocity agrees with the positions: the
            // trapezoid rule over an interval is off by at most j·dt³/12
            // (its error term), plus what the stamps' rounding hides.
            let trap = 0.5 * (s.qd[i] + p.qd[i]) * dt;
            let slack = l.j * dt * dt * dt / 12.0 + l.v * t_res_s + 1e-12;
            push(
                k,
                i,
                "position vs velocity",
                (s.q[i] - p.q[i]) - trap,
                slack * (1.0 + rel),
            );
        }
    }
    out
}

/// True when every joint's velocity and acceleration are zero.
pub fn at_rest(s: &Sample) -> bool {
    s.qd.iter().chain(&s.qdd).all(|v| *v == 0.0)
}

/// The last line of a `setpoints.csv` that says where and why it ends.
pub fn csv_trailer(text: &str) -> Option<&str> {
    text.lines().last().filter(|l| l.starts_with('#'))
}

/// Parse a `setpoints.csv` (t, q…, qd…, qdd…) of a `dof`-joint arm.
pub fn parse_csv(text: &str, dof: usize) -> Vec<Sample> {
    let mut lines = text.lines().filter(|l| !l.starts_with('#'));
    // A `#` line may only be the last: where and why the file ends.
    if let Some(i) = text.lines().position(|l| l.starts_with('#')) {
        assert_eq!(i + 1, text.lines().count(), "a # line before the last");
    }
    let header = lines
        .next()
        .unwrap_or_else(|| panic!("empty setpoints.csv"));
    assert_eq!(header.split(',').count(), 1 + 3 * dof, "header {header}");
    lines
        .map(|l| {
            let v: Vec<f64> = l
                .split(',')
                .map(|x| x.parse().unwrap_or_else(|e| panic!("{x}: {e}")))
                .collect();
            assert_eq!(v.len(), 1 + 3 * dof, "row {l}");
            Sample {
                t_s: v[0],
                q: v[1..1 + dof].to_vec(),
                qd: v[1 + dof..1 + 2 * dof].to_vec(),
                qdd: v[1 + 2 * dof..].to_vec(),
            }
        })
        .collect()
}
