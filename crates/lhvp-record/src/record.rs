//! Recording, off the tick: every tick's inputs and outputs, and every plan
//! the tick was handed, into `recording.mcap`; and, from the same stream,
//! the run's `setpoints.csv` and `camera_poses.csv`.
//!
//! The tick pushes a fixed-size [`TickRecord`] into a wait-free ring; the
//! recorder thread encodes it ([`crate::wire`]) and writes it. Plans come
//! from the worker over a channel and are written just before the first
//! tick that was handed them, so the file's order follows the tick's alone
//! and two runs of the same inputs write the same bytes.
//!
//! Topics (message encoding [`ENCODING`], no schema):
//! - `/lhvp/init`: one [`ExecInit`], everything a replay needs to rebuild
//!   the executor;
//! - `/lhvp/plan`: a [`PlanRecord`] per plan handed to the tick;
//! - `/lhvp/tick`: a [`TickRecord`] per tick, log time = the tick's `now`.

use std::collections::BTreeMap;
use std::io::{Seek, Write};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, RecvTimeoutError};
use std::time::Duration;

use lhvp_kin::{Iso3, JointVec, Robot};
use lhvp_plan::PlannedView;
use lhvp_plan::candidates::base_iso;
use rtrb::Consumer;

use crate::foxglove::FoxgloveOut;
use crate::wire::{Dec, Enc, ExecInit, PlanRecord, Wire, WireError};
use lhvp_exec::executor::{ExecOutput, PlanRequest, Trigger};
use lhvp_exec::tick::TickInput;
use lhvp_exec::worker::PlanLog;

/// Message encoding of every topic.
pub const ENCODING: &str = "lhvp-wire-v4";
/// Topic of the executor's settings.
pub const TOPIC_INIT: &str = "/lhvp/init";
/// Topic of the plans handed to the tick.
pub const TOPIC_PLAN: &str = "/lhvp/plan";
/// Topic of the ticks.
pub const TOPIC_TICK: &str = "/lhvp/tick";

/// One tick as recorded.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TickRecord {
    /// What the tick read.
    pub input: TickInput,
    /// The request id of the plan handed to it, if any.
    pub delivered: Option<u64>,
    /// What it gave.
    pub output: ExecOutput,
}

impl Wire for TickRecord {
    fn put(&self, e: &mut Enc<'_>) {
        self.input.put(e);
        self.delivered.put(e);
        self.output.put(e);
    }
    fn get(d: &mut Dec<'_>) -> Result<Self, WireError> {
        Ok(TickRecord {
            input: TickInput::get(d)?,
            delivered: Option::get(d)?,
            output: ExecOutput::get(d)?,
        })
    }
}

/// Why a recording could not be written or read.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    /// Writing a file failed.
    #[error("{file}: {why}")]
    Io {
        /// The file.
        file: String,
        /// What the OS said.
        why: String,
    },
    /// The MCAP layer failed.
    #[error("MCAP: {0}")]
    Mcap(String),
    /// A payload did not decode.
    #[error("topic {topic}, message {index}: {err}")]
    Wire {
        /// Topic.
        topic: &'static str,
        /// Message index on it.
        index: u64,
        /// The decoding error.
        err: WireError,
    },
    /// Something a recording must hold is missing.
    #[error("{0}")]
    Missing(String),
}

/// The MCAP error with its causes: `McapError::Io` says only "I/O error",
/// and the OS's reason (e.g. "No space left on device") is its source.
pub(crate) fn mcap_err(e: mcap::McapError) -> RecordError {
    let mut why = e.to_string();
    let mut cause = std::error::Error::source(&e);
    while let Some(c) = cause {
        why.push_str(": ");
        why.push_str(&c.to_string());
        cause = c.source();
    }
    RecordError::Mcap(why)
}

/// A camera frame of the executed trajectory.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CameraFrame {
    /// Time, s.
    pub t_s: f64,
    /// Camera optical frame in `map`.
    pub pose: Iso3,
    /// A planned view (not a stream frame).
    pub viewpoint: bool,
}

/// A setpoint sent outside the tick (the brake after a panic on the tick),
/// for `setpoints.csv`.
#[derive(Clone, Copy, Debug)]
pub struct SetpointRow {
    /// Time, s, on the tick's time base.
    pub t_s: f64,
    /// The setpoint.
    pub sp: lhvp_motion::Setpoint,
}

/// Where the recorder writes.
pub struct RecorderJob<'a, W: Write + Seek> {
    /// The MCAP file.
    pub mcap: W,
    /// `setpoints.csv`, if wanted.
    pub setpoints: Option<Box<dyn Write + Send + 'a>>,
    /// Setpoints sent after the tick's last record (the brake after a panic
    /// on the tick), written to `setpoints.csv` after every tick's.
    pub late_setpoints: Option<Consumer<SetpointRow>>,
    /// Rows written to `setpoints.csv` so far, for a caller that outlives a
    /// recorder that died.
    pub setpoint_rows: Option<&'a AtomicU64>,
    /// `camera_poses.csv`, if wanted.
    pub camera_poses: Option<Box<dyn Write + Send + 'a>>,
    /// The robot, for the camera poses.
    pub robot: &'a Robot,
    /// The executor's settings (the first message).
    pub init: ExecInit,
    /// Run metadata (scene, path, method, seed, …), as an MCAP metadata
    /// record named `lhvp`.
    pub metadata: BTreeMap<String, String>,
    /// Plans to reserve room for, resident before the start (more are
    /// taken, with an allocation each).
    pub expected_plans: usize,
    /// The run's start on the wall clock, ns since the epoch: every log
    /// time is this plus the tick's time.
    pub start_unix_ns: u64,
    /// The Foxglove channels, if wanted.
    pub foxglove: Option<crate::foxglove::FoxgloveJob<'a>>,
}

