//! `lhvp`: the command line of lhvp, thin glue over its crates.

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::{Parser, Subcommand};

mod bench_cmd;
mod choices;
mod eval_cmd;
mod eval_config;
mod hil_cmd;
mod hil_report;
mod latency_cmd;
mod mock_cmd;
mod output;
mod patrol_args;
mod plan_cmd;
mod plan_report;
mod printing;
mod robot_cmd;
mod run_cmd;
mod run_file;
mod scene_cmd;
mod sim_cmd;
mod soak_cmd;
mod soak_faults;
mod soak_real;
mod soak_report;

/// lhvp: long-horizon view planning for a camera on a walking robot's arm.
#[derive(Parser)]
#[command(version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
    /// More diagnostics on stderr (-v info, -vv debug, -vvv trace);
    /// RUST_LOG overrides.
    #[arg(short, long, global = true, action = clap::ArgAction::Count)]
    verbose: u8,
    /// Errors only on stderr: no warnings, no progress.
    #[arg(short, long, global = true, conflicts_with = "verbose")]
    quiet: bool,
}

#[derive(Subcommand)]
enum Command {
    /// Inspect the robot model.
    Robot {
        #[command(subcommand)]
        command: RobotCommand,
    },
    /// Plan camera views along a base path.
    Plan(Box<plan_cmd::PlanArgs>),
    /// One closed-loop patrol in simulation (manual clock, mock base and
    /// arm), written to a run folder.
    Sim(Box<sim_cmd::SimArgs>),
    /// The executor on iceoryx2 and the real clock (on the robot, or in HIL).
    Run(Box<run_cmd::RunArgs>),
    /// The mock base as a process on iceoryx2.
    MockBase(Box<mock_cmd::MockBaseArgs>),
    /// The mock arm as a process on iceoryx2.
    MockArm(Box<mock_cmd::MockArmArgs>),
    /// Hardware in the loop: the executor, the mock base and the mock arm as
    /// three processes; one run folder.
    Hil(Box<hil_cmd::HilArgs>),
    /// The paper's experiments on the executor, scored by the exact
    /// coverage of what was executed: report.md, results.json, run folders.
    Eval(Box<eval_cmd::EvalArgs>),
    /// The simulated patrol again and again with random faults (`--ticks N`).
    Soak(soak_cmd::SoakArgs),
    /// Benchmarks run as processes.
    Bench {
        #[command(subcommand)]
        command: BenchCommand,
    },
    /// Re-execute a recording's ticks and check the outputs are bit-identical.
    /// A recording that ends early fails, unless --partial is given.
    Replay {
        /// recording.mcap of a run.
        file: PathBuf,
        /// Accept a recording that ends early (a process killed mid-write):
        /// replay the ticks before the cut and say so.
        #[arg(long)]
        partial: bool,
    },
    /// Inspect and draw scenes.
    Scene {
        #[command(subcommand)]
        command: SceneCommand,
    },
}

#[derive(Subcommand)]
enum BenchCommand {
    /// The HIL setup at a tick rate: tick jitter, tick compute, end-to-end
    /// latency from an input's publish to the setpoint that used it, and
    /// iceoryx2's raw latency between the same processes.
    Latency(latency_cmd::LatencyArgs),
    /// Cast a ray set against a scene's voxel grid and print JSON: rays,
    /// hits, seconds, rays/s, voxel steps/s (one core), beside the walk
    /// through every voxel that the cast must agree with.
    Raycast(Box<bench_cmd::RaycastArgs>),
    /// The planning step on every layout and path (or one): the naive
    /// reference and the planner (median, p99), their ratio, whether they
    /// chose the same views, and lhvp-lookahead's requests (a window of
    /// views each) on one core and on all.
    Plan(Box<bench_cmd::PlanArgs>),
}

