//! Planner parameters, with the paper's defaults, and their validation.

use lhvp_kin::IkParams;

use crate::error::PlanError;

/// What a newly seen target surface voxel is worth to the planner.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum IgWeighting {
    /// Every voxel counts one: the paper's gain (the number of new voxels),
    /// under which one large target outweighs several small ones. The
    /// default: see ARCHITECTURE.md.
    #[default]
    Voxels,
    /// Each target's new voxels as a fraction of that target's surface:
    /// every target counts the same however large it is, so the gain is the
    /// rise in the mean coverage over targets (what the paper reports and
    /// the evaluation measures).
    PerTarget,
}

impl IgWeighting {
    /// Every weighting, by its config name.
    pub const ALL: [Self; 2] = [Self::Voxels, Self::PerTarget];

    /// The name in config files and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Self::PerTarget => "per-target",
            Self::Voxels => "voxels",
        }
    }

    /// Parse a name of [`IgWeighting::name`]; the error says what is
    /// allowed.
    pub fn parse(s: &str) -> Result<Self, String> {
        parse_named(s, &Self::ALL, Self::name, "a weighting")
    }
}

/// One of `all` by its `name`, or an error saying what `s` is not and what
/// is allowed.
fn parse_named<T: Copy>(
    s: &str,
    all: &[T],
    name: fn(T) -> &'static str,
    what: &str,
) -> Result<T, String> {
    all.iter().copied().find(|v| name(*v) == s).ok_or_else(|| {
        let names: Vec<_> = all.iter().map(|v| name(*v)).collect();
        format!("`{s}` is not {what}; allowed: {}", names.join(", "))
    })
}

/// How a step's candidate views are drawn.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Sampler {
    /// The paper's Algorithm 1: camera positions uniform in the ball of
    /// `v_eef · T_step` about the current camera, viewing directions
    /// uniform over the elevation band, then IK for each. Most samples lie
    /// where the arm cannot be in one step. `lhvp-nofilter` always uses it
    /// (it is the paper's ablation of the reach filter).
    Cartesian,
    /// Joint configurations uniform in each joint's reach over the time the
    /// arm has (and within its position limits), then FK to the camera
    /// pose: every sample is reachable by construction, and is kept unless
    /// the camera is in occupied space or outside the grid, looks outside
    /// the elevation band, or the arm touches the scene. The default: see
    /// ARCHITECTURE.md for the measurements behind it.
    #[default]
    Joint,
}

impl Sampler {
    /// Every sampler, by its config name.
    pub const ALL: [Self; 2] = [Self::Cartesian, Self::Joint];

    /// The name in config files and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Self::Cartesian => "cartesian",
            Self::Joint => "joint",
        }
    }

    /// Parse a name of [`Sampler::name`]; the error says what is allowed.
    pub fn parse(s: &str) -> Result<Self, String> {
        parse_named(s, &Self::ALL, Self::name, "a sampler")
    }
}

/// Views captured while the arm still moves (pass-through views): the
/// blur limit of the camera's motion relative to the base at a capture.
/// The arm then reaches a view as the base does, at a speed under it, and
/// stops after it; the planner gives it the reach of a motion that stops
/// at the view (ARCHITECTURE.md says why).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PassThrough {
    /// The camera's largest linear speed relative to the base at a
    /// capture, m/s.
    pub max_speed_mps: f64,
    /// Its largest angular rate, rad/s.
    pub max_rate_radps: f64,
}