/// What the run's files need of a plan once it is recorded: its times and
/// the view it committed. The rest goes into the recording only, so the
/// recorder's memory does not grow with the plans' windows and
/// trajectories.
#[derive(Clone, Debug, PartialEq)]
pub struct PlanDone {
    /// The request.
    pub request: PlanRequest,
    /// Time spent planning views, ns.
    pub plan_ns: u64,
    /// Time spent computing the motion, ns.
    pub motion_ns: u64,
    /// The committed view (the window's first), if any.
    pub view: Option<PlannedView>,
    /// Views in the window planned.
    pub window_len: usize,
    /// Its motion passes through the view.
    pub passes_through: bool,
}

/// What the recorder saw.
pub struct Recorded<W> {
    /// The MCAP sink, finished.
    pub mcap: W,
    /// Ticks written.
    pub ticks: u64,
    /// Every plan the worker logged, in request order.
    pub plans: Vec<PlanDone>,
}

struct Sink<'a> {
    file: &'static str,
    w: Option<Box<dyn Write + Send + 'a>>,
}

impl Sink<'_> {
    fn line(&mut self, s: &str) -> Result<(), RecordError> {
        if let Some(w) = &mut self.w {
            w.write_all(s.as_bytes())
                .and_then(|_| w.write_all(b"\n"))
                .map_err(|e| RecordError::Io {
                    file: self.file.into(),
                    why: e.to_string(),
                })?;
        }
        Ok(())
    }
    fn flush(&mut self) -> Result<(), RecordError> {
        if let Some(w) = &mut self.w {
            w.flush().map_err(|e| RecordError::Io {
                file: self.file.into(),
                why: e.to_string(),
            })?;
        }
        Ok(())
    }
}

/// One row of `setpoints.csv`.
fn setpoint_row(
    to: &mut Sink<'_>,
    line: &mut String,
    t_s: f64,
    sp: &lhvp_motion::Setpoint,
) -> Result<(), RecordError> {
    line.clear();
    line.push_str(&format!("{t_s:.6}"));
    for v in [&sp.q, &sp.qd, &sp.qdd] {
        for x in v.as_slice() {
            line.push_str(&format!(",{x}"));
        }
    }
    to.line(line)
}

/// The last line of a `setpoints.csv` that does not hold every setpoint
/// sent: where it ends and why. It starts with `#`, as a comment to CSV
/// readers that take them (`pandas.read_csv(comment="#")`).
pub fn setpoints_trailer(rows: u64, sent: u64, why: &str) -> String {
    format!(
        "# setpoints.csv ends here: the {rows} rows above are {rows} of the {sent} setpoints sent; the last {} are not in this file: {why}",
        sent.saturating_sub(rows)
    )
}

/// The header of `setpoints.csv` for `dof` joints.
pub fn setpoints_header(dof: usize) -> String {
    let mut h = String::from("t_s");
    for p in ["q", "qd", "qdd"] {
        for i in 0..dof {
            h.push_str(&format!(",{p}{i}"));
        }
    }
    h
}

/// The header of `camera_poses.csv`.
pub const CAMERA_POSES_HEADER: &str = "t_s,x_m,y_m,z_m,qw,qx,qy,qz,viewpoint";

/// A line of `camera_poses.csv` that is not a camera pose.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("camera_poses.csv line {line}: {why}")]
pub struct CameraPosesError {
    /// Line number, from 1.
    pub line: usize,
    /// What is wrong.
    pub why: String,
}