#[derive(Subcommand)]
enum RobotCommand {
    /// Print the chain, the limits and FK of the named poses, so joint signs
    /// and offsets can be checked at a glance.
    Check {
        /// Robot config (robot.toml, or the folder holding it); the built-in Spot when omitted.
        #[arg(long)]
        robot: Option<PathBuf>,
        /// Print one JSON document on stdout (files, chain, limits,
        /// collision shapes, camera, poses); the text goes to stderr.
        #[arg(long)]
        json: bool,
    },
}

#[derive(Subcommand)]
enum SceneCommand {
    /// Print the assets, the voxel grid, the target surfaces and the paths.
    Info {
        /// A scene file, or a built-in scene name (triangle, linear).
        scene: String,
        /// Spacing of the discretized base poses, metres (v_base · T_step).
        #[arg(long, default_value_t = 1.0)]
        spacing_m: f64,
        /// Print one JSON document on stdout (assets, grid, targets,
        /// paths); the text goes to stderr.
        #[arg(long)]
        json: bool,
    },
    /// Write a generated site: equipment in bands between aisles and a
    /// serpentine patrol along every aisle, its clearance checked.
    Generate {
        /// Extent along x and y, metres.
        #[arg(long, num_args = 2, value_names = ["W", "H"])]
        size_m: Vec<f32>,
        /// Number of assets.
        #[arg(long)]
        assets: usize,
        /// RNG seed (kinds, turns, the last band's cells).
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// The scene file to write.
        #[arg(long)]
        out: PathBuf,
    },
    /// Draw the scene from above, with its paths and discretized poses.
    Render {
        /// A scene file, or a built-in scene name (triangle, linear).
        scene: String,
        /// The picture to write: .png or .svg.
        #[arg(long)]
        out: PathBuf,
        /// Only this path (all paths when omitted).
        #[arg(long)]
        path: Option<String>,
        /// Spacing of the discretized base poses, metres (v_base · T_step).
        #[arg(long, default_value_t = 1.0)]
        spacing_m: f64,
    },
}

/// The ids of the arguments given on the command line (not defaulted).
fn given(m: Option<&clap::ArgMatches>) -> std::collections::BTreeSet<String> {
    m.map(|m| {
        m.ids()
            .filter(|id| {
                m.value_source(id.as_str()) == Some(clap::parser::ValueSource::CommandLine)
            })
            .map(|id| id.to_string())
            .collect()
    })
    .unwrap_or_default()
}

/// The tick thread's small allocations (iceoryx2's per-sample shared state)
/// come from a pool reserved before the start; the rest from the system.
#[global_allocator]
static GLOBAL: lhvp_tick_alloc::TickAlloc<std::alloc::System> =
    lhvp_tick_alloc::TickAlloc::new(std::alloc::System);

/// The exit statuses, in every command's `--help`.
const EXIT_STATUS: &str = "\
Exit status:
  0      success
  1      the run failed: IO, IPC, a process that died, a patrol that did not finish
  2      usage or bad input: a flag, a file, a config key (the error names it)
  3      a check failed: a setpoint beyond a limit, a replay not bit-identical,
         a claim that does not hold (eval --assert-claims), a failed soak;
         `run`: the executor faulted (the arm braked to rest)
  4      `run`: a thread of the executor died or the tick panicked (arm braked)
  5      `run`: no valid joint state from the arm driver within --init-timeout-s
  6      `run`: the patrol did not finish within --max-s (arm braked)
  7      `run`: a tick woke too late, the process was stalled (arm braked)
  128+N  interrupted by signal N (130: Ctrl-C), after the arm was braked
`hil` passes the executor's status through.";

/// Every command's `--help` ends with the exit statuses.
fn with_exit_status(cmd: clap::Command) -> clap::Command {
    cmd.after_help(EXIT_STATUS)
        .mut_subcommands(with_exit_status)
}

/// Every flag that takes a value takes a negative number as one, so
/// `--max-s -1` gets the flag's own range error, not "unexpected argument
/// '-1'".
fn negative_numbers_are_values(cmd: clap::Command) -> clap::Command {
    cmd.mut_args(|a| {
        if a.get_action().takes_values() {
            a.allow_negative_numbers(true)
        } else {
            a
        }
    })
    .mut_subcommands(negative_numbers_are_values)
}

