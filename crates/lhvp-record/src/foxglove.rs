//! The recording's Foxglove channels: what the run did, in the schemas
//! Foxglove's panels decode, written by the recorder thread beside the
//! replay channels (never by the tick), and served live from the same
//! messages when a [`Live`] server is given.
//!
//! Message encoding `protobuf`, each channel with its schema (a
//! `FileDescriptorSet`) from the Foxglove SDK: the well-known
//! `foxglove.*` schemas where one fits, lhvp's own (derived with
//! `foxglove::Encode`) for joint states, status and plan timing. Log times
//! are on the epoch: the run's start wall time plus the tick's time.
//!
//! | topic | schema | rate |
//! |---|---|---|
//! | `/tf` | `foxglove.FrameTransforms`: `map` → base → arm links → camera | [`POSE_HZ`] |
//! | `/joint_states/commanded`, `/joint_states/measured` | `jointstates.JointStates` | every tick |
//! | `/camera/calibration` | `foxglove.CameraCalibration` (the frustum) | 1 Hz |
//! | `/camera/pose` | `foxglove.PoseInFrame`, the optical frame in `map` | [`POSE_HZ`] |
//! | `/scene` | `foxglove.SceneUpdate`: meshes, targets, seen surface | at the start, then as it is seen |
//! | `/views` | `foxglove.SceneUpdate`: planned and executed views as arrows | per plan and per view |
//! | `/lhvp/status` | `status.Status`: mode, step, views on time, tick interval | every tick |
//! | `/lhvp/plan_timing` | `plantiming.PlanTiming` | per plan |

use std::collections::{BTreeMap, HashSet};
use std::io::{Seek, Write};
use std::sync::Arc;

use foxglove::Encode;
use foxglove::messages::{
    ArrowPrimitive, CameraCalibration, Color, CubePrimitive, FrameTransform, FrameTransforms,
    Point3, Pose, PoseInFrame, Quaternion, SceneEntity, SceneUpdate, Timestamp,
    TriangleListPrimitive, Vector3,
};
use lhvp_kin::{Iso3, JointVec, Robot};
use lhvp_plan::PlannedView;
use lhvp_plan::candidates::base_iso;
use lhvp_world::camera::Camera;
use lhvp_world::exact::ExactScene;
use lhvp_world::math::{Quat, Vec3};
use lhvp_world::scene::Scene;

use crate::record::{RecordError, TickRecord, mcap_err};
use lhvp_exec::executor::{Trigger, ViewOutcome};
use lhvp_exec::worker::PlanLog;

/// Rate of the frame tree and the camera pose, Hz (the tick's when lower).
pub const POSE_HZ: f64 = 50.0;
/// Rate at which stream frames colour the seen surface, Hz (every planned
/// view colours it too).
pub const SEEN_HZ: f64 = 2.0;
/// Edge of a seen-surface cell, m.
pub const SEEN_CELL_M: f32 = 0.05;

/// The frame tree's root.
pub const MAP_FRAME: &str = "map";

/// Every Foxglove topic, in the order their channels are made.
pub const TOPICS: [&str; 9] = [
    "/tf",
    "/joint_states/commanded",
    "/joint_states/measured",
    "/camera/calibration",
    "/camera/pose",
    "/scene",
    "/views",
    "/lhvp/status",
    "/lhvp/plan_timing",
];

const TF: usize = 0;
const CMD: usize = 1;
const MEAS: usize = 2;
const CAL: usize = 3;
const CAM: usize = 4;
const SCENE: usize = 5;
const VIEWS: usize = 6;
const STATUS: usize = 7;
const PLAN: usize = 8;

/// A joint state, for Foxglove's plots: one value per joint, in the
/// order of `name`.
#[derive(Encode, Clone, Debug, Default)]
pub struct JointStates {
    /// Time since the patrol's start, s.
    pub t_s: f64,
    /// Joint names, in chain order.
    pub name: Vec<String>,
    /// Positions, rad.
    pub position: Vec<f64>,
    /// Velocities, rad/s.
    pub velocity: Vec<f64>,
    /// Accelerations, rad/s² (empty for the measured state).
    pub acceleration: Vec<f64>,
}

