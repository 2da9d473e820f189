//! Live ROS 2 verbs (feature `ros2`): `record` for a fixed number of episodes, and
//! `sim-robot`. Interactive recording is in [`super::keys`].

use std::path::PathBuf;
use std::time::Duration;

use anyhow::{Context, Result, bail};
use dynamac_core::{Cancel, Control};
use dynamac_recorder::live::{DdsOptions, Health};
use dynamac_workflows::record::{Marked, MarkedEvent, RecordSetup, Saved, Session};
use dynamac_workflows::sim_robot::{self, SimRobotSpec};

/// Where DDS talks, shared by `record` and `sim-robot`.
#[derive(Debug, clap::Args)]
pub struct DdsArgs {
    /// ROS 2 domain id, 0 to 232 (the RTPS port mapping, 7400 + 250 × id, runs past port
    /// 65535 above that).
    #[arg(long, env = "ROS_DOMAIN_ID", default_value_t = 0,
          value_parser = clap::value_parser!(u16).range(0..=i64::from(dynamac_recorder::live::dds::MAX_DOMAIN_ID)))]
    pub domain_id: u16,
    /// Use only the loopback interface (a simulated robot on this machine).
    #[arg(long)]
    pub loopback: bool,
}

impl DdsArgs {
    pub fn options(&self) -> DdsOptions {
        DdsOptions {
            domain_id: self.domain_id,
            loopback_only: self.loopback,
        }
    }
}

/// A flag set on SIGINT/SIGTERM, so loops can finish the current file properly.
pub fn stop_flag() -> Result<Cancel> {
    let stop = Cancel::new();
    let s = stop.clone();
    ctrlc::set_handler(move || s.cancel()).context("installing the SIGINT/SIGTERM handler")?;
    Ok(stop)
}

/// Arguments of `record`.
#[derive(Debug, clap::Args)]
pub struct RecordArgs {
    /// Dataset folder (created if absent; an existing one must have the same setup).
    pub dataset: PathBuf,
    /// Topic-map preset (`franka-bimanual`, `franka-single`).
    #[arg(long, default_value = "franka-bimanual")]
    pub preset: String,
    /// Task name (default: the existing dataset's). For a dynamac-sim task its objects
    /// are the frames unless --objects is given.
    #[arg(long)]
    pub task: Option<String>,
    /// Object (frame) names, comma-separated.
    #[arg(long, value_delimiter = ',')]
    pub objects: Option<Vec<String>>,
    /// Episodes to record (default 1). With neither --episodes nor --duration and a
    /// terminal on stdin, `record` is interactive: space starts an episode, → saves it,
    /// ← re-records (discards the current or last episode and starts again), Esc saves
    /// the episode in progress and quits. With --episodes and no --duration, each episode
    /// is cut by the robot side's markers on /dynamac/episode (start … end).
    #[arg(long)]
    pub episodes: Option<usize>,
    /// Length of each episode, seconds (simulated seconds with --use-sim-time). Without it,
    /// episodes are cut by the markers on /dynamac/episode.
    #[arg(long)]
    pub duration: Option<f64>,
    /// Seconds to wait for every required topic before each episode.
    #[arg(long, default_value_t = 30.0)]
    pub wait: f64,
    /// Control rate of a new dataset, Hz.
    #[arg(long, default_value_t = 20.0)]
    pub rate_hz: f64,
    /// Who demonstrates.
    #[arg(long, default_value = "")]
    pub operator: String,
    /// Also record the simulator's ground truth that `sim-robot --ground-truth` publishes, so
    /// `dynamac review` can score the dataset (part of the dataset's setup).
    #[arg(long)]
    pub ground_truth: bool,
    /// Base calibration (TOML, `[bases.<arm>] p = [x, y, z]`, `q = [w, x, y, z]`): where
    /// each arm's base stands in the world, over the preset's and /tf_static's (see
    /// docs/commanding.md).
    #[arg(long)]
    pub calibration: Option<PathBuf>,
    /// Follow /clock (a simulator's time, as ROS 2 nodes' use_sim_time): --duration counts
    /// simulated seconds. Episodes are cut by header stamps either way.
    #[arg(long)]
    pub use_sim_time: bool,
    #[command(flatten)]
    pub dds: DdsArgs,
}

