//! The real studio driven through egui_kittest: the same `Studio` the window runs, its widgets
//! found by their labels, clicks, keys and drags sent as input events, and every result read
//! back from the files it writes.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use dynamac_sim::DemoOptions;
use dynamac_studio::{Studio, Tab};
use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;

mod common;
use common::{settle, snapshot, step_for, step_until, studio};

fn sim_dataset(dir: &Path, task: &str, n: usize) -> PathBuf {
    let path = dir.join(task);
    let t = dynamac_sim::task(task).expect("task");
    dynamac_workflows::sim_data::simulate_dataset(&path, t.as_ref(), n, 0, &DemoOptions::default())
        .expect("dataset");
    path
}

fn selected_frames(h: &Harness<'_, Studio>) -> usize {
    h.state()
        .review
        .review
        .as_ref()
        .expect("a review")
        .arms
        .iter()
        .flat_map(|a| &a.skills)
        .map(|s| s.selected().len())
        .sum()
}

#[test]
fn opens_a_sim_dataset_and_lists_its_episodes() {
    let tmp = tempfile::tempdir().expect("tmp");
    let ds = sim_dataset(tmp.path(), "handover", 3);
    let mut h = studio(Some(ds), Tab::Datasets);
    settle(&mut h, Duration::from_secs(60));
    assert!(h.state().ctx.open.is_some(), "{:?}", h.state().ctx.messages);
    for e in ["0000.mcap", "0001.mcap", "0002.mcap"] {
        h.get_by_label(e);
    }
    // Exclude one through the table: annotations.toml names it and training leaves it out.
    h.get_by_label("Delete 0001.mcap"); // present, not pressed
    let before = h
        .state()
        .ctx
        .open
        .as_ref()
        .map(|o| o.loaded.dataset.demos.len());
    h.get_all_by_label("Exclude")
        .next()
        .expect("an Exclude button")
        .click();
    settle(&mut h, Duration::from_secs(60));
    let after = h
        .state()
        .ctx
        .open
        .as_ref()
        .map(|o| o.loaded.dataset.demos.len());
    assert_eq!(before, Some(3));
    assert_eq!(after, Some(2));
    let ann =
        std::fs::read_to_string(tmp.path().join("handover/annotations.toml")).expect("annotations");
    assert!(
        ann.contains("[[exclude]]") && ann.contains("0000.mcap"),
        "{ann}"
    );
}

#[test]
fn moving_tau_omega_changes_the_selection() {
    let tmp = tempfile::tempdir().expect("tmp");
    let ds = sim_dataset(tmp.path(), "handover", 4);
    let mut h = studio(Some(ds), Tab::Review);
    settle(&mut h, Duration::from_secs(60));
    let default = selected_frames(&h);
    h.get_all_by_label("τ_ω (selection)")
        .next()
        .expect("the τ_ω slider")
        .set_value_accesskit(0.0);
    settle(&mut h, Duration::from_secs(60));
    assert!((h.state().ctx.settings.tau_omega - 0.0).abs() < 1e-9);
    let all = selected_frames(&h);
    assert!(
        all > default,
        "τ_ω 0 selects every unlinked frame: {all} vs {default} at the default"
    );
}

#[test]
fn dragging_a_boundary_writes_annotations_toml() {
    let tmp = tempfile::tempdir().expect("tmp");
    let ds = sim_dataset(tmp.path(), "handover", 3);
    let mut h = studio(Some(ds.clone()), Tab::Review);
    settle(&mut h, Duration::from_secs(60));
    let label = "boundary 0 of 0001.mcap (left)";
    let rect = h.get_by_label(label).rect();
    let from = rect.center();
    h.hover_at(from);
    h.step();
    h.drag_at(from);
    h.step();
    for dx in [10.0, 20.0, 30.0, 40.0] {
        h.hover_at(from + egui::vec2(dx, 0.0));
        h.step();
    }
    h.drop_at(from + egui::vec2(40.0, 0.0));
    settle(&mut h, Duration::from_secs(60));
    let ann = std::fs::read_to_string(ds.join("annotations.toml")).expect("annotations");
    assert!(ann.contains("[[boundary]]"), "{ann}");
    assert!(
        ann.contains("episode = \"0001.mcap\"") && ann.contains("arm = \"left\""),
        "{ann}"
    );
    assert!(ann.contains("move = ["), "{ann}");
    // The review now reports the boundary as placed by a person.
    let r = h.state().review.review.as_ref().expect("review");
    let left = r.arm("left").expect("left");
    assert_eq!(
        left.demos[1].boundaries[0].cause,
        dynamac_trainer::segment::BoundaryCause::Human
    );
}