/// Read `camera_poses.csv` back (`t_s,x_m,y_m,z_m,qw,qx,qy,qz,viewpoint`,
/// as [`run_recorder`] writes it: every value exact): nine finite fields a
/// line, a unit quaternion.
pub fn read_camera_poses(text: &str) -> Result<Vec<CameraFrame>, CameraPosesError> {
    let mut lines = text.lines().enumerate();
    match lines.next() {
        Some((_, h)) if h.trim() == CAMERA_POSES_HEADER => {}
        other => {
            return Err(CameraPosesError {
                line: 1,
                why: format!(
                    "header {:?}, expected `{CAMERA_POSES_HEADER}`",
                    other.map(|(_, h)| h).unwrap_or("")
                ),
            });
        }
    }
    let mut out = Vec::new();
    for (i, l) in lines {
        if l.trim().is_empty() {
            continue;
        }
        let bad = |why: String| CameraPosesError { line: i + 1, why };
        let v: Vec<f64> = l
            .split(',')
            .map(|x| x.trim().parse::<f64>())
            .collect::<Result<_, _>>()
            .map_err(|e| bad(format!("{e}")))?;
        if v.len() != 9 {
            return Err(bad(format!("{} fields, expected 9", v.len())));
        }
        if v.iter().any(|x| !x.is_finite()) {
            return Err(bad("a value is not finite".into()));
        }
        let q = nalgebra::Quaternion::new(v[4], v[5], v[6], v[7]);
        if (q.norm() - 1.0).abs() > 1e-3 {
            return Err(bad(format!("quaternion of norm {}", q.norm())));
        }
        out.push(CameraFrame {
            t_s: v[0],
            pose: Iso3::from_parts(
                nalgebra::Translation3::new(v[1], v[2], v[3]),
                nalgebra::UnitQuaternion::from_quaternion(q),
            ),
            viewpoint: v[8] != 0.0,
        });
    }
    Ok(out)
}

/// The MCAP writer (zstd chunks), the replay channels, the run's metadata
/// and the executor's settings as the first message; the plan and tick
/// channels' ids.
fn open_mcap<W: Write + Seek>(
    w: W,
    metadata: &BTreeMap<String, String>,
    init: &ExecInit,
    start_unix_ns: u64,
) -> Result<(mcap::Writer<W>, [u16; 2]), RecordError> {
    let mut mcap = mcap::WriteOptions::new()
        .compression(Some(mcap::Compression::Zstd))
        .library("lhvp")
        .profile("")
        .create(w)
        .map_err(mcap_err)?;
    let no_meta = BTreeMap::new();
    let mut channel = |topic| {
        mcap.add_channel(0, topic, ENCODING, &no_meta)
            .map_err(mcap_err)
    };
    let ch_init = channel(TOPIC_INIT)?;
    let ids = [channel(TOPIC_PLAN)?, channel(TOPIC_TICK)?];
    mcap.write_metadata(&mcap::records::Metadata {
        name: "lhvp".into(),
        metadata: metadata.clone(),
    })
    .map_err(mcap_err)?;
    let mut buf = Vec::with_capacity(4096);
    init.put(&mut Enc(&mut buf));
    let header = mcap::records::MessageHeader {
        channel_id: ch_init,
        sequence: 0,
        log_time: start_unix_ns,
        publish_time: start_unix_ns,
    };
    mcap.write_to_known_channel(&header, &buf)
        .map_err(mcap_err)?;
    Ok((mcap, ids))
}