impl JointStates {
    /// Refill the values (the names stay), reusing the vectors.
    fn fill(&mut self, t_s: f64, q: &[f64], qd: &[f64], qdd: &[f64]) {
        self.t_s = t_s;
        for (v, from) in [
            (&mut self.position, q),
            (&mut self.velocity, qd),
            (&mut self.acceleration, qdd),
        ] {
            v.clear();
            v.extend_from_slice(from);
        }
    }
}

/// `value`'s `Debug` name in lower case, into `out` (reused).
fn debug_name(out: &mut String, value: &impl std::fmt::Debug) {
    use std::fmt::Write as _;
    out.clear();
    let _ = write!(out, "{value:?}");
    out.make_ascii_lowercase();
}

/// The executor's state after a tick.
#[derive(Encode, Clone, Debug, Default)]
pub struct Status {
    /// Time since the patrol's start, s.
    pub t_s: f64,
    /// Tick index.
    pub tick: u64,
    /// Mode (`init`, `ready`, `running`, `holding`, `faulted`).
    pub mode: String,
    /// Why it holds (`none` when it does not).
    pub hold: String,
    /// Why it faulted (`none` when it did not).
    pub fault: String,
    /// Last step boundary reached.
    pub step: u64,
    /// Tracked arc length, m.
    pub progress_m: f64,
    /// Views settled so far.
    pub views: u64,
    /// Of them, reached on time.
    pub views_on_time: u64,
    /// Time since the tick before, ms (its period plus the wake-up's
    /// jitter on the real clock).
    pub tick_interval_ms: f64,
    /// That interval less the tick's period, ms.
    pub jitter_ms: f64,
    /// A setpoint was sent this tick.
    pub published: bool,
}

/// One plan as the worker made it.
#[derive(Encode, Clone, Debug, Default)]
pub struct PlanTiming {
    /// When it was handed to the tick, s since the patrol's start.
    pub t_s: f64,
    /// Request id.
    pub request: u64,
    /// Step of its first view.
    pub step: u64,
    /// Time spent planning views, ms.
    pub plan_ms: f64,
    /// Time spent computing the motion, ms.
    pub motion_ms: f64,
    /// Views in the window.
    pub window: u64,
    /// Target voxels its first view sees first (the planner's model).
    pub ig: u64,
}

/// What the Foxglove channels are made from, besides the ticks.
pub struct FoxgloveJob<'a> {
    /// The camera at full resolution (its calibration).
    pub camera: Camera,
    /// The scene's meshes.
    pub scene: &'a Scene,
    /// The exact meshes and the rays that colour the seen surface (the
    /// information-gain bundle, optical frame), if wanted.
    pub seen: Option<(&'a ExactScene, &'a [Vec3], f32, f32)>,
    /// A live server to send the same messages to.
    pub live: Option<&'a Live>,
}

/// A local Foxglove WebSocket server with lhvp's channels.
pub struct Live {
    handle: Option<foxglove::WebSocketServerHandle>,
    channels: Vec<Arc<foxglove::RawChannel>>,
    _ctx: Arc<foxglove::Context>,
}

impl Live {
    /// Serve lhvp's Foxglove channels on `host:port` (port 0: any free
    /// one), from the SDK's own threads.
    pub fn start(host: &str, port: u16) -> Result<Self, RecordError> {
        let ctx = foxglove::Context::new();
        let mut channels = Vec::new();
        for (topic, schema) in TOPICS.iter().zip(schemas()) {
            let ch = ctx
                .channel_builder(*topic)
                .message_encoding("protobuf")
                .schema(schema)
                .build_raw()
                .map_err(|e| RecordError::Mcap(format!("Foxglove channel {topic}: {e}")))?;
            channels.push(ch);
        }
        let handle = foxglove::WebSocketServer::new()
            .name("lhvp")
            .bind(host, port)
            .context(&ctx)
            .start_blocking()
            .map_err(|e| RecordError::Mcap(format!("Foxglove server on {host}:{port}: {e}")))?;
        Ok(Live {
            handle: Some(handle),
            channels,
            _ctx: ctx,
        })
    }

    /// The port it listens on.
    pub fn port(&self) -> u16 {
        self.handle.as_ref().map_or(0, |h| h.port())
    }

    fn send(&self, ch: usize, log_time: u64, data: &[u8]) {
        self.channels[ch].log_with_meta(
            data,
            foxglove::PartialMetadata {
                log_time: Some(log_time),
            },
        );
    }
}

impl Drop for Live {
    fn drop(&mut self) {
        if let Some(h) = self.handle.take() {
            h.stop().wait_blocking();
        }
    }
}