impl RecordArgs {
    pub fn setup(&self) -> RecordSetup {
        RecordSetup {
            dataset: self.dataset.clone(),
            preset: self.preset.clone(),
            task: self.task.clone(),
            objects: self.objects.clone(),
            rate_hz: self.rate_hz,
            ground_truth: self.ground_truth,
            calibration: self.calibration.clone(),
            use_sim_time: self.use_sim_time,
        }
    }
}

/// What `record` prints. On a terminal the health block ([`Health::status_lines`]: one
/// line per arm) is redrawn in place below the messages; in a log each health update is
/// one line.
struct Out {
    terminal: bool,
}

impl Out {
    fn new() -> Self {
        use std::io::IsTerminal;
        Self {
            terminal: std::io::stderr().is_terminal(),
        }
    }

    /// A message on stderr, above the health block.
    fn note(&self, m: String) {
        if self.terminal {
            super::keys::say(&m);
        } else {
            eprintln!("{m}");
        }
    }

    /// A result on stdout, where the health block was.
    fn print(&self, m: String) {
        if self.terminal {
            super::keys::clear_block();
        }
        println!("{m}");
    }

    /// The recorder's health after `prefix`.
    fn health(&self, prefix: &str, h: &Health) {
        if self.terminal {
            let mut lines = h.status_lines();
            if let Some(first) = lines.first_mut() {
                *first = format!("{prefix} {first}");
            }
            super::keys::status(&lines);
        } else {
            eprintln!("{prefix} {}", h.status_line());
        }
    }
}

/// `eprintln!` through [`Out::note`].
macro_rules! note {
    ($out:expr, $($t:tt)*) => { $out.note(format!($($t)*)) };
}

/// `println!` through [`Out::print`].
macro_rules! say_out {
    ($out:expr, $($t:tt)*) => { $out.print(format!($($t)*)) };
}

/// Runs `record`: interactive (keys) when stdin is a terminal and neither --episodes nor
/// --duration is given, else N episodes of a fixed length.
pub fn record(a: RecordArgs) -> Result<()> {
    use std::io::IsTerminal;
    if a.episodes.is_none() && a.duration.is_none() && std::io::stdin().is_terminal() {
        return super::keys::record_interactive(&a);
    }
    let Some(duration) = a.duration else {
        if a.episodes.is_some() {
            return record_marked(&a);
        }
        bail!(
            "--duration is required unless recording interactively (a terminal on stdin, no --episodes) or by markers (--episodes without --duration)"
        );
    };
    if !(duration.is_finite() && duration > 0.0) {
        bail!("--duration must be positive, got {duration}");
    }
    let episodes = a.episodes.unwrap_or(1);
    let out = Out::new();
    let mut session = Session::open(&a.setup(), a.dds.options(), &a.operator)?;
    let stop = stop_flag()?;
    let control = Control::none().with_cancel(&stop);
    let mut discarded = 0usize;
    for ep in 1..=episodes {
        let waited =
            session.wait_for_topics(Duration::from_secs_f64(a.wait), control, &mut |silent| {
                note!(out, "[{ep}/{episodes}] waiting for: {}", silent.join(", "))
            });
        match waited {
            Err(dynamac_workflows::Error::Cancelled) => break,
            other => other?,
        }
        note!(out, "[{ep}/{episodes}] recording");
        let saved = session.record_for(Duration::from_secs_f64(duration), control, &mut |h| {
            out.health(&format!("[{ep}/{episodes}]"), h);
        })?;
        match saved {
            Saved::Episode(s) => {
                say_out!(
                    out,
                    "saved {} ({:.1} s, {} messages, {} dropped)",
                    s.path.display(),
                    s.entry.duration_s,
                    s.entry.messages,
                    s.health.episode_drops()
                );
                say_out!(out, "{}", super::keys::verdict(&a.dataset, &s.entry.file));
            }
            Saved::Discarded { path, silent } => {
                discarded += 1;
                note!(
                    out,
                    "episode {ep} discarded to {}: required topics silent: {}",
                    path.display(),
                    silent.join(", ")
                );
            }
        }
        if stop.is_cancelled() {
            break;
        }
    }
    finish(session, discarded, episodes, &stop, &a.dataset, &out)
}