/// Run the recorder until `stop` is set and the ring is empty. Every write
/// is flushed at the end, also when a write fails midway: what was written
/// up to the fault stays readable.
pub fn run_recorder<W: Write + Seek>(
    mut job: RecorderJob<'_, W>,
    mut ticks: Consumer<TickRecord>,
    plans: Receiver<PlanLog>,
    stop: &AtomicBool,
) -> Result<Recorded<W>, RecordError> {
    let start = job.start_unix_ns;
    let (mut mcap, [ch_plan, ch_tick]) = open_mcap(job.mcap, &job.metadata, &job.init, start)?;
    let mut buf = Vec::with_capacity(4096);
    let header = |channel_id, sequence, t: u64| mcap::records::MessageHeader {
        channel_id,
        sequence,
        log_time: start.saturating_add(t),
        publish_time: start.saturating_add(t),
    };

    let dof = job.init.limits.len();
    let mut fox = match job.foxglove {
        Some(f) => {
            let mut out = FoxgloveOut::new(&mut mcap, f, job.robot, job.init.cfg.tick_hz, start)?;
            out.set_camera_rate(job.init.cfg.camera_rate_hz);
            out.start(&mut mcap)?;
            Some(out)
        }
        None => None,
    };
    let mut setpoints = Sink {
        file: "setpoints.csv",
        w: job.setpoints,
    };
    let mut cameras = Sink {
        file: "camera_poses.csv",
        w: job.camera_poses,
    };
    setpoints.line(&setpoints_header(dof))?;
    cameras.line(CAMERA_POSES_HEADER)?;

    // Plans logged and not yet written; of every plan, what the run's files
    // need; the last plan written (they are handed over in request order).
    let mut logs: BTreeMap<u64, PlanLog> = BTreeMap::new();
    let mut done: Vec<PlanDone> = lhvp_tick_alloc::resident_vec(job.expected_plans);
    let mut last_written: Option<u64> = None;
    let mut last_q: Option<JointVec> = None;
    let (mut n_ticks, mut n_plans) = (0u64, 0u32);
    let mut line = String::with_capacity(512);
    let mut result = Ok(());
    'run: loop {
        let rec = match ticks.pop() {
            Ok(r) => r,
            Err(_) => {
                if stop.load(Ordering::Acquire) && ticks.is_empty() {
                    break;
                }
                std::thread::sleep(Duration::from_micros(200));
                continue;
            }
        };
        let t = rec.input.now.0;
        if let Some(id) = rec.delivered
            && last_written.is_none_or(|w| id > w)
        {
            // The worker logs a plan before handing it over, so it is here
            // or on its way.
            while !logs.contains_key(&id) {
                match plans.recv_timeout(Duration::from_secs(10)) {
                    Ok(l) => {
                        done.push(plan_done(&l));
                        logs.insert(l.request.id, l);
                    }
                    Err(RecvTimeoutError::Timeout | RecvTimeoutError::Disconnected) => {
                        result = Err(RecordError::Missing(format!(
                            "the plan for request {id} was handed to tick {} but never logged",
                            rec.output.core.tick
                        )));
                        break 'run;
                    }
                }
            }
            if let Some(mut l) = logs.remove(&id) {
                if let Some(f) = fox.as_mut()
                    && let Err(e) = f.plan(&mut mcap, t, &l)
                {
                    result = Err(e);
                    break;
                }
                let p = plan_record(&mut l);
                buf.clear();
                p.put(&mut Enc(&mut buf));
                if let Err(e) = mcap.write_to_known_channel(&header(ch_plan, n_plans, t), &buf) {
                    result = Err(mcap_err(e));
                    break;
                }
                n_plans += 1;
                last_written = Some(id);
                // Those logged before it were never handed to the tick.
                logs.retain(|&k, _| k > id);
            }
        }
        buf.clear();
        rec.put(&mut Enc(&mut buf));
        if let Err(e) = mcap.write_to_known_channel(&header(ch_tick, n_ticks as u32, t), &buf) {
            result = Err(mcap_err(e));
            break;
        }
        n_ticks += 1;

        let t_s = rec.input.now.secs();
        if rec.output.core.publish {
            if let Err(e) = setpoint_row(&mut setpoints, &mut line, t_s, &rec.output.core.setpoint)
            {
                result = Err(e);
                break;
            }
            if let Some(n) = job.setpoint_rows {
                n.fetch_add(1, Ordering::Release);
            }
        }
        if let Some(j) = rec.input.joints.filter(|j| j.q.is_finite()) {
            last_q = Some(j.q);
        }
        if let Some(f) = fox.as_mut()
            && let Err(e) = f.tick(&mut mcap, &rec, last_q.as_ref(), job.robot)
        {
            result = Err(e);
            break;
        }
        if let Some(row) = camera_row(&rec, last_q.as_ref(), job.robot)
            && let Err(e) = cameras.line(&row)
        {
            result = Err(e);
            break;
        }
    }
    // The setpoints sent after the last tick, in order, after its.
    if let Some(late) = job.late_setpoints.as_mut()
        && result.is_ok()
    {
        while let Ok(r) = late.pop() {
            if let Err(e) = setpoint_row(&mut setpoints, &mut line, r.t_s, &r.sp) {
                result = Err(e);
                break;
            }
            if let Some(n) = job.setpoint_rows {
                n.fetch_add(1, Ordering::Release);
            }
        }
    }
    // Whatever happened, close the files so they hold everything so far.
    while let Ok(l) = plans.try_recv() {
        done.push(plan_done(&l));
    }
    done.sort_by_key(|p| p.request.id);
    let f1 = setpoints.flush();
    let f2 = cameras.flush();
    let fin = mcap.finish().map_err(mcap_err);
    result?;
    f1?;
    f2?;
    fin?;
    Ok(Recorded {
        mcap: mcap.into_inner(),
        ticks: n_ticks,
        plans: done,
    })
}

/// A plan's record in the recording. Its trajectory is taken out of the
/// log: the plan goes into the recording and nowhere else (kept in the log,
/// its trajectory grew the process by ~200 kB a plan, 60 MB over a
/// 10-minute real-clock soak, and its window by ~1 kB).
fn plan_record(l: &mut PlanLog) -> PlanRecord {
    let first = l.window.views.first();
    PlanRecord {
        request: l.request.id,
        at_tick: l.request.at_tick,
        status: l.status,
        step: first.map(|v| v.step).unwrap_or(0),
        target: first.map(|v| v.q).unwrap_or(JointVec::zeros(0)),
        duration_s: l.duration_s,
        samples: std::mem::take(&mut l.samples),
        pass_index: l.pass_index as u64,
    }
}

/// The `camera_poses.csv` row of a tick that triggered the camera: the
/// camera's pose from the odometry and the last finite joint state `q`
/// (none without both, or with a non-finite base pose).
fn camera_row(rec: &TickRecord, q: Option<&JointVec>, robot: &Robot) -> Option<String> {
    let (Some(o), Some(q)) = (rec.input.odom, q) else {
        return None;
    };
    if rec.output.trigger == Trigger::None
        || !(o.pose.x_m.is_finite() && o.pose.y_m.is_finite() && o.pose.yaw_rad.is_finite())
    {
        return None;
    }
    let pose = base_iso(&o.pose) * robot.chain.fk(q);
    let viewpoint = rec.output.trigger == Trigger::View;
    let (p, r) = (pose.translation.vector, pose.rotation);
    Some(format!(
        "{:.6},{},{},{},{},{},{},{},{}",
        rec.input.now.secs(),
        p.x,
        p.y,
        p.z,
        r.w,
        r.i,
        r.j,
        r.k,
        viewpoint as u8
    ))
}

