//! Crash recovery: truncate a written episode at many offsets (mid-chunk and between
//! records), read and recover it, and check every message of every complete chunk is back.

mod common;

use dynamac_recorder::writer::partial_path;
use dynamac_recorder::{DatasetConfig, DatasetDir, read_episode, recover, write_demonstration};

/// Per chunk: (end offset in the file, messages in it), from the intact file's summary.
fn chunk_layout(bytes: &[u8]) -> Vec<(u64, usize)> {
    let summary = mcap::Summary::read(bytes)
        .expect("summary")
        .expect("present");
    summary
        .chunk_indexes
        .iter()
        .map(|ci| {
            let n = summary.stream_chunk(bytes, ci).expect("chunk").count();
            (ci.chunk_start_offset + ci.chunk_length, n)
        })
        .collect()
}

#[test]
fn truncated_partials_are_read_and_recovered() {
    let dir = tempfile::tempdir().expect("tmp");
    let topics = common::topic_map();
    let demo = common::demo(3.0, 1000.0);
    let full = dir.path().join("full.mcap");
    write_demonstration(&full, &demo, &topics, &common::meta(&topics)).expect("write");
    let bytes = std::fs::read(&full).expect("read");
    let layout = chunk_layout(&bytes);
    assert!(layout.len() > 10, "{} chunks", layout.len());
    let all_msgs: Vec<Vec<u8>> = mcap::MessageStream::new(&bytes)
        .expect("stream")
        .map(|m| m.expect("msg").data.into_owned())
        .collect();

    // Cut in the middle of chunks 3, 7 and the last one, exactly at a chunk boundary, and
    // 5 bytes into a record header.
    let mid = |i: usize| (layout[i - 1].0 + layout[i].0) / 2;
    let cuts = [
        mid(3),
        mid(7),
        mid(layout.len() - 1),
        layout[5].0,
        layout[5].0 + 5,
    ];
    for (k, cut) in cuts.iter().enumerate() {
        let expected: usize = layout
            .iter()
            .filter(|(end, _)| end <= cut)
            .map(|(_, n)| n)
            .sum();
        let path = dir.path().join(format!("{k:04}.mcap"));
        let partial = partial_path(&path);
        std::fs::write(&partial, &bytes[..*cut as usize]).expect("truncate");

        // The reader recovers on its own, with a warning.
        let ep = read_episode(&partial).expect("lenient read");
        assert!(!ep.report.complete);
        assert_eq!(ep.report.messages_total, expected, "cut at {cut}");
        assert!(
            ep.report
                .warnings
                .iter()
                .any(|w| w.contains(&format!("kept {expected} messages"))),
            "{:?}",
            ep.report.warnings
        );
        assert!(ep.report.damage.is_some());

        // recover() rewrites a valid file holding exactly those messages, in order.
        let report = recover(&partial).expect("recover");
        assert_eq!(report.output, path);
        assert_eq!(report.messages_kept, expected);
        let rec = std::fs::read(&path).expect("recovered");
        let msgs: Vec<Vec<u8>> = mcap::MessageStream::new(&rec)
            .expect("valid mcap")
            .map(|m| m.expect("msg").data.into_owned())
            .collect();
        assert_eq!(msgs.len(), expected);
        assert_eq!(
            &msgs[..],
            &all_msgs[..expected],
            "cut at {cut}: messages differ"
        );
        let ep = read_episode(&path).expect("recovered reads cleanly");
        assert!(ep.report.complete && ep.report.warnings.is_empty());
        let summary = mcap::Summary::read(&rec)
            .expect("summary")
            .expect("present");
        let names: Vec<_> = summary
            .metadata_indexes
            .iter()
            .map(|m| m.name.as_str())
            .collect();
        assert!(
            names.contains(&"rosbag2") && names.contains(&"dynamac_episode"),
            "{names:?}"
        );
        let status = mcap::read::metadata(
            &rec,
            summary
                .metadata_indexes
                .iter()
                .rfind(|m| m.name == "dynamac_episode")
                .expect("md"),
        )
        .expect("metadata");
        assert_eq!(status.metadata["status"], "recovered");
        assert!(recover(&partial).is_err(), "never overwrites");
    }
}

#[test]
fn a_file_cut_before_any_chunk_is_unrecoverable_or_empty() {
    let dir = tempfile::tempdir().expect("tmp");
    let topics = common::topic_map();
    let full = dir.path().join("full.mcap");
    write_demonstration(
        &full,
        &common::demo(0.5, 100.0),
        &topics,
        &common::meta(&topics),
    )
    .expect("write");
    let bytes = std::fs::read(&full).expect("read");
    let p = dir.path().join("0000.mcap.partial");
    std::fs::write(&p, &bytes[..40]).expect("truncate");
    let e = recover(&p).expect_err("nothing to keep");
    assert!(
        e.to_string().contains("0000.mcap.partial")
            && e.to_string().contains("nothing recoverable"),
        "{e}"
    );
}

#[test]
fn dataset_recovers_partials_left_by_a_crash() {
    let dir = tempfile::tempdir().expect("tmp");
    let cfg = DatasetConfig::new("pour", 20.0, common::topic_map());
    let mut ds = DatasetDir::create(dir.path(), &cfg).expect("create");
    let topics = cfg.topics.clone();
    let tmp = dir.path().join("x.mcap");
    write_demonstration(
        &tmp,
        &common::demo(2.0, 500.0),
        &topics,
        &common::meta(&topics),
    )
    .expect("write");
    let bytes = std::fs::read(&tmp).expect("read");
    let partial = partial_path(&ds.next_episode_path());
    std::fs::write(&partial, &bytes[..bytes.len() * 2 / 3]).expect("crash");
    let reports = ds.recover_partials().expect("recover");
    assert_eq!(reports.len(), 1);
    assert_eq!(ds.episodes().len(), 1);
    assert!(
        ds.episodes()[0].recovered,
        "marked as recovered in dataset.toml"
    );
    assert!(dir.path().join("discarded/0000.mcap.partial").exists());
    assert_eq!(ds.load_demonstrations().expect("load").len(), 1);
}

#[test]
fn corrupted_bytes_never_panic() {
    let dir = tempfile::tempdir().expect("tmp");
    let topics = common::topic_map();
    let full = dir.path().join("full.mcap");
    write_demonstration(
        &full,
        &common::demo(1.0, 200.0),
        &topics,
        &common::meta(&topics),
    )
    .expect("write");
    let bytes = std::fs::read(&full).expect("read");
    let mut state: u64 = 0x9e37_79b9_7f4a_7c15;
    let mut next = || {
        state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (state >> 33) as usize
    };
    let (mut ok, mut err) = (0, 0);
    for i in 0..200 {
        let mut b = bytes.clone();
        for _ in 0..1 + i % 4 {
            let at = next() % b.len();
            b[at] ^= 1 << (next() % 8);
        }
        let p = dir.path().join(format!("c{i}.mcap"));
        std::fs::write(&p, &b).expect("write");
        match read_episode(&p) {
            Ok(_) => ok += 1,
            Err(_) => err += 1,
        }
        let _ = recover(&p);
    }
    eprintln!("corrupted files: {ok} read, {err} refused");
}
