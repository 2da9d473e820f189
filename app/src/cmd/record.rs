//! Recording verbs: `record` and `sim-robot` (feature `ros2`: live DDS), `recover` and
//! `import` (offline, always built).

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use dynamac_recorder::{DatasetConfig, DatasetDir, EpisodeMeta, TopicMap};

/// Arguments of `recover`.
#[derive(Debug, clap::Args)]
pub struct RecoverArgs {
    /// A crashed `NNNN.mcap.partial` (or a truncated `.mcap`).
    pub file: PathBuf,
    /// Output file (default: `NNNN.mcap` for a partial, `<stem>.recovered.mcap` otherwise).
    #[arg(short, long)]
    pub output: Option<PathBuf>,
}

/// Runs `recover`.
pub fn recover(a: RecoverArgs) -> Result<()> {
    let out = a
        .output
        .unwrap_or_else(|| dynamac_recorder::recover::recovered_path(&a.file));
    let r = dynamac_recorder::recover::recover_to(&a.file, &out)
        .with_context(|| format!("recovering {}", a.file.display()))?;
    println!(
        "{}: {} messages kept from {} complete chunks",
        r.output.display(),
        r.messages_kept,
        r.chunks_kept
    );
    match &r.damage {
        Some(d) => println!("damage: {d}"),
        None => println!("the input was complete"),
    }
    Ok(())
}

/// Arguments of `import`.
#[derive(Debug, clap::Args)]
pub struct ImportArgs {
    /// rosbag2 MCAP bags (a `.mcap` file or a bag directory holding one), one episode each.
    #[arg(required = true)]
    pub bags: Vec<PathBuf>,
    /// Topic map (TOML): which topics are which arm's pose and gripper and which object.
    #[arg(long)]
    pub map: PathBuf,
    /// Dataset folder (created if absent).
    #[arg(short = 'o', long = "output")]
    pub dataset: PathBuf,
    /// Task name of a new dataset (default: the first bag's file stem).
    #[arg(long)]
    pub task: Option<String>,
    /// Control rate of a new dataset, Hz.
    #[arg(long, default_value_t = 20.0)]
    pub rate_hz: f64,
}

/// Opens `dir` and checks it has `setup`, or creates it with `setup`.
fn open_or_create(dir: &Path, setup: &DatasetConfig) -> Result<DatasetDir> {
    if dir.join(dynamac_recorder::dataset::DATASET_FILE).exists() {
        let ds = DatasetDir::open(dir).with_context(|| format!("opening {}", dir.display()))?;
        ds.check_setup(setup)?;
        Ok(ds)
    } else {
        Ok(DatasetDir::create(dir, setup)
            .with_context(|| format!("creating dataset {}", dir.display()))?)
    }
}

/// Runs `import`.
pub fn import(a: ImportArgs) -> Result<()> {
    let topics = TopicMap::load(&a.map)?;
    let task = match (&a.task, a.bags.first()) {
        (Some(t), _) => t.clone(),
        (None, Some(b)) => b
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "imported".into()),
        (None, None) => "imported".into(),
    };
    let setup = if a
        .dataset
        .join(dynamac_recorder::dataset::DATASET_FILE)
        .exists()
        && a.task.is_none()
    {
        // Importing into an existing dataset: its task, our topic map (checked below).
        let existing = DatasetDir::open(&a.dataset)?.config();
        DatasetConfig::new(&existing.task, existing.rate_hz, topics.clone())
    } else {
        DatasetConfig::new(&task, a.rate_hz, topics.clone())
    };
    let mut ds = open_or_create(&a.dataset, &setup)?;
    let mut meta = EpisodeMeta::new(&setup.task, &topics);
    for bag in &a.bags {
        let demo = dynamac_recorder::import_bag(bag, &topics)
            .with_context(|| format!("importing {}", bag.display()))?;
        meta.notes = format!("imported from {}", bag.display());
        let e = ds.add_demonstration(&demo, &meta)?;
        println!("{} → {} ({:.1} s)", bag.display(), e.file, e.duration_s);
    }
    println!("{}: {} episodes", ds.root().display(), ds.episodes().len());
    Ok(())
}

#[cfg(feature = "ros2")]
pub use live::{RecordArgs, SimRobotArgs, record, sim_robot};

#[cfg(feature = "ros2")]
mod live {
    use std::collections::BTreeMap;
    use std::path::PathBuf;
    use std::sync::Arc;
    use std::sync::atomic::{AtomicBool, Ordering};
    use std::time::{Duration, Instant};