fn plan_done(l: &PlanLog) -> PlanDone {
    PlanDone {
        request: l.request,
        plan_ns: l.plan_ns,
        motion_ns: l.motion_ns,
        view: l.window.views.first().cloned(),
        window_len: l.window.views.len(),
        passes_through: l.passes_through(),
    }
}

/// A recording read back.
pub struct Recording {
    /// The executor's settings.
    pub init: ExecInit,
    /// Plans by request id.
    pub plans: BTreeMap<u64, PlanRecord>,
    /// Ticks, in order, with the exact bytes of each output.
    pub ticks: Vec<(TickRecord, Vec<u8>)>,
    /// Run metadata.
    pub metadata: BTreeMap<String, String>,
    /// Set when the file ends early (a run that stopped at a fault): the
    /// messages before it were read.
    pub truncated: Option<String>,
}

/// The fields of an MCAP record, as far as their lengths go.
#[derive(Clone, Copy)]
enum Field {
    U16,
    U32,
    U64,
    /// A `u32` length, then that many bytes (strings and byte arrays).
    Bytes32,
    /// A `u64` length, then that many bytes.
    Bytes64,
    /// A `u32` byte length, then string pairs filling it.
    StrMap,
    /// A `u32` byte length, then entries of this many bytes filling it
    /// exactly (the reader reads whole entries, past a length that is not
    /// a multiple).
    Table(usize),
}

/// Every length prefix in a recording fits where it stands, chunks are
/// uncompressed (lhvp writes them so), all before the MCAP reader sees the
/// bytes: it allocates what a string's length prefix says before reading
/// it, so a few bytes claiming 4 GB would be 4 GB.
fn check_mcap_lengths(bytes: &[u8]) -> Result<(), String> {
    if !bytes.starts_with(mcap::MAGIC) {
        return Err("not an MCAP file (no magic)".into());
    }
    check_records(&bytes[mcap::MAGIC.len()..], true)
}

fn check_records(mut b: &[u8], top: bool) -> Result<(), String> {
    use Field::*;
    use mcap::records::op;
    while b.len() >= 9 {
        let opcode = b[0];
        let len = u64::from_le_bytes(b[1..9].try_into().unwrap_or([0; 8]));
        let rest = &b[9..];
        let Some(body) = usize::try_from(len).ok().and_then(|n| rest.get(..n)) else {
            if !top {
                return Err(format!("record 0x{opcode:02x} runs past its chunk"));
            }
            // Ends early: the reader reports a truncated file, but it reads
            // what there is of a chunk first, so that part must hold; and a
            // length no file could hold makes it overflow.
            if len > 1 << 40 {
                return Err(format!(
                    "record 0x{opcode:02x}: a length of {len} bytes, beyond any recording"
                ));
            }
            if opcode == op::CHUNK {
                check_partial_chunk(rest)?;
            }
            return Ok(());
        };
        let fields: &[Field] = match opcode {
            op::HEADER => &[Bytes32, Bytes32],
            op::SCHEMA => &[U16, Bytes32, Bytes32, Bytes32],
            op::CHANNEL => &[U16, U16, Bytes32, Bytes32, StrMap],
            op::CHUNK => &[U64, U64, U64, U32, Bytes32, Bytes64],
            op::MESSAGE_INDEX => &[U16, Table(16)],
            op::CHUNK_INDEX => &[U64, U64, U64, U64, Table(10), U64, Bytes32, U64, U64],
            op::ATTACHMENT => &[U64, U64, Bytes32, Bytes32, Bytes64, U32],
            op::ATTACHMENT_INDEX => &[U64, U64, U64, U64, U64, Bytes32, Bytes32],
            op::STATISTICS => &[U64, U16, U32, U32, U32, U32, U64, U64, Table(10)],
            op::METADATA => &[Bytes32, StrMap],
            op::METADATA_INDEX => &[U64, U64, Bytes32],
            _ => &[],
        };
        let mut at = 0usize;
        let mut parts: Vec<&[u8]> = Vec::new();
        for f in fields {
            let take = |at: &mut usize, n: usize| -> Result<&[u8], String> {
                let v = body.get(*at..at.saturating_add(n)).ok_or_else(|| {
                    format!("record 0x{opcode:02x}: a field runs past the record")
                })?;
                *at += n;
                Ok(v)
            };
            let prefix = |at: &mut usize, n: usize| -> Result<usize, String> {
                let v = take(at, n)?;
                let mut w = [0u8; 8];
                w[..n].copy_from_slice(v);
                usize::try_from(u64::from_le_bytes(w))
                    .map_err(|_| format!("record 0x{opcode:02x}: a length beyond memory"))
            };
            match *f {
                U16 => drop(take(&mut at, 2)?),
                U32 => drop(take(&mut at, 4)?),
                U64 => drop(take(&mut at, 8)?),
                Bytes32 => {
                    let n = prefix(&mut at, 4)?;
                    parts.push(take(&mut at, n)?);
                }
                Table(entry) => {
                    let n = prefix(&mut at, 4)?;
                    if n % entry != 0 {
                        return Err(format!(
                            "record 0x{opcode:02x}: a table of {n} bytes, not whole entries of {entry}"
                        ));
                    }
                    take(&mut at, n)?;
                }
                Bytes64 => {
                    let n = prefix(&mut at, 8)?;
                    parts.push(take(&mut at, n)?);
                }
                StrMap => {
                    let n = prefix(&mut at, 4)?;
                    let mut m = take(&mut at, n)?;
                    while !m.is_empty() {
                        for _ in 0..2 {
                            let k = m
                                .get(..4)
                                .map(|v| {
                                    u32::from_le_bytes(v.try_into().unwrap_or([0; 4])) as usize
                                })
                                .ok_or("a metadata entry runs past its map")?;
                            m = m
                                .get(4 + k..)
                                .ok_or("a metadata string runs past its map")?;
                        }
                    }
                }
            }
        }
        if opcode == op::CHUNK {
            if !top {
                return Err("a chunk inside a chunk".into());
            }
            // parts: compression, records.
            let compression = parts.first().copied().unwrap_or(&[]);
            let declared = u64::from_le_bytes(body[16..24].try_into().unwrap_or([0; 8]));
            let stored = parts.get(1).copied().unwrap_or(&[]);
            let records = inflate(compression, stored, declared, false)?;
            if declared != records.len() as u64 {
                return Err("a chunk whose sizes disagree".into());
            }
            // The writer's CRC-32 of the records (0: none, as MCAP allows).
            let crc = u32::from_le_bytes(body[24..28].try_into().unwrap_or([0; 4]));
            if crc != 0 && crc != crc32fast::hash(&records) {
                return Err(format!(
                    "a chunk whose records do not match its CRC (0x{crc:08x}): the file is corrupt"
                ));
            }
            check_chunk_records(&records, records.len() as u64)?;
        }
        b = &rest[body.len()..];
        if top && opcode == op::FOOTER {
            break;
        }
    }
    if !top && !b.is_empty() {
        return Err("a chunk ends inside a record's header".into());
    }
    Ok(())
}