/// Ends a recording session and says what it saved; discarded episodes fail the command.
fn finish(
    session: Session,
    discarded: usize,
    episodes: usize,
    stop: &Cancel,
    dataset: &std::path::Path,
    out: &Out,
) -> Result<()> {
    let saved = session.saved();
    session.finish()?;
    if discarded > 0 {
        bail!("{discarded} of {episodes} episodes discarded (see above)");
    }
    if stop.is_cancelled() {
        say_out!(out, "interrupted: {saved} of {episodes} episodes saved");
    } else {
        say_out!(out, "{saved} episodes saved to {}", dataset.display());
    }
    Ok(())
}

/// `record --episodes N` without `--duration`: N episodes, each from a start marker to an
/// end marker on /dynamac/episode. Markers that do not fit are reported and recorded as
/// nothing; an episode whose topics began late is discarded and does not count.
fn record_marked(a: &RecordArgs) -> Result<()> {
    let episodes = a.episodes.unwrap_or(1);
    let out = Out::new();
    let mut session = Session::open(&a.setup(), a.dds.options(), &a.operator)?;
    let stop = stop_flag()?;
    let control = Control::none().with_cancel(&stop);
    let mut discarded = 0usize;
    let mut ep = 1;
    while ep <= episodes && !stop.is_cancelled() {
        let waited =
            session.wait_for_topics(Duration::from_secs_f64(a.wait), control, &mut |silent| {
                note!(out, "[{ep}/{episodes}] waiting for: {}", silent.join(", "))
            });
        match waited {
            Err(dynamac_workflows::Error::Cancelled) => break,
            other => other?,
        }
        note!(
            out,
            "[{ep}/{episodes}] waiting for a start on {}",
            dynamac_recorder::EPISODE_TOPIC
        );
        let marked = session.record_marked(control, &mut |e| match e {
            MarkedEvent::Waiting => note!(out,
                "[{ep}/{episodes}] still waiting for a start on {} (a robot without markers needs --duration)",
                dynamac_recorder::EPISODE_TOPIC
            ),
            MarkedEvent::Started(m) => {
                note!(out, "[{ep}/{episodes}] recording (robot episode {})", m.episode)
            }
            MarkedEvent::Recording(h) => out.health(&format!("[{ep}/{episodes}]"), h),
            MarkedEvent::Ignored(why) => note!(out, "[{ep}/{episodes}] {why}"),
        });
        match marked {
            Err(dynamac_workflows::Error::Cancelled) => break,
            Err(e) => return Err(e.into()),
            Ok(Marked::Saved(Saved::Episode(s))) => {
                say_out!(
                    out,
                    "saved {} ({:.1} s, {} messages, {} dropped)",
                    s.path.display(),
                    s.entry.duration_s,
                    s.entry.messages,
                    s.health.episode_drops()
                );
                say_out!(out, "{}", super::keys::verdict(&a.dataset, &s.entry.file));
                ep += 1;
            }
            Ok(Marked::Saved(Saved::Discarded { path, silent })) => {
                discarded += 1;
                note!(
                    out,
                    "episode {ep} discarded to {}: required topics silent: {}",
                    path.display(),
                    silent.join(", ")
                );
                ep += 1;
            }
            Ok(Marked::Late {
                path,
                topics,
                late_s,
            }) => note!(
                out,
                "[{ep}/{episodes}] not counted, discarded to {}: {} began {late_s:.2} s after the start marker (still being discovered); waiting for the next start",
                path.display(),
                topics.join(", ")
            ),
        }
    }
    finish(session, discarded, episodes, &stop, &a.dataset, &out)
}