    use anyhow::{Context, Result, bail};
    use dynamac_recorder::live::{DdsOptions, LiveConfig, LiveRecorder, Payload, TopicPublisher};
    use dynamac_recorder::msg::{
        Header, JointState, MsgType, PoseStamped, RosPose, TfMessage, TransformStamped,
    };
    use dynamac_recorder::writer::wall_now_ns;
    use dynamac_recorder::{
        DatasetConfig, DatasetDir, EpisodeMeta, ObjectSource, RecorderError, TopicMap,
    };

    /// Where DDS talks, shared by `record` and `sim-robot`.
    #[derive(Debug, clap::Args)]
    pub struct DdsArgs {
        /// ROS 2 domain id (default: $ROS_DOMAIN_ID, else 0).
        #[arg(long)]
        pub domain_id: Option<u16>,
        /// Use only the loopback interface (a simulated robot on this machine).
        #[arg(long)]
        pub loopback: bool,
    }

    impl DdsArgs {
        fn options(&self) -> DdsOptions {
            let env = std::env::var("ROS_DOMAIN_ID")
                .ok()
                .and_then(|v| v.parse().ok());
            DdsOptions {
                domain_id: self.domain_id.or(env).unwrap_or(0),
                loopback_only: self.loopback,
            }
        }
    }

    /// Sets a flag on SIGINT/SIGTERM, so loops can finish the current file properly.
    fn stop_flag() -> Result<Arc<AtomicBool>> {
        let stop = Arc::new(AtomicBool::new(false));
        let s = stop.clone();
        ctrlc::set_handler(move || s.store(true, Ordering::SeqCst))
            .context("installing the SIGINT/SIGTERM handler")?;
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
        /// the episode in progress and quits.
        #[arg(long)]
        pub episodes: Option<usize>,
        /// Length of each episode, seconds (required unless interactive).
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
        #[command(flatten)]
        pub dds: DdsArgs,
    }

    fn setup_for(a: &RecordArgs) -> Result<DatasetConfig> {
        let existing = if a
            .dataset
            .join(dynamac_recorder::dataset::DATASET_FILE)
            .exists()
        {
            Some(DatasetDir::open(&a.dataset)?.config())
        } else {
            None
        };
        let task = match (&a.task, &existing) {
            (Some(t), _) => t.clone(),
            (None, Some(e)) => e.task.clone(),
            (None, None) => bail!(
                "{} is not a dataset yet: give --task to create it",
                a.dataset.display()
            ),
        };
        let objects: Vec<String> = match (&a.objects, dynamac_sim::task(&task), &existing) {
            (Some(o), ..) => o.clone(),
            (None, Ok(t), _) => t.objects(),
            (None, Err(_), Some(e)) => e.frames.clone(),
            (None, Err(_), None) => Vec::new(),
        };
        let objs: Vec<&str> = objects.iter().map(String::as_str).collect();
        let topics = TopicMap::from_preset(&a.preset, &[], &objs)?;
        let rate = existing.as_ref().map_or(a.rate_hz, |e| e.rate_hz);
        Ok(DatasetConfig::new(&task, rate, topics))
    }