/// A chunk the file ends inside: its compression, and the records of it
/// that are there.
fn check_partial_chunk(avail: &[u8]) -> Result<(), String> {
    let u32_at = |i: usize| {
        avail
            .get(i..i + 4)
            .map(|v| u32::from_le_bytes(v.try_into().unwrap_or([0; 4])))
    };
    let Some(cl) = u32_at(28).map(|v| v as usize) else {
        return Ok(());
    };
    let Some(comp) = avail.get(32..32usize.saturating_add(cl)) else {
        return Ok(());
    };
    let Some(declared) = avail
        .get(16..24)
        .map(|v| u64::from_le_bytes(v.try_into().unwrap_or([0; 8])))
    else {
        return Ok(());
    };
    let at = 32 + cl;
    let Some(stored) = avail.get(at + 8..) else {
        return Ok(());
    };
    if comp.is_empty() {
        let Some(records_len) = avail
            .get(at..at + 8)
            .map(|v| u64::from_le_bytes(v.try_into().unwrap_or([0; 8])))
        else {
            return Ok(());
        };
        return check_chunk_records(stored, records_len);
    }
    // Compressed: the records its whole blocks hold (a chunk still open
    // declares all ones until it closes).
    let records = inflate(comp, stored, declared, true)?;
    check_chunk_records(&records, declared)
}

/// Largest chunk a recording may declare, uncompressed, bytes: lhvp's
/// chunks are well under it, and a hostile file's claim is refused before
/// anything is allocated for it.
pub const MAX_CHUNK_BYTES: u64 = 64 << 20;

/// A chunk's records as stored (`compression` "" or "zstd"), uncompressed:
/// never more than `declared` bytes nor [`MAX_CHUNK_BYTES`]. `partial`: the
/// file ends inside the chunk, and the records of its whole blocks are
/// what there is.
fn inflate<'b>(
    compression: &[u8],
    stored: &'b [u8],
    declared: u64,
    partial: bool,
) -> Result<std::borrow::Cow<'b, [u8]>, String> {
    use std::io::Read;
    match compression {
        b"" => Ok(std::borrow::Cow::Borrowed(stored)),
        b"zstd" => {
            let cap = if partial {
                MAX_CHUNK_BYTES
            } else if declared > MAX_CHUNK_BYTES {
                return Err(format!(
                    "a chunk of {declared} bytes uncompressed, beyond the {MAX_CHUNK_BYTES} allowed"
                ));
            } else {
                declared
            };
            let mut out = Vec::new();
            let dec = zstd::stream::read::Decoder::new(stored)
                .map_err(|e| format!("a zstd chunk: {e}"))?;
            // One byte past the cap tells a chunk that holds more than it
            // declares.
            let got = dec.take(cap + 1).read_to_end(&mut out);
            match got {
                Ok(_) if out.len() as u64 > cap => {
                    Err("a zstd chunk that holds more than it declares".into())
                }
                Ok(_) => Ok(std::borrow::Cow::Owned(out)),
                Err(_) if partial => Ok(std::borrow::Cow::Owned(out)),
                Err(e) => Err(format!("a zstd chunk that does not decompress: {e}")),
            }
        }
        other => Err(format!(
            "a chunk compressed with `{}`: lhvp reads zstd and uncompressed chunks",
            String::from_utf8_lossy(other)
        )),
    }
}