fn main() -> std::process::ExitCode {
    match run() {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            // A user's error is its message and its causes: never a
            // backtrace, whatever RUST_BACKTRACE says.
            eprintln!("Error: {e}");
            for cause in e.chain().skip(1) {
                eprintln!("  caused by: {cause}");
            }
            std::process::ExitCode::from(output::status_of(&e).clamp(1, 255) as u8)
        }
    }
}

fn run() -> Result<()> {
    // Resident memory flat over a long run (see the function).
    lhvp_tick_alloc::bound_allocator_retention();
    // Run folders, recordings and iceoryx2's files: the user's own.
    lhvp_runtime::bus::owner_only();
    let matches = with_exit_status(negative_numbers_are_values(
        <Cli as clap::CommandFactory>::command(),
    ))
    .get_matches();
    let cli =
        <Cli as clap::FromArgMatches>::from_arg_matches(&matches).unwrap_or_else(|e| e.exit());
    output::init_tracing(cli.verbose, cli.quiet);
    // What was asked, for -v; where and with what, for -vv; every argument
    // as parsed, for -vvv.
    tracing::info!(
        "lhvp {}: {}",
        env!("CARGO_PKG_VERSION"),
        std::env::args().skip(1).collect::<Vec<_>>().join(" ")
    );
    tracing::debug!(
        "working directory {}; {} cores; iceoryx2 namespace {}",
        std::env::current_dir().map_or_else(|e| e.to_string(), |d| d.display().to_string()),
        std::thread::available_parallelism().map_or(1, |n| n.get()),
        std::env::var(lhvp_runtime::bus::NAMESPACE_ENV).unwrap_or_else(|_| "(default)".into())
    );
    tracing::trace!("arguments as parsed: {matches:?}");
    match cli.command {
        Command::Robot {
            command: RobotCommand::Check { robot, json },
        } => robot_cmd::check(robot.as_deref(), json),
        Command::Plan(args) => plan_cmd::plan(&args),
        Command::Sim(args) => sim_cmd::sim(&args),
        Command::Replay { file, partial } => sim_cmd::replay(&file, partial),
        Command::Run(args) => run_cmd::run(&args, &given(matches.subcommand_matches("run"))),
        Command::MockBase(args) => mock_cmd::mock_base(&args),
        Command::MockArm(args) => mock_cmd::mock_arm(&args),
        Command::Hil(args) => hil_cmd::hil(&args),
        Command::Eval(args) => eval_cmd::eval(&args),
        Command::Soak(args) => soak_cmd::soak(&args),
        Command::Bench {
            command: BenchCommand::Latency(args),
        } => latency_cmd::bench_latency(&args),
        Command::Bench {
            command: BenchCommand::Raycast(args),
        } => bench_cmd::raycast(&args),
        Command::Bench {
            command: BenchCommand::Plan(args),
        } => bench_cmd::plan(&args),
        Command::Scene {
            command:
                SceneCommand::Info {
                    scene,
                    spacing_m,
                    json,
                },
        } => {
            check_spacing(spacing_m)?;
            scene_cmd::info(&scene, spacing_m, json)
        }
        Command::Scene {
            command:
                SceneCommand::Generate {
                    size_m,
                    assets,
                    seed,
                    out,
                },
        } => scene_cmd::generate(&size_m, assets, seed, &out),
        Command::Scene {
            command:
                SceneCommand::Render {
                    scene,
                    out,
                    path,
                    spacing_m,
                },
        } => {
            check_spacing(spacing_m)?;
            scene_cmd::render(&scene, &out, path.as_deref(), spacing_m)
                .with_context(|| format!("rendering {}", out.display()))
        }
    }
}

fn check_spacing(spacing_m: f64) -> Result<()> {
    if !(spacing_m.is_finite() && spacing_m > 0.0) {
        bail!("--spacing-m must be a finite number > 0 (metres), got {spacing_m}");
    }
    Ok(())
}
