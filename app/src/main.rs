//! `dynamac`: the DynaMAC Studio command line.

mod cmd;
#[cfg(feature = "ros2")]
mod printer;
mod progress;

use clap::{Parser, Subcommand};

/// DynaMAC Studio: learn dynamic multi-stream policies from a handful of demonstrations.
///
/// Start with `dynamac demo`: it simulates demonstrations, records them as MCAP, reviews
/// them, trains, exports a model and evaluates it in static and dynamic scenes.
#[derive(Debug, Parser)]
#[command(name = "dynamac", version, propagate_version = true)]
struct Cli {
    /// More log output (-v info, -vv debug); RUST_LOG overrides.
    #[arg(short, long, action = clap::ArgAction::Count, global = true)]
    verbose: u8,
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// The whole pipeline on a simulated task: demos → MCAP dataset → review → train → export →
    /// evaluate (static and dynamic scenes). No robot and no ROS install needed.
    Demo(cmd::demo::Args),
    /// Train a model from a dataset folder (episodes/*.mcap + dataset.toml [+ annotations.toml]);
    /// prints what segmentation, link analysis and selection found.
    Train(cmd::train::Args),
    /// Review what training decides about a dataset: each demo's skill boundaries and their
    /// cause, links with their evidence, ω and selected frames per skill, scored against the
    /// simulator's ground truth where the episodes carry one; writes Fig. 3 and Fig. 5 style
    /// figures (PNG and SVG).
    Review(cmd::review::Args),
    /// Evaluate a model file on DynaBench in every condition of its task (static and dynamic
    /// scenes), optionally beside static frames trained on the same dataset.
    Evaluate(cmd::evaluate::Args),
    /// The desktop studio: datasets, recording, review, training, export, evaluation and
    /// teleoperation in one window.
    #[cfg(feature = "gui")]
    Studio(cmd::studio::Args),
    /// Export a dataset to another tool's format: `export lerobot DATASET -o OUT` writes a
    /// LeRobot v3.0 dataset.
    #[cfg(feature = "lerobot")]
    Export(cmd::export::Args),
    /// Validate a model file and print its arms, skills and selected frames (exit 1 with the
    /// named problem on an invalid file).
    Inspect(cmd::inspect::Args),
    /// DynaBench: train on static demos and evaluate DynaMAC and its ablations in static,
    /// smoothly moving, teleporting and arm-perturbed scenes; writes results.csv and results.md.
    Bench(cmd::bench::Args),
    /// Record N episodes of fixed length from live ROS 2 topics into a dataset (no keyboard);
    /// exit 1 naming any required topic that stayed silent.
    #[cfg(feature = "ros2")]
    Record(cmd::live::RecordArgs),
    /// Publish dynamac-sim scripted demonstrations on a preset's ROS 2 topics at robot rates
    /// (arms 1 kHz, objects 100 Hz): a robot to record from without a robot.
    #[cfg(feature = "ros2")]
    SimRobot(cmd::live::SimRobotArgs),
    /// Run a model on a robot over ROS 2: subscribe to its frames and end-effectors, step the
    /// policy, publish targets through the safety layer (limits on, nothing moves until
    /// started, stops latched); a status line and /dynamac/status tell what it does.
    #[cfg(feature = "ros2")]
    Deploy(cmd::deploy::Args),
    /// Drive arms over ROS 2 from the keyboard (or a script) through the safety layer, Shift
    /// as the deadman, recording episodes with LeRobot's keys (space, →, ←).
    #[cfg(feature = "ros2")]
    Teleop(cmd::teleop::Args),
    /// Rewrite a crashed `.mcap.partial` (or truncated `.mcap`) into a valid episode.
    Recover(cmd::record::RecoverArgs),
    /// Import rosbag2 MCAP bags into a dataset, interpreted with a topic map.
    Import(cmd::record::ImportArgs),
}

/// Logs to stderr; with `ros2`, RustDDS's end of an event loop is noted for the nodes.
fn init_tracing(filter: tracing_subscriber::EnvFilter) {
    use tracing_subscriber::prelude::*;
    let registry = tracing_subscriber::registry()
        .with(filter)
        .with(tracing_subscriber::fmt::layer().with_writer(std::io::stderr));
    #[cfg(feature = "ros2")]
    let registry = registry.with(dynamac_recorder::live::event_loop::EventLoopWatch);
    registry.init();
}

fn main() -> std::process::ExitCode {
    quiet_on_closed_pipe();
    let cli = Cli::parse();
    let level = match cli.verbose {
        0 => "warn",
        1 => "info",
        _ => "debug",
    };
    // RustDDS logs every unreachable discovery locator as a warning; keep it for -vv. Its
    // threads' ends stay in: after them a node hears nothing more (see
    // `dynamac_recorder::live::event_loop`).
    let dds = if cli.verbose < 2 {
        ",rustdds=off,rustdds::rtps::dp_event_loop=error,rustdds::discovery::discovery=error,\
         ros2_client=error"
    } else {
        ""
    };
    let filter = tracing_subscriber::EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new(format!("{level}{dds}")));
    init_tracing(filter);
    let result = match cli.command {
        Command::Demo(a) => cmd::demo::run(a),
        Command::Train(a) => cmd::train::run(a),
        Command::Review(a) => cmd::review::run(a),
        Command::Inspect(a) => cmd::inspect::run(a),
        #[cfg(feature = "lerobot")]
        Command::Export(a) => cmd::export::run(a),
        Command::Evaluate(a) => cmd::evaluate::run(a),
        #[cfg(feature = "gui")]
        Command::Studio(a) => cmd::studio::run(a),
        Command::Bench(a) => cmd::bench::run(a),
        #[cfg(feature = "ros2")]
        Command::Record(a) => cmd::live::record(a),
        #[cfg(feature = "ros2")]
        Command::SimRobot(a) => cmd::live::sim_robot(a),
        #[cfg(feature = "ros2")]
        Command::Deploy(a) => cmd::deploy::run(a),
        #[cfg(feature = "ros2")]
        Command::Teleop(a) => cmd::teleop::run(a),
        Command::Recover(a) => cmd::record::recover(a),
        Command::Import(a) => cmd::record::import(a),
    };
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {}", describe(&e));
            std::process::ExitCode::FAILURE
        }
    }
}

/// `dynamac review DATASET | head` closes stdout early; like other CLI tools, stop quietly
/// then instead of reporting a panic. (`print!` panics on a closed pipe, and the process
/// ignores SIGPIPE, so this is where it can be caught.)
fn quiet_on_closed_pipe() {
    let default = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        let payload = info.payload();
        let msg = payload
            .downcast_ref::<String>()
            .map(String::as_str)
            .or_else(|| payload.downcast_ref::<&str>().copied())
            .unwrap_or("");
        if msg.starts_with("failed printing to stdout") && msg.contains("Broken pipe") {
            std::process::exit(0);
        }
        default(info);
    }));
}

/// The error and its causes on one line, without repeating a cause that the message above it
/// already quotes (library errors often include their source's text).
fn describe(e: &anyhow::Error) -> String {
    let mut out = String::new();
    for cause in e.chain() {
        let text = cause.to_string();
        if out.contains(&text) {
            continue;
        }
        if !out.is_empty() {
            out.push_str(": ");
        }
        out.push_str(&text);
    }
    out
}