/// The schema of every topic, in [`TOPICS`]' order.
fn schemas() -> Vec<Option<foxglove::Schema>> {
    vec![
        FrameTransforms::get_schema(),
        JointStates::get_schema(),
        JointStates::get_schema(),
        CameraCalibration::get_schema(),
        PoseInFrame::get_schema(),
        SceneUpdate::get_schema(),
        SceneUpdate::get_schema(),
        Status::get_schema(),
        PlanTiming::get_schema(),
    ]
}

fn ts(t: u64) -> Option<Timestamp> {
    Some(Timestamp::new(
        (t / 1_000_000_000) as u32,
        (t % 1_000_000_000) as u32,
    ))
}

fn pose(iso: &Iso3) -> Pose {
    let (p, r) = (iso.translation.vector, iso.rotation);
    Pose {
        position: Some(Vector3 {
            x: p.x,
            y: p.y,
            z: p.z,
        }),
        orientation: Some(Quaternion {
            x: r.i,
            y: r.j,
            z: r.k,
            w: r.w,
        }),
    }
}

fn rgba(r: f64, g: f64, b: f64, a: f64) -> Option<Color> {
    Some(Color { r, g, b, a })
}

/// A distinct colour per target (a qualitative palette).
fn target_colour(i: usize) -> Option<Color> {
    const P: [[f64; 3]; 8] = [
        [0.89, 0.10, 0.11],
        [0.22, 0.49, 0.72],
        [0.30, 0.69, 0.29],
        [0.60, 0.31, 0.64],
        [1.00, 0.50, 0.00],
        [0.65, 0.34, 0.16],
        [0.97, 0.51, 0.75],
        [0.10, 0.75, 0.75],
    ];
    let c = P[i % P.len()];
    rgba(c[0], c[1], c[2], 1.0)
}

/// The recording's Foxglove side: channel ids and what is carried from one
/// tick to the next.
pub struct FoxgloveOut<'a> {
    job: FoxgloveJob<'a>,
    ids: [u16; 9],
    seq: [u32; 9],
    start_unix_ns: u64,
    /// The joint states message, its names set once and its values
    /// refilled each tick (no allocation once they have their size).
    joints: JointStates,
    /// The status message, its strings refilled each tick likewise.
    status: Status,
    links: Vec<String>,
    pose_every: u64,
    seen_every: u64,
    period_ns: u64,
    last_now: Option<u64>,
    last_cal: Option<u64>,
    seen: HashSet<[i32; 3]>,
    seen_batches: u64,
    frames: u64,
    views: u64,
    on_time: u64,
    planned: Vec<Iso3>,
    executed: Vec<Iso3>,
    buf: Vec<u8>,
}

impl<'a> FoxgloveOut<'a> {
    /// Add the channels (and their schemas) to `mcap`.
    pub fn new<W: Write + Seek>(
        mcap: &mut mcap::Writer<W>,
        job: FoxgloveJob<'a>,
        robot: &Robot,
        tick_hz: f64,
        start_unix_ns: u64,
    ) -> Result<Self, RecordError> {
        let mut ids = [0u16; 9];
        let no_meta = BTreeMap::new();
        let mut schema_ids: BTreeMap<String, u16> = BTreeMap::new();
        for (i, (topic, schema)) in TOPICS.iter().zip(schemas()).enumerate() {
            let schema_id = match schema {
                Some(s) => match schema_ids.get(&s.name) {
                    Some(&id) => id,
                    None => {
                        let id = mcap
                            .add_schema(&s.name, &s.encoding, &s.data)
                            .map_err(mcap_err)?;
                        schema_ids.insert(s.name.clone(), id);
                        id
                    }
                },
                None => 0,
            };
            ids[i] = mcap
                .add_channel(schema_id, topic, "protobuf", &no_meta)
                .map_err(mcap_err)?;
        }
        let every = |hz: f64| ((tick_hz / hz).round() as u64).max(1);
        Ok(FoxgloveOut {
            job,
            ids,
            seq: [0; 9],
            start_unix_ns,
            joints: JointStates {
                name: robot
                    .chain
                    .joints()
                    .iter()
                    .map(|j| j.name.clone())
                    .collect(),
                ..JointStates::default()
            },
            status: Status::default(),
            links: robot.chain.links().iter().map(|l| l.name.clone()).collect(),
            pose_every: every(POSE_HZ),
            seen_every: 1,
            period_ns: (1e9 / tick_hz).round() as u64,
            last_now: None,
            last_cal: None,
            seen: HashSet::new(),
            seen_batches: 0,
            frames: 0,
            views: 0,
            on_time: 0,
            planned: Vec::new(),
            executed: Vec::new(),
            buf: Vec::with_capacity(4096),
        })
    }