/// Everything the planner is tuned by.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlannerParams {
    /// Candidate camera poses sampled per step, M (paper: 980).
    pub max_candidates: usize,
    /// Views the receding window plans ahead, W.
    pub window: usize,
    /// Base speed along the path, m/s (paper simulation: 0.5).
    pub v_base_mps: f64,
    /// Mean end-effector speed, m/s: candidates lie within `v_eef · T_step`
    /// of the current camera position (paper simulation: 0.4).
    pub v_eef_mps: f64,
    /// Time between base poses, s (paper simulation: 2).
    pub t_step_s: f64,
    /// Joint velocity bound of the TVP reach filter, rad/s; `None` takes
    /// each joint's limit.
    pub omega_max_rps: Option<f64>,
    /// Joint acceleration bound of the TVP reach filter, rad/s²; `None`
    /// takes each joint's limit.
    pub alpha_max_rps2: Option<f64>,
    /// Time the arm has to reach a view, for the TVP bound, s; `None` takes
    /// `t_step_s`. The executor sets it to `T_step` less its planning
    /// budget, because a view's motion starts only when its plan is adopted.
    pub reach_time_s: Option<f64>,
    /// Bound the reach filter by the jerk-limited motion (each joint's
    /// jerk limit) instead of the paper's jerk-free TVP of Eq. 1. The
    /// executor sets it: its motions are jerk-limited, and a view the TVP
    /// admits can take longer than a step to reach.
    pub jerk_limited_reach: bool,
    /// Seed of the ChaCha RNG (sampling, tie breaks).
    pub seed: u64,
    /// Camera rolls sampled per viewing direction (1: image kept level).
    pub roll_samples: u32,
    /// Viewing directions are sampled between these elevations, degrees.
    pub min_elevation_deg: f64,
    /// See `min_elevation_deg`.
    pub max_elevation_deg: f64,
    /// Clearance kept between the arm and the scene, m.
    pub collision_margin_m: f64,
    /// Apply the joint-distance (TVP) filter; `false` is the paper's
    /// `lhvp-nofilter` ablation.
    pub reach_filter: bool,
    /// Beam width of `lhvp-lookahead`.
    pub beam_width: usize,
    /// Candidates drawn per step by each of `lhvp-lookahead`'s beam members
    /// but the first (greedy's own, which draws `max_candidates` so that
    /// its choice is greedy's); `None` draws `max_candidates` in every
    /// member. Fewer make a request cheaper: those members only give the
    /// beam its other children.
    pub beam_candidates: Option<usize>,
    /// How many base poses after each step are weighed when scoring that
    /// step's views (`lhvp` and `lhvp-lookahead`; `lhvp-nofilter` weighs
    /// none: it is the paper's ablation). A voxel in line of sight of the arm's
    /// shoulder at `n` of them (within the camera's depth range plus the
    /// arm's reach) is worth `(1 − later_discount)ⁿ` of its weight there,
    /// so the plan spends its views on what will soon be out of sight
    /// rather than on what later poses can see anyway. 0 weighs none: every
    /// voxel is worth its weight, the beam alone.
    pub later_poses: usize,
    /// The fraction of a voxel's worth that each later pose in sight of it
    /// takes off (see `later_poses`); 0 takes none.
    pub later_discount: f64,
    /// What a newly seen voxel is worth (see [`IgWeighting`]).
    pub ig_weighting: IgWeighting,
    /// How candidates are drawn (see [`Sampler`]).
    pub sampler: Sampler,
    /// Frames the planner predicts along each move to a view (the camera
    /// keeps streaming while the arm moves and the base walks), evenly
    /// spaced over the step: they count toward a candidate's score and,
    /// once it is chosen, into the seen-set. 0 scores the view alone (the
    /// paper's gain).
    pub transit_frames: usize,
    /// With `transit_frames`, the candidates with the best view scores
    /// whose moves are scored too: the choice is the best view and
    /// transit together among them.
    pub transit_top_k: usize,
    /// When no candidate sees anything new, take the one that looks most
    /// directly at the nearest unseen target surface (the step then turns
    /// the camera toward where gain is) instead of a random one. `false`
    /// is the paper's tie break.
    pub seek_unseen: bool,
    /// Capture views while the arm still moves, under this blur limit;
    /// `None` stops the arm at every view (the paper's motion).
    /// `lhvp-nofilter` always stops: it is the paper's ablation.
    pub pass_through: Option<PassThrough>,
    /// The base stands still this long at every base pose, s: the arm has
    /// `T_step + stop_s` between poses, so the candidate sphere is
    /// `v_eef · (T_step + stop_s)` and the reach time may be that long.
    pub stop_s: f64,
    /// Inverse kinematics of the candidates. The default caps it at 40
    /// iterations: from the current configuration a reachable candidate
    /// converges in a handful, and most of a step's samples are not
    /// reachable at all, so the cap is what bounds the step time.
    pub ik: IkParams,
}

impl Default for PlannerParams {
    fn default() -> Self {
        Self {
            max_candidates: 980,
            window: 3,
            v_base_mps: 0.5,
            v_eef_mps: 0.4,
            t_step_s: 2.0,
            omega_max_rps: None,
            alpha_max_rps2: None,
            reach_time_s: None,
            jerk_limited_reach: false,
            seed: 0,
            roll_samples: 1,
            min_elevation_deg: -60.0,
            max_elevation_deg: 45.0,
            collision_margin_m: 0.05,
            reach_filter: true,
            beam_width: 4,
            beam_candidates: None,
            later_poses: 5,
            later_discount: 0.3,
            ig_weighting: IgWeighting::default(),
            sampler: Sampler::default(),
            transit_frames: 4,
            transit_top_k: 8,
            seek_unseen: true,
            pass_through: None,
            stop_s: 0.0,
            ik: IkParams {
                max_iterations: 40,
                ..IkParams::default()
            },
        }
    }
}

fn check(name: &'static str, value: f64, ok: bool, allowed: &'static str) -> Result<(), PlanError> {
    if ok && value.is_finite() {
        Ok(())
    } else {
        Err(PlanError::InvalidParam {
            name,
            value,
            allowed,
        })
    }
}