    /// Runs `record`: interactive (keys) when stdin is a terminal and neither --episodes
    /// nor --duration is given, else N episodes of a fixed length.
    pub fn record(a: RecordArgs) -> Result<()> {
        use std::io::IsTerminal;
        if a.episodes.is_none() && a.duration.is_none() && std::io::stdin().is_terminal() {
            return keys::record_interactive(&a);
        }
        let Some(duration) = a.duration else {
            bail!(
                "--duration is required unless recording interactively (a terminal on stdin, no --episodes)"
            );
        };
        if !(duration.is_finite() && duration > 0.0) {
            bail!("--duration must be positive, got {duration}");
        }
        let episodes = a.episodes.unwrap_or(1);
        let setup = setup_for(&a)?;
        let ds = super::open_or_create(&a.dataset, &setup)?;
        let stop = stop_flag()?;
        let mut rec = LiveRecorder::start(
            ds,
            LiveConfig {
                dds: a.dds.options(),
                ..LiveConfig::default()
            },
        )?;
        let mut meta = EpisodeMeta::new(&setup.task, &setup.topics);
        meta.operator = a.operator.clone();
        let mut saved = 0usize;
        let mut silent_all: Vec<String> = Vec::new();
        'episodes: for ep in 0..episodes {
            // Wait until every required topic is alive: an episode without them is useless.
            let t0 = Instant::now();
            let mut last_line = Instant::now();
            loop {
                let h = rec.health();
                if h.silent_required.is_empty() {
                    break;
                }
                if stop.load(Ordering::SeqCst) {
                    break 'episodes;
                }
                if t0.elapsed().as_secs_f64() > a.wait {
                    bail!(
                        "required topics silent for {:.0} s: {}",
                        a.wait,
                        h.silent_required.join(", ")
                    );
                }
                if last_line.elapsed() >= Duration::from_secs(1) {
                    last_line = Instant::now();
                    eprintln!(
                        "[{}/{}] waiting for: {}",
                        ep + 1,
                        episodes,
                        h.silent_required.join(", ")
                    );
                }
                std::thread::sleep(Duration::from_millis(50));
            }
            let path = rec.start_episode(&meta)?;
            eprintln!("[{}/{}] recording {}", ep + 1, episodes, path.display());
            let started = Instant::now();
            let mut last_line = Instant::now();
            let length = Duration::from_secs_f64(duration);
            while started.elapsed() < length && !stop.load(Ordering::SeqCst) {
                std::thread::sleep(Duration::from_millis(20));
                if last_line.elapsed() >= Duration::from_secs(1) {
                    last_line = Instant::now();
                    eprintln!("[{}/{}] {}", ep + 1, episodes, rec.health().status_line());
                }
            }
            match rec.stop_and_save() {
                Ok(s) => {
                    saved += 1;
                    println!(
                        "saved {} ({:.1} s, {} messages, {} dropped)",
                        s.path.display(),
                        s.entry.duration_s,
                        s.entry.messages,
                        s.health.episode_drops()
                    );
                }
                Err(RecorderError::SilentTopics { path, topics }) => {
                    eprintln!(
                        "episode {} discarded to {}: silent topics {}",
                        ep + 1,
                        path.display(),
                        topics.join(", ")
                    );
                    silent_all.extend(topics);
                }
                Err(e) => return Err(e.into()),
            }
            if stop.load(Ordering::SeqCst) {
                break;
            }
        }
        let interrupted = stop.load(Ordering::SeqCst);
        rec.close();
        if !silent_all.is_empty() {
            silent_all.sort();
            silent_all.dedup();
            bail!("required topics were silent: {}", silent_all.join(", "));
        }
        if interrupted {
            println!("interrupted: {saved} of {} episodes saved", episodes);
        } else {
            println!("{saved} episodes saved to {}", a.dataset.display());
        }
        Ok(())
    }

    /// Interactive `record`: LeRobot-style keys in raw mode.
    pub(super) mod keys {
        use std::io::Write;
        use std::sync::atomic::Ordering;
        use std::time::{Duration, Instant};

        use anyhow::{Context, Result};
        use crossterm::event::{self, Event, KeyCode, KeyEvent, KeyEventKind, KeyModifiers};
        use dynamac_recorder::live::{LiveConfig, LiveRecorder};
        use dynamac_recorder::{EpisodeMeta, RecorderError};

        use super::RecordArgs;

        /// The keys `record` listens to.
        #[derive(Debug, Clone, Copy, PartialEq, Eq)]
        pub enum Key {
            /// Space.
            Space,
            /// →.
            Right,
            /// ←.
            Left,
            /// Esc, `q`, or Ctrl-C (raw mode turns Ctrl-C into a key, not a signal).
            Quit,
            /// Anything else.
            Other,
        }

        impl From<KeyEvent> for Key {
            fn from(k: KeyEvent) -> Self {
                match k.code {
                    KeyCode::Char(' ') => Key::Space,
                    KeyCode::Right => Key::Right,
                    KeyCode::Left => Key::Left,
                    KeyCode::Esc | KeyCode::Char('q') => Key::Quit,
                    KeyCode::Char('c') if k.modifiers.contains(KeyModifiers::CONTROL) => Key::Quit,
                    _ => Key::Other,
                }
            }
        }

        /// What a key does.
        #[derive(Debug, Clone, Copy, PartialEq, Eq)]
        pub enum Action {
            /// Start an episode.
            Start,
            /// Stop the episode and add it to the dataset.
            Save,
            /// Discard the episode being recorded (or, when idle, the last one saved) and
            /// start a new one.
            Rerecord,
            /// Save the episode in progress, if any, and quit.
            Quit,
            /// Nothing (a key that means nothing in this state).
            Ignore,
        }

        /// The key map, LeRobot's plus space to start: a pure function so it is tested
        /// without a terminal. Space while recording and → while idle are ignored rather
        /// than guessed at: a double press must not end or start an episode by surprise.
        pub fn action(key: Key, recording: bool) -> Action {
            match (key, recording) {
                (Key::Space, false) => Action::Start,
                (Key::Right, true) => Action::Save,
                (Key::Left, _) => Action::Rerecord,
                (Key::Quit, _) => Action::Quit,
                _ => Action::Ignore,
            }
        }

        /// Leaves raw mode however the loop ends (error, panic unwinding, quit).
        struct RawMode;

        impl RawMode {
            fn enable() -> Result<Self> {
                crossterm::terminal::enable_raw_mode()
                    .context("switching the terminal to raw mode")?;
                Ok(Self)
            }
        }

        impl Drop for RawMode {
            fn drop(&mut self) {
                let _ = crossterm::terminal::disable_raw_mode();
            }
        }

        /// A line above the status line (raw mode needs the carriage return).
        fn say(msg: &str) {
            let mut e = std::io::stderr();
            let _ = write!(e, "\r\x1b[2K{msg}\r\n");
            let _ = e.flush();
        }

        /// The status line, cut to the terminal's width: a wrapped line cannot be redrawn
        /// in place (the carriage return only goes back to the start of the last row).
        fn status(msg: &str) {
            let width = crossterm::terminal::size().map_or(80, |(w, _)| usize::from(w));
            let line: String = msg.chars().take(width.saturating_sub(1)).collect();
            let mut e = std::io::stderr();
            let _ = write!(e, "\r\x1b[2K{line}");
            let _ = e.flush();
        }

        fn report_save(rec: &mut LiveRecorder) -> Result<bool> {
            match rec.stop_and_save() {
                Ok(s) => {
                    say(&format!(
                        "saved {} ({:.1} s, {} messages, {} dropped)",
                        s.path.display(),
                        s.entry.duration_s,
                        s.entry.messages,
                        s.health.episode_drops()
                    ));
                    Ok(true)
                }
                Err(RecorderError::SilentTopics { path, topics }) => {
                    say(&format!(
                        "episode discarded to {}: silent topics {}",
                        path.display(),
                        topics.join(", ")
                    ));
                    Ok(false)
                }
                Err(e) => Err(e.into()),
            }
        }

        /// Runs the interactive loop until Esc (or SIGTERM).
        pub fn record_interactive(a: &RecordArgs) -> Result<()> {
            let setup = super::setup_for(a)?;
            let ds = super::super::open_or_create(&a.dataset, &setup)?;
            let stop = super::stop_flag()?;
            let mut rec = LiveRecorder::start(
                ds,
                LiveConfig {
                    dds: a.dds.options(),
                    ..LiveConfig::default()
                },
            )?;
            let mut meta = EpisodeMeta::new(&setup.task, &setup.topics);
            meta.operator = a.operator.clone();
            let raw = RawMode::enable()?;
            say(&format!(
                "recording into {} — space: start   →: save   ←: re-record   Esc: save and quit",
                a.dataset.display()
            ));
            let mut saved = 0usize;
            let mut last_status = Instant::now() - Duration::from_secs(1);
            let result = loop {
                if stop.load(Ordering::SeqCst) {
                    break Ok(Action::Quit);
                }
                if last_status.elapsed() >= Duration::from_millis(500) {
                    last_status = Instant::now();
                    let h = rec.health();
                    let line = if h.recording || h.silent_required.is_empty() {
                        h.status_line()
                    } else {
                        format!("idle | waiting for: {}", h.silent_required.join(", "))
                    };
                    status(&format!("[{saved} saved] {line}"));
                }
                match event::poll(Duration::from_millis(50)) {
                    Ok(true) => {}
                    Ok(false) => continue,
                    Err(e) => break Err(anyhow::Error::new(e).context("reading the keyboard")),
                }
                let key = match event::read() {
                    Ok(Event::Key(k)) if k.kind != KeyEventKind::Release => Key::from(k),
                    Ok(_) => continue,
                    Err(e) => break Err(anyhow::Error::new(e).context("reading the keyboard")),
                };
                let step = (|| -> Result<Option<Action>> {
                    match action(key, rec.is_recording()) {
                        Action::Start => {
                            let silent = rec.health().silent_required;
                            if silent.is_empty() {
                                let p = rec.start_episode(&meta)?;
                                say(&format!("recording {}", p.display()));
                            } else {
                                say(&format!(
                                    "not starting: silent topics {}",
                                    silent.join(", ")
                                ));
                            }
                        }
                        Action::Save => {
                            if report_save(&mut rec)? {
                                saved += 1;
                            }
                        }
                        Action::Rerecord => {
                            let was_recording = rec.is_recording();
                            let gone = rec.discard()?;
                            if !was_recording && gone.is_some() {
                                saved = saved.saturating_sub(1);
                            }
                            match gone {
                                Some(f) => say(&format!("discarded {f} (moved to discarded/)")),
                                None => say("nothing to discard"),
                            }
                            let p = rec.start_episode(&meta)?;
                            say(&format!("re-recording {}", p.display()));
                        }
                        Action::Quit => return Ok(Some(Action::Quit)),
                        Action::Ignore => {}
                    }
                    Ok(None)
                })();
                match step {
                    Ok(Some(q)) => break Ok(q),
                    Ok(None) => {}
                    Err(e) => break Err(e),
                }
            };
            if rec.is_recording() && report_save(&mut rec)? {
                saved += 1;
            }
            drop(raw);
            rec.close();
            eprintln!();
            result?;
            println!("{saved} episodes saved to {}", a.dataset.display());
            Ok(())
        }

        #[cfg(test)]
        mod tests {
            use super::*;

            #[test]
            fn lerobot_keys_map_to_actions() {
                assert_eq!(action(Key::Space, false), Action::Start);
                assert_eq!(action(Key::Space, true), Action::Ignore);
                assert_eq!(action(Key::Right, true), Action::Save);
                assert_eq!(action(Key::Right, false), Action::Ignore);
                assert_eq!(action(Key::Left, true), Action::Rerecord);
                assert_eq!(action(Key::Left, false), Action::Rerecord);
                assert_eq!(action(Key::Quit, true), Action::Quit);
                assert_eq!(action(Key::Quit, false), Action::Quit);
                assert_eq!(action(Key::Other, true), Action::Ignore);
            }

            #[test]
            fn terminal_events_become_keys() {
                let k = |c| KeyEvent::new(c, KeyModifiers::NONE);
                assert_eq!(Key::from(k(KeyCode::Char(' '))), Key::Space);
                assert_eq!(Key::from(k(KeyCode::Right)), Key::Right);
                assert_eq!(Key::from(k(KeyCode::Left)), Key::Left);
                assert_eq!(Key::from(k(KeyCode::Esc)), Key::Quit);
                assert_eq!(Key::from(k(KeyCode::Char('q'))), Key::Quit);
                assert_eq!(Key::from(k(KeyCode::Char('c'))), Key::Other);
                assert_eq!(
                    Key::from(KeyEvent::new(KeyCode::Char('c'), KeyModifiers::CONTROL)),
                    Key::Quit
                );
                assert_eq!(Key::from(k(KeyCode::Enter)), Key::Other);
            }
        }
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
        /// Seconds of holding the first pose before each demonstration and the last after.
        #[arg(long, default_value_t = 1.0)]
        pub hold: f64,
        #[command(flatten)]
        pub dds: DdsArgs,
    }

    /// Placeholder arm joints: dynamac-sim is Cartesian (floating grippers), so there are
    /// no joint angles; the topic exists so recorders see the same topics as on a Franka.
    const ARM_JOINTS: [&str; 7] = [
        "fr3_joint1",
        "fr3_joint2",
        "fr3_joint3",
        "fr3_joint4",
        "fr3_joint5",
        "fr3_joint6",
        "fr3_joint7",
    ];

    fn joints(stamp: i64, names: Vec<String>, position: Vec<f64>) -> Payload {
        Payload::Joints(JointState {
            header: Header::new(stamp, ""),
            name: names,
            position,
            velocity: Vec::new(),
            effort: Vec::new(),
        })
    }

    /// Runs `sim-robot`: publishes scripted demonstrations on the preset's topics.
    pub fn sim_robot(a: SimRobotArgs) -> Result<()> {
        if !(a.rate_scale.is_finite() && a.rate_scale > 0.0) {
            bail!("--rate-scale must be positive, got {}", a.rate_scale);
        }
        let task = dynamac_sim::task(&a.task)?;
        let demos = dynamac_sim::demonstrations(task.as_ref(), a.episodes, a.seed)
            .context("simulating demonstrations")?;
        let first = demos.first().context("no demonstrations")?;
        let arms: Vec<&str> = first.arms.keys().map(String::as_str).collect();
        let objects: Vec<&str> = first.frames.keys().map(String::as_str).collect();
        let topics = TopicMap::from_preset(&a.preset, &arms, &objects)?;
        let object_topics: Vec<String> = topics
            .objects
            .values()
            .map(|o| o.topic().to_string())
            .collect();
        let pub_topics: Vec<(String, MsgType, bool)> = topics
            .channels()
            .into_iter()
            .map(|(t, ty)| {
                let fast = !object_topics.contains(&t);
                (t, ty, fast)
            })
            .collect();
        let stop = stop_flag()?;
        let publisher = TopicPublisher::new(&a.dds.options(), "dynamac_sim_robot", &pub_topics)?;
        let world = topics.world_frame.clone();
        let arm_dt = 1e-3 / a.rate_scale;
        let object_every = 10usize;
        let mut published: BTreeMap<String, u64> = BTreeMap::new();
        let mut publish = |topic: &str, m: Payload| -> Result<()> {
            match publisher.publish(topic, m) {
                Ok(()) => *published.entry(topic.to_string()).or_insert(0) += 1,
                // A full reliable window is the subscriber's problem, not a reason to stop.
                Err(e) => tracing::debug!(error = %e, "publish failed"),
            }
            Ok(())
        };
        let t_start = Instant::now();
        for (k, demo) in demos.iter().enumerate() {
            let (lo, hi) = demo.common_span();
            let total = (hi - lo) + 2.0 * a.hold;
            let steps = (total / arm_dt).ceil() as usize;
            eprintln!(
                "sim-robot: demonstration {}/{} ({:.1} s + {:.1} s hold) on {} topics",
                k + 1,
                demos.len(),
                hi - lo,
                2.0 * a.hold,
                pub_topics.len()
            );
            let t0 = Instant::now();
            let wall0 = wall_now_ns();
            for i in 0..steps {
                if stop.load(Ordering::SeqCst) {
                    break;
                }
                let due = t0 + Duration::from_secs_f64(i as f64 * arm_dt);
                if let Some(d) = due.checked_duration_since(Instant::now()) {
                    std::thread::sleep(d);
                }
                // Demonstration time (simulated seconds), clamped during the holds.
                let td = (lo + i as f64 * arm_dt - a.hold).clamp(lo, hi);
                let stamp = wall0 + (i as f64 * arm_dt * 1e9) as i64;
                for (arm, track) in &demo.arms {
                    let Some(t) = topics.arms.get(arm) else {
                        continue;
                    };
                    let pose = PoseStamped {
                        header: Header::new(stamp, &world),
                        pose: RosPose::from_pose(&track.ee.sample(td)),
                    };
                    publish(&t.ee_pose, Payload::Pose(pose))?;
                    let w = track.gripper.sample(td);
                    let n = t.gripper_joints.len().max(1) as f64;
                    publish(
                        &t.gripper,
                        joints(
                            stamp,
                            t.gripper_joints.clone(),
                            vec![w / n; t.gripper_joints.len()],
                        ),
                    )?;
                    if let Some(js) = &t.joint_states {
                        publish(
                            js,
                            joints(
                                stamp,
                                ARM_JOINTS.iter().map(|s| s.to_string()).collect(),
                                vec![0.0; ARM_JOINTS.len()],
                            ),
                        )?;
                    }
                }
                if i % object_every == 0 {
                    for (name, track) in &demo.frames {
                        let Some(src) = topics.objects.get(name) else {
                            continue;
                        };
                        let p = RosPose::from_pose(&track.sample(td));
                        let m = match src {
                            ObjectSource::Pose { .. } => Payload::Pose(PoseStamped {
                                header: Header::new(stamp, &world),
                                pose: p,
                            }),
                            ObjectSource::Tf {
                                child_frame,
                                parent_frame,
                                ..
                            } => Payload::Tf(TfMessage {
                                transforms: vec![TransformStamped {
                                    header: Header::new(
                                        stamp,
                                        parent_frame.as_deref().unwrap_or(&world),
                                    ),
                                    child_frame_id: child_frame.clone(),
                                    transform: p,
                                }],
                            }),
                        };
                        publish(src.topic(), m)?;
                    }
                }
            }
            if stop.load(Ordering::SeqCst) {
                break;
            }
        }
        let total: u64 = published.values().sum();
        eprintln!(
            "sim-robot: published {total} messages in {:.1} s",
            t_start.elapsed().as_secs_f64()
        );
        Ok(())
    }
}