/// Arguments of `sim-robot`.
#[derive(Debug, clap::Args)]
pub struct SimRobotArgs {
    /// dynamac-sim task whose scripted demonstrations are played.
    #[arg(long, default_value = "handover")]
    pub task: String,
    /// Topic-map preset naming the topics.
    #[arg(long, default_value = "franka-bimanual")]
    pub preset: String,
    /// Demonstrations to play, one after the other.
    #[arg(long, default_value_t = 1)]
    pub episodes: usize,
    /// Seed of the demonstrations.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Multiplies every publishing rate (1 = arms 1 kHz, objects 100 Hz).
    #[arg(long, default_value_t = 1.0)]
    pub rate_scale: f64,
    /// Seconds of holding the first pose before each demonstration and the last after
    /// (open loop only).
    #[arg(long, default_value_t = 1.0)]
    pub hold: f64,
    /// Also publish the simulator's ground truth (grasps, skill changes) as JSON on
    /// /dynamac/ground_truth, for `record --ground-truth`.
    #[arg(long)]
    pub ground_truth: bool,
    /// Closed loop: run DynaBench episodes in real time, follow the targets on the preset's
    /// command topics (what `dynamac deploy` publishes), and end with `success K/N`.
    #[arg(long)]
    pub closed_loop: bool,
    /// Scene dynamics of a closed-loop run: static, smooth, teleport or perturb_arm.
    #[arg(long, default_value = "static", requires = "closed_loop")]
    pub condition: dynamac_sim::Condition,
    /// Simulated seconds a closed-loop episode may last (default: the task's limit, as in
    /// DynaBench). Teleoperating (`dynamac teleop`) needs longer.
    #[arg(long, requires = "closed_loop")]
    pub time_limit: Option<f64>,
    #[command(flatten)]
    pub dds: DdsArgs,
}

/// Runs `sim-robot`.
pub fn sim_robot(a: SimRobotArgs) -> Result<()> {
    if a.closed_loop {
        return closed_loop(a);
    }
    let spec = SimRobotSpec {
        task: a.task,
        preset: a.preset,
        episodes: a.episodes,
        seed: a.seed,
        rate_scale: a.rate_scale,
        hold_s: a.hold,
        ground_truth: a.ground_truth,
    };
    let stop = stop_flag()?;
    let published = sim_robot::run(
        &spec,
        &a.dds.options(),
        Control::none().with_cancel(&stop),
        &mut |p| {
            eprintln!(
                "sim-robot: demonstration {}/{} ({:.1} s + {:.1} s hold) on {} topics",
                p.index + 1,
                p.of,
                p.length_s,
                p.hold_s,
                p.topics
            );
        },
    )?;
    eprintln!(
        "sim-robot: published {} messages in {:.1} s",
        published.total(),
        published.elapsed_s
    );
    Ok(())
}

/// Runs `sim-robot --closed-loop`.
fn closed_loop(a: SimRobotArgs) -> Result<()> {
    use dynamac_workflows::sim_robot::closed_loop::{self, ClosedLoopSpec};
    let mut spec = ClosedLoopSpec::new(&a.task, a.condition, a.episodes, a.seed);
    spec.preset = a.preset;
    spec.time_limit_s = a.time_limit;
    let stop = stop_flag()?;
    eprintln!(
        "sim-robot: closed loop, {} × {} {} (seed {}), following {}",
        spec.episodes,
        spec.task,
        spec.condition.as_str(),
        spec.seed,
        spec.preset
    );
    let summary = closed_loop::run(
        &spec,
        &a.dds.options(),
        Control::none().with_cancel(&stop),
        &mut |d| {
            let commanded: Vec<String> = d
                .commanded
                .iter()
                .map(|(arm, n)| format!("{arm} {n}"))
                .collect();
            println!(
                "episode {}/{}: {} after {:.1} s ({:.1} s wall){} (commands applied: {})",
                d.index + 1,
                d.of,
                if d.result.success {
                    "success"
                } else {
                    "failure"
                },
                d.sim_s,
                d.wall_s,
                d.result
                    .failure
                    .as_ref()
                    .map(|f| format!(": {f}"))
                    .unwrap_or_default(),
                if commanded.is_empty() {
                    "none".to_string()
                } else {
                    commanded.join(", ")
                }
            );
        },
    )?;
    println!("success {}/{}", summary.successes, summary.episodes.len());
    Ok(())
}