    /// Set how often stream frames colour the seen surface from the camera
    /// rate.
    pub fn set_camera_rate(&mut self, camera_hz: f64) {
        self.seen_every = ((camera_hz / SEEN_HZ).round() as u64).max(1);
    }

    fn write<W: Write + Seek, M: Encode>(
        &mut self,
        mcap: &mut mcap::Writer<W>,
        ch: usize,
        t: u64,
        msg: &M,
    ) -> Result<(), RecordError> {
        self.buf.clear();
        msg.encode(&mut self.buf)
            .map_err(|e| RecordError::Mcap(format!("{}: {e}", TOPICS[ch])))?;
        let log_time = self.start_unix_ns.saturating_add(t);
        let header = mcap::records::MessageHeader {
            channel_id: self.ids[ch],
            sequence: self.seq[ch],
            log_time,
            publish_time: log_time,
        };
        self.seq[ch] = self.seq[ch].wrapping_add(1);
        mcap.write_to_known_channel(&header, &self.buf)
            .map_err(mcap_err)?;
        if let Some(live) = self.job.live {
            live.send(ch, log_time, &self.buf);
        }
        Ok(())
    }

    /// The scene's meshes and targets, once, at the start.
    pub fn start<W: Write + Seek>(
        &mut self,
        mcap: &mut mcap::Writer<W>,
    ) -> Result<(), RecordError> {
        let scene = self.job.scene;
        let mut entities = Vec::new();
        for a in &scene.assets {
            let mut tri = TriangleListPrimitive {
                pose: Some(pose(&Iso3::identity())),
                color: match a.target_id {
                    Some(id) => target_colour(usize::from(id)).map(|c| Color { a: 0.35, ..c }),
                    None => rgba(0.55, 0.55, 0.58, 1.0),
                },
                ..Default::default()
            };
            for part in &a.parts {
                for i in 0..part.triangles.len() {
                    for v in part.triangle(i) {
                        tri.points.push(Point3 {
                            x: f64::from(v.x),
                            y: f64::from(v.y),
                            z: f64::from(v.z),
                        });
                    }
                }
            }
            entities.push(SceneEntity {
                timestamp: ts(self.start_unix_ns),
                frame_id: MAP_FRAME.into(),
                id: format!("asset/{}", a.name),
                frame_locked: true,
                triangles: vec![tri],
                ..Default::default()
            });
        }
        self.write(
            mcap,
            SCENE,
            0,
            &SceneUpdate {
                deletions: Vec::new(),
                entities,
            },
        )
    }

    /// A plan handed to the tick.
    pub fn plan<W: Write + Seek>(
        &mut self,
        mcap: &mut mcap::Writer<W>,
        t: u64,
        l: &PlanLog,
    ) -> Result<(), RecordError> {
        let first: Option<&PlannedView> = l.window.views.first();
        let timing = PlanTiming {
            t_s: t as f64 * 1e-9,
            request: l.request.id,
            step: first.map_or(0, |v| v.step as u64),
            plan_ms: l.plan_ns as f64 * 1e-6,
            motion_ms: l.motion_ns as f64 * 1e-6,
            window: l.window.views.len() as u64,
            ig: first.map_or(0, |v| u64::from(v.ig)),
        };
        self.write(mcap, PLAN, t, &timing)?;
        if let Some(v) = first {
            self.planned.push(v.camera);
            self.views_update(mcap, t)?;
        }
        Ok(())
    }