impl PlannerParams {
    /// Spacing of the base poses, `v_base · T_step`, m.
    pub fn spacing_m(&self) -> f64 {
        self.v_base_mps * self.t_step_s
    }

    /// Candidates drawn per step by each of `lhvp-lookahead`'s beam
    /// members but the first (which draws `max_candidates`).
    pub fn beam_member_candidates(&self) -> usize {
        self.beam_candidates.unwrap_or(self.max_candidates)
    }

    /// Radius of the candidate sphere, `v_eef · (T_step + stop_s)`, m.
    pub fn reach_radius_m(&self) -> f64 {
        self.v_eef_mps * (self.t_step_s + self.stop_s)
    }

    /// Every value in range, or the first one that is not.
    pub fn validate(&self) -> Result<(), PlanError> {
        let m = self.max_candidates as f64;
        check(
            "max_candidates",
            m,
            (1..=1_000_000).contains(&self.max_candidates),
            "1 ..= 1000000",
        )?;
        check(
            "window",
            self.window as f64,
            (1..=100).contains(&self.window),
            "1 ..= 100",
        )?;
        check(
            "v_base_mps",
            self.v_base_mps,
            self.v_base_mps > 0.0 && self.v_base_mps <= 5.0,
            "(0, 5] m/s",
        )?;
        check(
            "v_eef_mps",
            self.v_eef_mps,
            self.v_eef_mps > 0.0 && self.v_eef_mps <= 10.0,
            "(0, 10] m/s",
        )?;
        check(
            "t_step_s",
            self.t_step_s,
            self.t_step_s > 0.0 && self.t_step_s <= 60.0,
            "(0, 60] s",
        )?;
        check(
            "stop_s",
            self.stop_s,
            (0.0..=60.0).contains(&self.stop_s),
            "[0, 60] s",
        )?;
        if let Some(t) = self.reach_time_s {
            check(
                "reach_time_s",
                t,
                t > 0.0 && t <= self.t_step_s + self.stop_s,
                "(0, t_step_s + stop_s] s",
            )?;
        }
        if let Some(w) = self.omega_max_rps {
            check("omega_max_rps", w, w > 0.0 && w <= 100.0, "(0, 100] rad/s")?;
        }
        if let Some(a) = self.alpha_max_rps2 {
            check(
                "alpha_max_rps2",
                a,
                a > 0.0 && a <= 1000.0,
                "(0, 1000] rad/s^2",
            )?;
        }
        check(
            "roll_samples",
            self.roll_samples as f64,
            (1..=64).contains(&self.roll_samples),
            "1 ..= 64",
        )?;
        if let Some(n) = self.beam_candidates {
            check(
                "beam_candidates",
                n as f64,
                (1..=self.max_candidates).contains(&n),
                "1 ..= max_candidates",
            )?;
        }
        check(
            "min_elevation_deg",
            self.min_elevation_deg,
            self.min_elevation_deg >= -90.0 && self.min_elevation_deg < self.max_elevation_deg,
            "[-90, max_elevation_deg)",
        )?;
        check(
            "max_elevation_deg",
            self.max_elevation_deg,
            self.max_elevation_deg <= 90.0,
            "(min_elevation_deg, 90]",
        )?;
        check(
            "collision_margin_m",
            self.collision_margin_m,
            (0.0..=1.0).contains(&self.collision_margin_m),
            "[0, 1] m",
        )?;
        check(
            "beam_width",
            self.beam_width as f64,
            (1..=64).contains(&self.beam_width),
            "1 ..= 64",
        )?;
        check(
            "later_poses",
            self.later_poses as f64,
            self.later_poses <= 100,
            "0 ..= 100",
        )?;
        check(
            "later_discount",
            self.later_discount,
            (0.0..1.0).contains(&self.later_discount),
            "[0, 1)",
        )?;
        check(
            "transit_frames",
            self.transit_frames as f64,
            self.transit_frames <= 100,
            "0 ..= 100",
        )?;
        if let Some(p) = self.pass_through {
            check(
                "pass_max_speed_mps",
                p.max_speed_mps,
                p.max_speed_mps > 0.0 && p.max_speed_mps <= 10.0,
                "(0, 10] m/s",
            )?;
            check(
                "pass_max_rate_radps",
                p.max_rate_radps,
                p.max_rate_radps > 0.0 && p.max_rate_radps <= 20.0,
                "(0, 20] rad/s",
            )?;
        }
        check(
            "transit_top_k",
            self.transit_top_k as f64,
            (1..=10_000).contains(&self.transit_top_k),
            "1 ..= 10000",
        )?;
        Ok(())
    }
}