/// The records of a chunk that declares `declared` bytes of them, of which
/// `b` is what the file holds: none may run past the chunk (the MCAP
/// reader would index past its buffer), each as `check_records` checks.
fn check_chunk_records(mut b: &[u8], declared: u64) -> Result<(), String> {
    let mut remaining = declared;
    while remaining > 0 {
        if remaining < 9 {
            return Err("a chunk ends inside a record's header".into());
        }
        if b.len() < 9 {
            return Ok(()); // the file ends here
        }
        let len = u64::from_le_bytes(b[1..9].try_into().unwrap_or([0; 8]));
        if len > remaining - 9 {
            return Err(format!("record 0x{:02x} runs past its chunk", b[0]));
        }
        let n = 9 + len as usize;
        if b.len() < n {
            return Ok(()); // the file ends inside it
        }
        check_records(&b[..n], false)?;
        b = &b[n..];
        remaining -= n as u64;
    }
    Ok(())
}

/// The recording as its writer would have left it had it closed, there,
/// the chunk it died in. A writer killed (SIGKILL) or stopped by a full
/// disk inside a chunk leaves the chunk's header as the MCAP writer first
/// wrote it, with placeholders of all ones for its length, sizes and CRC
/// until the chunk closes, and its records up to where the writing stopped.
/// The copy returned ends with that chunk closed after its last whole
/// record: the lengths and sizes those records make, no CRC (0, as MCAP
/// allows), their log times as the chunk's bounds. Any file whose last
/// record is whole (or is not a chunk) is returned as it is. A compressed
/// chunk is closed uncompressed, with the records its whole blocks hold.
pub fn close_open_chunk(bytes: &[u8]) -> std::borrow::Cow<'_, [u8]> {
    use std::borrow::Cow;
    let le64 = |b: &[u8], i: usize| {
        b.get(i..i.saturating_add(8))
            .map(|v| u64::from_le_bytes(v.try_into().unwrap_or([0; 8])))
    };
    if !bytes.starts_with(mcap::MAGIC) {
        return Cow::Borrowed(bytes);
    }
    let mut at = mcap::MAGIC.len();
    // The top-level record the file ends inside, if any.
    let open = loop {
        let Some(len) = le64(bytes, at + 1) else {
            return Cow::Borrowed(bytes);
        };
        match usize::try_from(len)
            .ok()
            .and_then(|n| n.checked_add(at + 9))
        {
            Some(end) if end <= bytes.len() => at = end,
            _ => break at,
        }
    };
    // A chunk: opcode, length, then start and end times, uncompressed size,
    // CRC, compression (u32 length and name), records (u64 length and them).
    let header = open + 9;
    let Some(cl) = bytes
        .get(header + 28..header + 32)
        .map(|v| u32::from_le_bytes(v.try_into().unwrap_or([0; 4])) as usize)
    else {
        return Cow::Borrowed(bytes);
    };
    let records_at = header + 32 + cl + 8;
    if bytes[open] != mcap::records::op::CHUNK {
        return Cow::Borrowed(bytes);
    }
    let (Some(compression), Some(stored)) = (
        bytes.get(header + 32..header + 32 + cl),
        bytes.get(records_at..),
    ) else {
        return Cow::Borrowed(bytes);
    };
    // A zstd chunk: the records of its whole blocks (what the reader's
    // checks then refuse, if it is not one).
    let Ok(records) = inflate(compression, stored, u64::MAX, true) else {
        return Cow::Borrowed(bytes);
    };
    let records = &records[..];
    let (mut whole, mut times) = (0usize, None::<(u64, u64)>);
    while let Some(len) = le64(records, whole + 1) {
        let Some(end) = usize::try_from(len)
            .ok()
            .and_then(|n| n.checked_add(whole + 9))
            .filter(|&end| end <= records.len())
        else {
            break;
        };
        // A message: channel (u16), sequence (u32), log time (u64), ...
        if records[whole] == mcap::records::op::MESSAGE
            && let Some(t) = le64(records, whole + 9 + 6)
        {
            times = Some(times.map_or((t, t), |(a, b)| (a.min(t), b.max(t))));
        }
        whole = end;
    }
    let (start, end) = times.unwrap_or((0, 0));
    let mut out = Vec::with_capacity(open + 49 + whole);
    out.extend_from_slice(&bytes[..open]);
    out.push(mcap::records::op::CHUNK);
    out.extend_from_slice(&((40 + whole) as u64).to_le_bytes());
    out.extend_from_slice(&start.to_le_bytes());
    out.extend_from_slice(&end.to_le_bytes());
    out.extend_from_slice(&(whole as u64).to_le_bytes());
    out.extend_from_slice(&0u32.to_le_bytes()); // no CRC
    out.extend_from_slice(&0u32.to_le_bytes()); // no compression
    out.extend_from_slice(&(whole as u64).to_le_bytes());
    out.extend_from_slice(&records[..whole]);
    Cow::Owned(out)
}