    fn views_update<W: Write + Seek>(
        &mut self,
        mcap: &mut mcap::Writer<W>,
        t: u64,
    ) -> Result<(), RecordError> {
        // An arrow along the optical axis (+z), which Foxglove draws
        // along +x: turned by -90° about y.
        let axis = nalgebra::UnitQuaternion::from_axis_angle(
            &nalgebra::Vector3::y_axis(),
            -std::f64::consts::FRAC_PI_2,
        );
        let arrows = |views: &[Iso3], c: Option<Color>| {
            views
                .iter()
                .map(|v| ArrowPrimitive {
                    pose: Some(pose(&Iso3::from_parts(v.translation, v.rotation * axis))),
                    shaft_length: 0.25,
                    shaft_diameter: 0.02,
                    head_length: 0.08,
                    head_diameter: 0.05,
                    color: c,
                })
                .collect::<Vec<_>>()
        };
        let entity = |id: &str, arrows| SceneEntity {
            timestamp: ts(self.start_unix_ns + t),
            frame_id: MAP_FRAME.into(),
            id: id.into(),
            frame_locked: true,
            arrows,
            ..Default::default()
        };
        let update = SceneUpdate {
            deletions: Vec::new(),
            entities: vec![
                entity(
                    "views/planned",
                    arrows(&self.planned, rgba(0.2, 0.4, 1.0, 0.8)),
                ),
                entity(
                    "views/executed",
                    arrows(&self.executed, rgba(1.0, 0.6, 0.0, 1.0)),
                ),
            ],
        };
        self.write(mcap, VIEWS, t, &update)
    }

    /// One tick: joint states and status every tick, the frame tree and
    /// camera at [`POSE_HZ`], the seen surface at camera frames.
    pub fn tick<W: Write + Seek>(
        &mut self,
        mcap: &mut mcap::Writer<W>,
        rec: &TickRecord,
        q: Option<&JointVec>,
        robot: &Robot,
    ) -> Result<(), RecordError> {
        let t = rec.input.now.0;
        let t_s = rec.input.now.secs();
        let out = &rec.output;
        if out.core.publish {
            let sp = &out.core.setpoint;
            let mut msg = std::mem::take(&mut self.joints);
            msg.fill(t_s, sp.q.as_slice(), sp.qd.as_slice(), sp.qdd.as_slice());
            let r = self.write(mcap, CMD, t, &msg);
            self.joints = msg;
            r?;
        }
        if let Some(j) = rec.input.joints {
            let mut msg = std::mem::take(&mut self.joints);
            msg.fill(t_s, j.q.as_slice(), j.qd.as_slice(), &[]);
            let r = self.write(mcap, MEAS, t, &msg);
            self.joints = msg;
            r?;
        }
        for v in [out.settled, out.view].into_iter().flatten() {
            if v.outcome != ViewOutcome::NotAdopted || out.settled.is_some() {
                self.views += 1;
                self.on_time += u64::from(v.outcome == ViewOutcome::OnTime);
            }
        }
        let interval = self.last_now.map_or(0, |p| t.saturating_sub(p));
        self.last_now = Some(t);
        let mut status = std::mem::take(&mut self.status);
        status.t_s = t_s;
        status.tick = out.core.tick;
        debug_name(&mut status.mode, &out.core.mode);
        debug_name(&mut status.hold, &out.core.hold);
        debug_name(&mut status.fault, &out.core.fault);
        status.step = out.step as u64;
        status.progress_m = out.progress_m;
        status.views = self.views;
        status.views_on_time = self.on_time;
        status.tick_interval_ms = interval as f64 * 1e-6;
        status.jitter_ms = if interval == 0 {
            0.0
        } else {
            (interval as f64 - self.period_ns as f64) * 1e-6
        };
        status.published = out.core.publish;
        let r = self.write(mcap, STATUS, t, &status);
        self.status = status;
        r?;

        if self.last_cal.is_none_or(|c| t >= c + 1_000_000_000) {
            self.last_cal = Some(t);
            let cal = self.calibration(t);
            self.write(mcap, CAL, t, &cal)?;
        }
        let Some((o, q)) = rec.input.odom.zip(q) else {
            return Ok(());
        };
        if !(o.pose.x_m.is_finite() && o.pose.y_m.is_finite() && o.pose.yaw_rad.is_finite()) {
            return Ok(());
        }
        let base = base_iso(&o.pose);
        let camera = base * robot.chain.fk(q);
        if out.core.tick.is_multiple_of(self.pose_every) || out.trigger != Trigger::None {
            let tf = self.frame_tree(t, &base, q, robot);
            self.write(mcap, TF, t, &tf)?;
            let cam = PoseInFrame {
                timestamp: ts(self.start_unix_ns + t),
                frame_id: MAP_FRAME.into(),
                pose: Some(pose(&camera)),
            };
            self.write(mcap, CAM, t, &cam)?;
        }
        if out.trigger == Trigger::View {
            self.executed.push(camera);
            self.views_update(mcap, t)?;
        }
        if out.trigger != Trigger::None {
            let due = out.trigger == Trigger::View || self.frames.is_multiple_of(self.seen_every);
            self.frames += 1;
            if due {
                self.colour_seen(mcap, t, &camera)?;
            }
        }
        Ok(())
    }