#[test]
fn train_then_export_writes_a_model_that_loads() {
    let tmp = tempfile::tempdir().expect("tmp");
    let ds = sim_dataset(tmp.path(), "handover", 3);
    let mut h = studio(Some(ds.clone()), Tab::Train);
    settle(&mut h, Duration::from_secs(60));
    h.get_by_label_contains("This dataset has no model yet");
    h.get_by_label("▶ Train").click();
    settle(&mut h, Duration::from_secs(120));
    h.get_by_label_contains("Report: task handover");
    h.get_by_label_contains("First model of this dataset");
    h.get_by_label("Export & evaluate").click();
    h.run_steps(2);
    h.get_by_label("Save model").click();
    h.run_steps(2);
    let model = ds.join("models/handover.dynamac.json");
    let m = dynamac_trainer::Model::load(&model).expect("the exported model loads");
    assert_eq!(m.task, "handover");
    assert!(ds.join("models/handover.report.json").exists());
    // Training again with the same settings reports no change.
    h.get_by_label("Train").click();
    h.run_steps(2);
    h.get_by_label("▶ Train").click();
    settle(&mut h, Duration::from_secs(120));
    h.get_by_label_contains("Same decisions as the previous model");
    // A new session on the dataset shows the saved model and its report before training.
    let mut h = studio(Some(ds.clone()), Tab::Train);
    settle(&mut h, Duration::from_secs(60));
    h.get_by_label_contains("Saved model:");
    h.get_by_label_contains("Its report (");
}

#[cfg(feature = "lerobot")]
#[test]
fn export_to_lerobot_writes_the_dataset_lerobot_reads() {
    let tmp = tempfile::tempdir().expect("tmp");
    let ds = sim_dataset(tmp.path(), "handover", 2);
    let mut h = studio(Some(ds.clone()), Tab::Evaluate);
    settle(&mut h, Duration::from_secs(60));
    // The headless command beside the button names the default folder.
    let out = dynamac_studio::screens::lerobot::default_out(&ds);
    h.get_by_label_contains(&format!("-o {} --fps 30", out.display()));
    h.get_by_label("Export to LeRobot").click();
    settle(&mut h, Duration::from_secs(60));
    assert!(
        h.state().evaluate.lerobot.last.is_some(),
        "{:?}",
        h.state().ctx.messages
    );
    h.get_by_label_contains("2 episodes,");
    let info: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(out.join("meta/info.json")).expect("info.json written"),
    )
    .expect("json");
    assert_eq!(info["codebase_version"], "v3.0");
    assert_eq!(info["total_episodes"], 2);
    assert!(out.join("data/chunk-000/file-000.parquet").is_file());
    // A second export into the same, now full, folder is refused and says why.
    h.get_by_label("Export to LeRobot").click();
    settle(&mut h, Duration::from_secs(60));
    let last = h.state().ctx.messages.last().expect("a message");
    assert!(last.error && last.text.contains("is not empty"), "{last:?}");
}