/// Read a recording. One its writer died in the middle of (see
/// [`close_open_chunk`]) reads up to its last whole record, with
/// [`Recording::truncated`] saying it ends early.
pub fn read_recording(bytes: &[u8]) -> Result<Recording, RecordError> {
    let closed = close_open_chunk(bytes);
    let bytes = &closed[..];
    check_mcap_lengths(bytes).map_err(|why| RecordError::Mcap(why.to_string()))?;
    // The MCAP reader on its own, under `catch_unwind`: a malformed file
    // that makes it panic (it indexes by lengths from the file) is an error
    // like any other. The decoding below is this crate's and not covered.
    let read = std::panic::catch_unwind(|| {
        let stream = mcap::MessageStream::new(bytes).map_err(mcap_err)?;
        let mut messages = Vec::new();
        let mut truncated = None;
        for m in stream {
            match m {
                Ok(m) => messages.push(m),
                Err(e) => {
                    truncated = Some(e.to_string());
                    break;
                }
            }
        }
        Ok::<_, RecordError>((messages, truncated, read_metadata(bytes)))
    })
    .map_err(|_| {
        RecordError::Mcap("the MCAP reader failed on this file: it is malformed".into())
    })?;
    let (messages, mut truncated, metadata) = read?;
    // A writer killed between two chunks leaves whole records and no
    // footer: the reader stops there without an error, but the run is not
    // all there.
    if truncated.is_none() && !bytes.ends_with(mcap::MAGIC) {
        truncated = Some("the file ends without its footer (the writer stopped)".into());
    }
    let mut init = None;
    let mut plans = BTreeMap::new();
    let mut ticks = Vec::new();
    let (mut n_plan, mut n_tick) = (0u64, 0u64);
    for m in messages {
        // The Foxglove channels (and any other) are for other readers.
        if ![TOPIC_INIT, TOPIC_PLAN, TOPIC_TICK].contains(&m.channel.topic.as_str()) {
            continue;
        }
        if m.channel.message_encoding != ENCODING {
            return Err(RecordError::Missing(format!(
                "topic {}: message encoding `{}`; this lhvp reads `{ENCODING}` (a recording from another version)",
                m.channel.topic, m.channel.message_encoding
            )));
        }
        match m.channel.topic.as_str() {
            TOPIC_INIT => {
                let v = crate::wire::from_bytes::<ExecInit>(&m.data, "init").map_err(|err| {
                    RecordError::Wire {
                        topic: TOPIC_INIT,
                        index: 0,
                        err,
                    }
                })?;
                init = Some(v);
            }
            TOPIC_PLAN => {
                let p = crate::wire::from_bytes::<PlanRecord>(&m.data, "plan").map_err(|err| {
                    RecordError::Wire {
                        topic: TOPIC_PLAN,
                        index: n_plan,
                        err,
                    }
                })?;
                n_plan += 1;
                plans.insert(p.request, p);
            }
            TOPIC_TICK => {
                let mut d = Dec::new(&m.data);
                let wire = |err| RecordError::Wire {
                    topic: TOPIC_TICK,
                    index: n_tick,
                    err,
                };
                let input = TickInput::get(&mut d).map_err(wire)?;
                let delivered = Option::<u64>::get(&mut d).map_err(wire)?;
                let at = d.pos();
                let output = ExecOutput::get(&mut d).map_err(wire)?;
                ticks.push((
                    TickRecord {
                        input,
                        delivered,
                        output,
                    },
                    m.data[at..].to_vec(),
                ));
                n_tick += 1;
            }
            _ => {}
        }
    }
    let init = init.ok_or_else(|| RecordError::Missing(format!("no {TOPIC_INIT} message")))?;
    init.validate()
        .map_err(|why| RecordError::Missing(format!("{TOPIC_INIT}: {why}")))?;
    if ticks.is_empty() && truncated.is_none() {
        return Err(RecordError::Missing(format!("no {TOPIC_TICK} message")));
    }
    Ok(Recording {
        init,
        plans,
        ticks,
        metadata,
        truncated,
    })
}

fn read_metadata(bytes: &[u8]) -> BTreeMap<String, String> {
    let mut out = BTreeMap::new();
    let Ok(reader) = mcap::read::LinearReader::new(bytes) else {
        return out;
    };
    for rec in reader {
        match rec {
            Ok(mcap::records::Record::Metadata(m)) if m.name == "lhvp" => out = m.metadata,
            Err(_) => break,
            _ => {}
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A full disk under the MCAP writer must say so: `McapError::Io`'s
    /// own text is only "I/O error ...", the OS reason is its source.
    #[test]
    fn an_mcap_io_error_names_what_the_os_said() {
        let full = std::io::Error::from_raw_os_error(28);
        let why = mcap_err(mcap::McapError::Io(full)).to_string();
        assert!(why.starts_with("MCAP: "), "{why}");
        assert!(why.contains("No space left on device"), "{why}");
    }
}
