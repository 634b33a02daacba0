//! What each fuzz target does with its bytes, shared by the targets
//! (`fuzz/fuzz_targets/`) and the regression test that replays every kept
//! case (`tests/tests/fuzz_cases.rs`). Each returns normally or panics on a
//! broken promise; an error from the code under test is a normal return.
// `msgs` reads a plain-data payload from raw bytes.
#![allow(unsafe_code)]

use lhvp_msgs::{JointSetpointMsg, JointStateMsg, OdometryMsg};
use lhvp_runtime::Validator;

/// The payload `T` from the first bytes (any bit pattern is a valid `T`:
/// integers and floats only).
fn payload<T: Copy>(bytes: &[u8]) -> Option<T> {
    (bytes.len() >= size_of::<T>()).then(|| {
        // SAFETY: `T` is a `repr(C)` struct of integers and floats, for
        // which every bit pattern is valid; the read is unaligned and
        // within `bytes`.
        unsafe { std::ptr::read_unaligned(bytes.as_ptr().cast::<T>()) }
    })
}

/// Raw bytes as each IPC payload, through validation: what passes is
/// finite, sized and not from the future.
pub fn msgs(data: &[u8]) {
    let Some((&dof, rest)) = data.split_first() else {
        return;
    };
    let dof = usize::from(dof % 10);
    let now = 1_000_000_000;
    let mut v = Validator::new(dof, lhvp_runtime::validate::MAX_FUTURE_SKEW_NS);
    for chunk in rest.chunks(size_of::<JointSetpointMsg>()) {
        if let Some(m) = payload::<OdometryMsg>(chunk)
            && let Ok(o) = v.from_source(chunk.len() as u128).odometry(&m, now)
        {
            assert!(o.pose.x_m.is_finite() && o.pose.y_m.is_finite());
            assert!(o.stamp.0 <= now);
        }
        if let Some(m) = payload::<JointStateMsg>(chunk)
            && let Ok(j) = v.joint_state(&m, now)
        {
            assert!(j.q.len() == dof && j.q.is_finite() && j.qd.is_finite());
            assert!(j.stamp.0 <= now);
        }
        if let Some(m) = payload::<JointSetpointMsg>(chunk)
            && let Ok(s) = v.setpoint(&m, now)
        {
            assert!(s.q.len() == dof && s.is_finite());
        }
    }
}

fn scratch(what: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!(
        "lhvp-fuzz-{what}-{}-{:?}",
        std::process::id(),
        std::thread::current().id()
    ));
    let _ = std::fs::create_dir_all(&dir);
    dir
}

/// Bytes as a scene file: an error or a scene.
pub fn scene_toml(data: &[u8]) {
    let file = scratch("scene").join("scene.toml");
    if std::fs::write(&file, data).is_ok() {
        let _ = lhvp_io::load_scene(&file.to_string_lossy());
    }
}

const LIMITS: &str = include_str!("../hw/spot/limits.toml");
const CAMERA: &str = include_str!("../hw/spot/camera.toml");

/// The bytes before the first NUL and those after it (all, and none, when
/// there is no NUL).
fn split_at_nul(data: &[u8]) -> (&[u8], &[u8]) {
    match data.iter().position(|b| *b == 0) {
        Some(i) => (&data[..i], &data[i + 1..]),
        None => (data, &[]),
    }
}

/// Bytes as a robot: up to the first NUL its robot.toml, after it the URDF
/// it names (the built-in Spot's limits and camera files beside them).
pub fn robot(data: &[u8]) {
    let dir = scratch("robot");
    let (toml, urdf) = split_at_nul(data);
    let ok = std::fs::write(dir.join("robot.toml"), toml).is_ok()
        && std::fs::write(dir.join("robot.urdf"), urdf).is_ok()
        && std::fs::write(dir.join("limits.toml"), LIMITS).is_ok()
        && std::fs::write(dir.join("camera.toml"), CAMERA).is_ok();
    if ok {
        let _ = lhvp_io::load_robot(Some(&dir.join("robot.toml")));
    }
}

/// Bytes as an OBJ and as an STL: parts or an error; a part's triangles
/// index its vertices or it is refused.
pub fn mesh(data: &[u8]) {
    use lhvp_world::mesh::{Part, parse_obj, parse_stl};
    for parts in [parse_obj(data), parse_stl(data)].into_iter().flatten() {
        for p in parts {
            if let Ok(m) = Part::new(p.vertices, p.triangles) {
                let _ = m.area();
                let _ = m.is_closed();
                let _ = m.welded();
            }
        }
    }
}

/// Bytes as a recording, read and replayed as `lhvp replay` does.
pub fn recording(data: &[u8]) {
    if let Ok(rec) = lhvp_record::record::read_recording(data) {
        let _ = lhvp_record::replay::replay(&rec);
    }
}

/// Bytes as a scene file that names a mesh, and the mesh file it names: up
/// to the first NUL the scene.toml, after it the mesh, written as both
/// `mesh.obj` and `mesh.stl` beside it. Extents, counts, degenerate and
/// huge meshes: an error or a scene, within the fuzzer's memory limit.
pub fn scene_mesh(data: &[u8]) {
    let dir = scratch("scene-mesh");
    let (toml, mesh) = split_at_nul(data);
    let ok = std::fs::write(dir.join("scene.toml"), toml).is_ok()
        && std::fs::write(dir.join("mesh.obj"), mesh).is_ok()
        && std::fs::write(dir.join("mesh.stl"), mesh).is_ok();
    if ok {
        let _ = lhvp_io::load_scene(&dir.join("scene.toml").to_string_lossy());
    }
}

/// The recording a run killed inside a chunk leaves (its header the
/// writer's placeholders, its last record cut), as `lhvp replay --partial`
/// reads it.
const CRASHED: &[u8] = include_bytes!("fixtures/killed-60k-into-its-second-chunk.mcap");

/// A crashed run's recording, changed as the bytes say: the first four
/// (little-endian) where it is cut, then each five (four for where, one
/// to xor there) a byte flipped. Read and replayed as `lhvp replay` does.
pub fn recording_crashed(data: &[u8]) {
    let mut file = CRASHED.to_vec();
    let (cut, flips) = match data.split_first_chunk::<4>() {
        Some((c, rest)) => (u32::from_le_bytes(*c) as usize % (file.len() + 1), rest),
        None => (file.len(), data),
    };
    for f in flips.chunks_exact(5) {
        let at = u32::from_le_bytes([f[0], f[1], f[2], f[3]]) as usize % file.len();
        file[at] ^= f[4];
    }
    file.truncate(cut);
    recording(&file);
}

/// For the recording targets: `read_recording` catches a panic of the MCAP
/// reader (third-party code that indexes by lengths from the file) and
/// returns an error, as `lhvp replay` then says. libFuzzer's panic hook
/// aborts on any panic, caught or not, so it is replaced by a silent one: a
/// panic that escapes (this project's own decoding or replay) still reaches
/// libFuzzer's wrapper, which aborts and reports it.
pub fn quiet_panics() {
    static QUIET: std::sync::Once = std::sync::Once::new();
    QUIET.call_once(|| std::panic::set_hook(Box::new(|_| {})));
}