#[test]
fn a_key_during_sim_recording_saves_an_episode() {
    let tmp = tempfile::tempdir().expect("tmp");
    let ds = sim_dataset(tmp.path(), "handover", 2);
    let mut h = studio(Some(ds.clone()), Tab::Record);
    settle(&mut h, Duration::from_secs(60));
    h.state_mut().ctx.recording.speed = 10.0;
    h.get_by_label("Connect to the sim robot").click();
    h.run_steps(2);
    h.key_press(egui::Key::Space);
    h.run_steps(2);
    // The expert demonstrates at 10× real time; wait for it to finish its script.
    let t0 = Instant::now();
    loop {
        h.step();
        let snap = snapshot(&h);
        if snap.expert_done {
            break;
        }
        assert!(
            t0.elapsed() < Duration::from_secs(30),
            "expert did not finish: {snap:?}"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    h.key_press(egui::Key::ArrowRight);
    step_until(&mut h, Duration::from_secs(30), |s| {
        !s.ctx.recording.verdicts.is_empty()
    });
    let v = h.state().ctx.recording.verdicts[0].clone();
    assert!(v.ok(), "{v}");
    let dir = dynamac_recorder::DatasetDir::open(&ds).expect("dataset");
    assert_eq!(
        dir.episodes().len(),
        3,
        "the recorded episode is in dataset.toml"
    );
    let demos = dir.load_demonstrations().expect("episodes read back");
    assert_eq!(demos.len(), 3);
    h.state_mut().shut_down();
}

#[test]
fn the_scrubber_shows_the_camera_frame_at_the_cursor() {
    use dynamac_recorder::msg::{Header, Image};
    use dynamac_recorder::{CameraKind, CameraTopic, DatasetConfig, DatasetDir, EpisodeMeta};
    let task = dynamac_sim::task("handover").expect("task");
    let demos = dynamac_sim::demonstrations(task.as_ref(), 3, 0).expect("demos");
    let mut topics =
        dynamac_workflows::sim_data::topic_map(&demos[0], "franka-bimanual").expect("topics");
    topics.cameras.insert(
        "wrist".into(),
        CameraTopic {
            topic: "/wrist/image_raw".into(),
            kind: CameraKind::Raw,
        },
    );
    let tmp = tempfile::tempdir().expect("tmp");
    let root = tmp.path().join("cams");
    let mut ds = DatasetDir::create(&root, &DatasetConfig::new("handover", 20.0, topics.clone()))
        .expect("dataset");
    let meta = EpisodeMeta::new("handover", &topics);
    let frame = |shade: u8| Image {
        header: Header::new(0, "wrist"),
        height: 3,
        width: 4,
        encoding: "rgb8".into(),
        is_bigendian: 0,
        step: 12,
        data: vec![shade; 36],
    };
    for d in &demos {
        let (lo, _) = d.common_span();
        let frames = vec![
            ("wrist".to_string(), lo + 0.5, frame(40)),
            ("wrist".to_string(), lo + 2.0, frame(200)),
        ];
        let path = ds.next_episode_path();
        dynamac_recorder::write_demonstration_with_cameras(&path, d, &topics, &meta, &frames)
            .expect("write");
        ds.add_episode(&path).expect("add");
    }
    let mut h = studio(Some(root), Tab::Review);
    settle(&mut h, Duration::from_secs(60));
    h.get_by_label_contains("camera wrist · frame at 0.50 s");
    h.state_mut().review.cursor_t = 1.9;
    h.run_steps(2);
    h.get_by_label_contains("camera wrist · frame at 2.00 s");
}

/// The Record screen's ROS 2 source against the sim robot publishing on loopback.
#[cfg(feature = "ros2")]
#[test]
fn records_from_a_ros2_robot_on_loopback() {
    use dynamac_recorder::live::DdsOptions;
    use dynamac_workflows::sim_robot::{SimRobotSpec, run};
    let tmp = tempfile::tempdir().expect("tmp");
    let ds = tmp.path().join("ros");
    let dds = DdsOptions {
        domain_id: 91,
        loopback_only: true,
    };
    let stop = dynamac_core::Cancel::new();
    let robot = {
        let (dds, stop) = (dds.clone(), stop.clone());
        std::thread::spawn(move || {
            let spec = SimRobotSpec {
                task: "handover".into(),
                preset: "franka-bimanual".into(),
                episodes: 3,
                seed: 0,
                rate_scale: 0.1,
                hold_s: 1.0,
                ground_truth: false,
            };
            run(
                &spec,
                &dds,
                dynamac_core::Control::none().with_cancel(&stop),
                &mut |_| {},
            )
        })
    };
    let mut h = studio(None, Tab::Record);
    {
        let s = h.state_mut();
        s.record.source = dynamac_studio::screens::record::Source::Ros;
        s.record.loopback = true;
        s.record.domain_id = 91;
        s.ctx.recording.new_path = ds.display().to_string();
        s.ctx.recording.task = "handover".into();
    }
    h.run_steps(2);
    h.get_by_label("Connect to ROS 2").click();
    h.run_steps(2);
    let t0 = Instant::now();
    loop {
        h.step();
        let live = h
            .state()
            .record
            .ros
            .as_ref()
            .expect("connected")
            .session
            .health();
        if live
            .topics
            .iter()
            .filter(|t| t.required)
            .all(|t| t.received > 0)
        {
            break;
        }
        assert!(
            t0.elapsed() < Duration::from_secs(30),
            "topics silent: {live:?}"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    h.get_by_label("Topics");
    // The live view has both arms and the cube.
    let live = h
        .state()
        .record
        .ros
        .as_ref()
        .expect("connected")
        .session
        .latest_poses();
    assert_eq!(live.ee.len(), 2, "{live:?}");
    assert!(live.frames.contains_key("cube"), "{live:?}");
    assert!(
        live.gripper.values().all(|w| (0.0..=0.081).contains(w)),
        "{live:?}"
    );
    h.key_press(egui::Key::Space);
    step_for(&mut h, Duration::from_secs(2));
    // What the operator sees mid-episode (written beside the other screenshots).
    h.remove_cursor();
    h.run_steps(1);
    let img = h.render().expect("render");
    let dir = std::env::temp_dir().join("dynamac-screenshots");
    std::fs::create_dir_all(&dir).expect("folder");
    img.save(dir.join("record-ros2.png")).expect("png");
    h.key_press(egui::Key::ArrowRight);
    h.run_steps(3);
    stop.cancel();
    let _ = robot.join();
    assert_eq!(
        h.state().ctx.recording.verdicts.len(),
        1,
        "{:?}",
        h.state().ctx.messages
    );
    let dir = dynamac_recorder::DatasetDir::open(&ds).expect("dataset");
    assert_eq!(dir.episodes().len(), 1);
    assert!(
        dir.episodes()[0].duration_s > 1.0,
        "{:?}",
        dir.episodes()[0]
    );
    h.state_mut().shut_down();
}

#[test]
fn delete_asks_first_moves_to_discarded_and_undo_brings_it_back() {
    let tmp = tempfile::tempdir().expect("tmp");
    let ds = sim_dataset(tmp.path(), "handover", 3);
    let mut h = studio(Some(ds.clone()), Tab::Datasets);
    settle(&mut h, Duration::from_secs(60));
    h.get_by_label("Delete 0001.mcap").click();
    h.run_steps(2);
    // The dialog asks; "Keep" changes nothing.
    h.get_by_label("Keep").click();
    h.run_steps(2);
    assert!(ds.join("episodes/0001.mcap").exists());
    h.get_by_label("Delete 0001.mcap").click();
    h.run_steps(2);
    h.get_by_label("Delete").click();
    settle(&mut h, Duration::from_secs(60));
    assert!(!ds.join("episodes/0001.mcap").exists());
    assert!(ds.join("discarded/0001.mcap").exists());
    assert_eq!(
        h.state()
            .ctx
            .open
            .as_ref()
            .map(|o| o.loaded.dataset.demos.len()),
        Some(2)
    );
    h.get_by_label("Undo delete of 0001.mcap").click();
    settle(&mut h, Duration::from_secs(60));
    assert!(
        ds.join("episodes/0001.mcap").exists(),
        "{:?}",
        h.state().ctx.messages
    );
    assert_eq!(
        h.state()
            .ctx
            .open
            .as_ref()
            .map(|o| o.loaded.dataset.demos.len()),
        Some(3)
    );
}

#[test]
fn teleoperated_episode_moves_within_the_limits_and_saves() {
    let tmp = tempfile::tempdir().expect("tmp");
    let ds = sim_dataset(tmp.path(), "handover", 2);
    let mut h = studio(Some(ds.clone()), Tab::Teleoperate);
    settle(&mut h, Duration::from_secs(60));
    h.get_by_label("Connect to the sim robot").click();
    h.run_steps(3);
    let start = snapshot(&h).ee["left"];
    h.key_press(egui::Key::Space);
    // W without the deadman: nothing moves.
    h.key_down(egui::Key::W);
    step_for(&mut h, Duration::from_millis(400));
    let still = snapshot(&h).ee["left"];
    let d0 = (still.translation.vector - start.translation.vector).norm();
    assert!(d0 < 1e-3, "moved {d0} m without the deadman");
    // Shift held: the arm moves along +x at no more than the top speed × scale (0.125 m/s).
    h.event(egui::Event::ModifiersChanged(egui::Modifiers::SHIFT));
    let t0 = Instant::now();
    step_for(&mut h, Duration::from_millis(1000));
    let elapsed = t0.elapsed().as_secs_f64();
    let moved = snapshot(&h).ee["left"];
    let dx = moved.translation.vector.x - still.translation.vector.x;
    assert!(dx > 0.02, "moved only {dx} m along x");
    assert!(
        dx <= 0.125 * elapsed + 0.01,
        "{dx} m in {elapsed} s is over the limit"
    );
    h.key_up(egui::Key::W);
    h.event(egui::Event::ModifiersChanged(egui::Modifiers::NONE));
    h.run_steps(2);
    h.key_press(egui::Key::ArrowRight);
    step_until(&mut h, Duration::from_secs(30), |s| {
        !s.ctx.recording.verdicts.is_empty()
    });
    let dir = dynamac_recorder::DatasetDir::open(&ds).expect("dataset");
    assert_eq!(dir.episodes().len(), 3);
    h.state_mut().shut_down();
}

#[cfg(feature = "ros2")]
#[test]
fn teleoperates_ros2_arms_through_the_safety_layer() {
    use dynamac_recorder::live::{DdsOptions, Payload, TopicSubscriber};
    use dynamac_recorder::msg::MsgType;
    use dynamac_workflows::sim_robot::closed_loop::{self, ClosedLoopSpec};
    let dds = DdsOptions {
        domain_id: 92,
        loopback_only: true,
    };
    let stop = dynamac_core::Cancel::new();
    let robot = {
        let (dds, stop) = (dds.clone(), stop.clone());
        std::thread::spawn(move || {
            let mut spec = ClosedLoopSpec::new("handover", dynamac_sim::Condition::Static, 1, 0);
            spec.time_limit_s = Some(600.0);
            closed_loop::run(
                &spec,
                &dds,
                dynamac_core::Control::none().with_cancel(&stop),
                &mut |_| {},
            )
        })
    };
    let topic = "/left/franka_robot_state_broadcaster/current_pose".to_string();
    let observer =
        TopicSubscriber::new(&dds, "observer", &[(topic, MsgType::PoseStamped)]).expect("sub");
    let mut last = None;
    let mut left = || {
        observer.drain(&mut |_, m| {
            if let Payload::Pose(p) = m {
                last = Some(nalgebra::Vector3::new(
                    p.pose.position.x,
                    p.pose.position.y,
                    p.pose.position.z,
                ));
            }
        });
        last
    };
    let mut h = studio(None, Tab::Teleoperate);
    {
        let s = h.state_mut();
        s.teleop.ros_domain = 92;
        s.teleop.ros_loopback = true;
        s.teleop.arm = "left".into();
    }
    h.run_steps(2);
    h.get_by_label("Connect to ROS 2 arms").click();
    let state = |h: &Harness<'_, Studio>| {
        h.state()
            .teleop
            .ros
            .as_ref()
            .and_then(|r| r.status())
            .map(|s| s.state)
            .unwrap_or_default()
    };
    let t0 = Instant::now();
    while !(state(&h).starts_with("idle") && left().is_some()) {
        h.step();
        assert!(
            t0.elapsed() < Duration::from_secs(30),
            "state {:?}",
            state(&h)
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    let start = left().expect("left pose");
    // Shift+W before Start: nothing moves until started.
    h.key_down(egui::Key::W);
    h.event(egui::Event::ModifiersChanged(egui::Modifiers::SHIFT));
    step_for(&mut h, Duration::from_millis(600));
    let still = left().expect("left pose");
    assert!((still - start).norm() < 1e-3, "moved before Start");
    h.key_up(egui::Key::W);
    h.event(egui::Event::ModifiersChanged(egui::Modifiers::NONE));
    h.run_steps(2);
    h.get_by_label("Start").click();
    let t0 = Instant::now();
    while state(&h) != "running" {
        h.step();
        assert!(
            t0.elapsed() < Duration::from_secs(5),
            "state {:?}",
            state(&h)
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    h.key_down(egui::Key::W);
    h.event(egui::Event::ModifiersChanged(egui::Modifiers::SHIFT));
    step_for(&mut h, Duration::from_millis(1200));
    h.key_up(egui::Key::W);
    h.event(egui::Event::ModifiersChanged(egui::Modifiers::NONE));
    step_for(&mut h, Duration::from_millis(300));
    let moved = left().expect("left pose");
    let dx = moved.x - still.x;
    assert!(dx > 0.02, "the ROS 2 arm moved only {dx:.3} m along x");
    assert!(
        dx < 0.125 * 1.5 + 0.03,
        "{dx:.3} m in 1.2 s: over the limit"
    );
    h.state_mut().shut_down();
    stop.cancel();
    let _ = robot.join();
}

/// What the Review screen drew as labels (M plot lanes, ω chart) for each arm and skill of
/// the open review at `width`: every pair is checked for overlap and each for lying inside
/// its area and the window. Returns how many labels said "linked".
fn check_review_labels(h: &mut Harness<'_, Studio>, width: f32) -> usize {
    h.set_size(egui::vec2(width, 900.0));
    h.run_steps(3);
    let arms = h.state().review.review.as_ref().map_or(0, |r| r.arms.len());
    let mut linked = 0;
    for arm in 0..arms {
        let skills = h
            .state()
            .review
            .review
            .as_ref()
            .map_or(0, |r| r.arms[arm].skills.len());
        for skill in 0..skills {
            h.state_mut().review.arm = arm;
            h.state_mut().review.skill = skill;
            // One frame for the plot's axis, one more for the lanes it asked for.
            h.run_steps(3);
            let labels = &h.state().review.labels;
            let window = egui::Rect::from_min_size(egui::Pos2::ZERO, egui::vec2(width, 900.0));
            // Nothing is written over the curves: the legend sits beside the plot (egui_plot's
            // own covered the last skill's curves), the link names above it.
            let plot = h.state().review.m_frame.expect("the M plot was drawn");
            for l in labels.iter() {
                assert!(
                    !l.rect.shrink(0.5).intersects(plot),
                    "{width} px, arm {arm} skill {skill}: {:?} at {:?} lies on the M plot {plot:?}",
                    l.text,
                    l.rect
                );
            }
            assert!(
                !labels.is_empty(),
                "arm {arm} skill {skill}: no labels drawn"
            );
            for (i, a) in labels.iter().enumerate() {
                assert!(
                    a.area.expand(0.5).contains_rect(a.rect) && window.contains_rect(a.rect),
                    "{width} px, arm {arm} skill {skill}: {:?} clipped ({:?} outside {:?})",
                    a.text,
                    a.rect,
                    a.area
                );
                for b in &labels[i + 1..] {
                    assert!(
                        !a.rect.shrink(0.5).intersects(b.rect.shrink(0.5)),
                        "{width} px, arm {arm} skill {skill}: {:?} at {:?} overlaps {:?} at {:?}",
                        a.text,
                        a.rect,
                        b.text,
                        b.rect
                    );
                }
            }
            linked += labels.iter().filter(|l| l.text.ends_with("linked")).count();
        }
    }
    linked
}

#[test]
fn lift_tray_review_has_distinct_colours_and_labels_that_never_overlap() {
    let tmp = tempfile::tempdir().expect("tmp");
    let ds = sim_dataset(tmp.path(), "lift_tray", 5);
    let mut h = studio(Some(ds), Tab::Review);
    settle(&mut h, Duration::from_secs(120));
    let review = h.state().review.review.clone().expect("a review");
    // Every frame its own colour, far from every other's (the hash put left_ee@skill2 and
    // right_ee on one orange).
    let palette = &h.state().review.palette;
    let names = palette.names().to_vec();
    for f in review
        .arms
        .iter()
        .flat_map(|a| &a.skills)
        .flat_map(|s| &s.frames)
    {
        assert!(
            names.contains(&f.name),
            "{} has no colour of its own",
            f.name
        );
    }
    for (i, a) in names.iter().enumerate() {
        for b in &names[i + 1..] {
            let d = dynamac_studio::palette::delta_e(palette.color(a), palette.color(b));
            assert!(
                d >= dynamac_studio::palette::MIN_DELTA_E,
                "{a} and {b} look alike (ΔE {d:.1})"
            );
        }
    }
    // The two lift_tray arms are linked to the tray (and right_ee) at once somewhere: both
    // names are drawn, apart, at every width down to 1280 px.
    for width in [1280.0, 1400.0, 1680.0, 1920.0] {
        let linked = check_review_labels(&mut h, width);
        assert!(linked >= 2, "{width} px: {linked} link names drawn");
    }
}