    fn calibration(&self, t: u64) -> CameraCalibration {
        let c = &self.job.camera;
        let (fx, fy, cx, cy) = (
            f64::from(c.fx),
            f64::from(c.fy),
            f64::from(c.cx),
            f64::from(c.cy),
        );
        CameraCalibration {
            timestamp: ts(self.start_unix_ns + t),
            frame_id: self.links.last().cloned().unwrap_or_default(),
            width: c.width_px,
            height: c.height_px,
            distortion_model: "plumb_bob".into(),
            d: vec![0.0; 5],
            k: vec![fx, 0.0, cx, 0.0, fy, cy, 0.0, 0.0, 1.0],
            r: vec![1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
            p: vec![fx, 0.0, cx, 0.0, 0.0, fy, cy, 0.0, 0.0, 0.0, 1.0, 0.0],
        }
    }

    /// `map` → the chain's base → each chain link after the one before.
    fn frame_tree(&self, t: u64, base: &Iso3, q: &JointVec, robot: &Robot) -> FrameTransforms {
        let stamp = ts(self.start_unix_ns + t);
        let tf = |parent: &str, child: &str, iso: &Iso3| {
            let p = pose(iso);
            FrameTransform {
                timestamp: stamp,
                parent_frame_id: parent.into(),
                child_frame_id: child.into(),
                translation: p.position,
                rotation: p.orientation,
            }
        };
        let root = robot.chain.base_link();
        let mut transforms = vec![tf(MAP_FRAME, root, base)];
        let mut parent = (root.to_string(), Iso3::identity());
        for (name, p) in self.links.iter().zip(robot.chain.link_poses(q)) {
            if name == root {
                continue;
            }
            transforms.push(tf(&parent.0, name, &(parent.1.inverse() * p)));
            parent = (name.clone(), p);
        }
        FrameTransforms { transforms }
    }

    /// Cast the bundle from `camera` against the exact meshes; the target
    /// cells hit for the first time, as cubes in their target's colour.
    fn colour_seen<W: Write + Seek>(
        &mut self,
        mcap: &mut mcap::Writer<W>,
        t: u64,
        camera: &Iso3,
    ) -> Result<(), RecordError> {
        let Some((exact, dirs, near, far)) = self.job.seen else {
            return Ok(());
        };
        let (o, r) = (camera.translation.vector, camera.rotation);
        let origin = Vec3::new(o.x as f32, o.y as f32, o.z as f32);
        let rot = Quat::from_xyzw(r.i as f32, r.j as f32, r.k as f32, r.w as f32);
        let mut cubes = Vec::new();
        for d in dirs {
            let dir = rot * *d;
            let Some(hit) = exact.cast(origin, dir, far) else {
                continue;
            };
            let Some(id) = hit.target_id.filter(|_| hit.distance_m >= near) else {
                continue;
            };
            let cell = (hit.point / SEEN_CELL_M).floor();
            if self
                .seen
                .insert([cell.x as i32, cell.y as i32, cell.z as i32])
            {
                let c = (cell + Vec3::splat(0.5)) * SEEN_CELL_M;
                let c = (f64::from(c.x), f64::from(c.y), f64::from(c.z));
                cubes.push(CubePrimitive {
                    pose: Some(pose(&Iso3::translation(c.0, c.1, c.2))),
                    size: Some(Vector3 {
                        x: f64::from(SEEN_CELL_M),
                        y: f64::from(SEEN_CELL_M),
                        z: f64::from(SEEN_CELL_M),
                    }),
                    color: target_colour(usize::from(id)),
                });
            }
        }
        if cubes.is_empty() {
            return Ok(());
        }
        self.seen_batches += 1;
        let update = SceneUpdate {
            deletions: Vec::new(),
            entities: vec![SceneEntity {
                timestamp: ts(self.start_unix_ns + t),
                frame_id: MAP_FRAME.into(),
                id: format!("seen/{}", self.seen_batches),
                frame_locked: true,
                cubes,
                ..Default::default()
            }],
        };
        self.write(mcap, SCENE, t, &update)
    }
}
