//! The bag library on its own: round trips, filters, splitting, crash recovery, bad input.

use agree_bag::recover::recover;
use agree_bag::{BagReader, BagVersion, BagWriter, Filter, WriterOptions};
use agree_msgs::agree_msgs::msg::ExoStatus;
use agree_msgs::qos::QosSpec;
use agree_msgs::sensor_msgs::msg::JointState;
use agree_msgs::testgen::{Gen, Random};
use proptest::prelude::*;
use std::path::PathBuf;

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("agree_bag_{}_{}", std::process::id(), name));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// `n` JointStates at 1 kHz and a status every 100 ms, starting at t0.
fn write_bag(
    dir: &std::path::Path,
    n: u64,
    opts: WriterOptions,
) -> (BagWriter, Vec<(String, u64, Vec<u8>)>) {
    let mut w = BagWriter::create(dir, opts).unwrap();
    let js = w
        .add_typed_topic::<JointState>("/joint_states", vec![QosSpec::reliable_stream(100)])
        .unwrap();
    let st = w
        .add_typed_topic::<ExoStatus>("/agree/status", vec![QosSpec::LATCHED])
        .unwrap();
    let mut g = Gen::new(1);
    let mut written = Vec::new();
    let t0 = 1_700_000_000_000_000_000u64;
    for i in 0..n {
        let t = t0 + i * 1_000_000;
        let m = JointState::random(&mut g);
        let b = agree_msgs::encode(&m).unwrap();
        w.write(js, t, t - 100, &b).unwrap();
        written.push(("/joint_states".to_string(), t, b));
        if i % 100 == 0 {
            let b = agree_msgs::encode(&ExoStatus::random(&mut g)).unwrap();
            w.write(st, t, t, &b).unwrap();
            written.push(("/agree/status".to_string(), t, b));
        }
    }
    (w, written)
}

#[test]
fn round_trip_with_info_and_filters() {
    let dir = tmp("rt");
    let (w, written) = write_bag(&dir, 3000, WriterOptions::default());
    let info = w.finish().unwrap();
    assert_eq!(info.message_count, 3030);
    assert!(
        dir.join("metadata.yaml").exists()
            && dir
                .join(format!(
                    "{}_0.mcap",
                    dir.file_name().unwrap().to_string_lossy()
                ))
                .exists()
    );
    let r = BagReader::open(&dir).unwrap();
    let ri = r.info();
    assert_eq!(ri.message_count, 3030);
    assert_eq!(ri.duration_ns, 2_999_000_000);
    let js = ri
        .topics
        .iter()
        .find(|t| t.name == "/joint_states")
        .unwrap();
    assert_eq!(
        (js.message_count, js.ros_type.as_str()),
        (3000, "sensor_msgs/msg/JointState")
    );
    assert_eq!(js.offered_qos, vec![QosSpec::reliable_stream(100)]);
    let all = r.messages(&Filter::default()).unwrap();
    assert_eq!(all.len(), written.len());
    for (m, (topic, t, b)) in all.iter().zip(&written) {
        assert_eq!((&*m.topic, m.log_time, &m.data), (topic.as_str(), *t, b));
    }
    // Topic and time filters.
    let t0 = written[0].1;
    let f = Filter {
        topics: vec!["/agree/status".into()],
        start_ns: Some(t0 + 1_000_000_000),
        end_ns: Some(t0 + 2_000_000_000),
    };
    let some = r.messages(&f).unwrap();
    assert_eq!(some.len(), 11);
    assert!(some.iter().all(|m| &*m.topic == "/agree/status"));
    // metadata.yaml agrees with the files.
    let y = r.metadata_yaml().unwrap();
    assert_eq!((y.version, y.message_count), (9, 3030));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn splits_by_duration_and_size() {
    let dir = tmp("split");
    let opts = WriterOptions {
        max_file_duration_ns: Some(1_000_000_000),
        ..WriterOptions::default()
    };
    let (w, written) = write_bag(&dir, 3500, opts);
    let info = w.finish().unwrap();
    assert_eq!(info.files.len(), 4, "{:?}", info.files);
    let r = BagReader::open(&dir).unwrap();
    assert_eq!(r.messages(&Filter::default()).unwrap().len(), written.len());
    std::fs::remove_dir_all(&dir).ok();
    let dir = tmp("split_size");
    let opts = WriterOptions {
        max_file_size: Some(100_000),
        flush_interval_ns: 100_000_000,
        ..WriterOptions::default()
    };
    let (w, written) = write_bag(&dir, 3000, opts);
    assert!(w.finish().unwrap().files.len() > 1);
    assert_eq!(
        BagReader::open(&dir)
            .unwrap()
            .messages(&Filter::default())
            .unwrap()
            .len(),
        written.len()
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn humble_layout_reads_back() {
    let dir = tmp("v8");
    let (w, _) = write_bag(
        &dir,
        10,
        WriterOptions {
            version: BagVersion::V8,
            ..WriterOptions::default()
        },
    );
    w.finish().unwrap();
    let r = BagReader::open(&dir).unwrap();
    assert_eq!(r.metadata_yaml().unwrap().version, 8);
    assert_eq!(
        r.info().topics[1].offered_qos,
        vec![QosSpec::reliable_stream(100)]
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_killed_writer_is_recovered_up_to_the_last_flush() {
    let dir = tmp("crash");
    // 5.5 s of data, chunks closed every second; the writer is never finished (as after SIGKILL).
    let (w, written) = write_bag(&dir, 5500, WriterOptions::default());
    std::mem::forget(w);
    let e = BagReader::open(&dir).err().unwrap().to_string();
    assert!(e.contains("metadata.yaml") || e.contains("recover"), "{e}");
    let rec = recover(&dir, BagVersion::V9).unwrap();
    assert_eq!(rec.rebuilt.len(), 1);
    let r = BagReader::open(&dir).unwrap();
    let got = r.messages(&Filter::default()).unwrap();
    let lost = written.len() - got.len();
    // At most the last flush interval (1 s = 1010 messages) is lost, and what is kept is intact.
    assert!(
        lost <= 1010 && got.len() >= 4000,
        "kept {} of {}",
        got.len(),
        written.len()
    );
    for (m, (_, t, b)) in got.iter().zip(&written) {
        assert_eq!((m.log_time, &m.data), (*t, b));
    }
    assert!(std::fs::read_dir(&dir).unwrap().any(|e| e
        .unwrap()
        .path()
        .to_string_lossy()
        .ends_with(".mcap.orig")));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn bad_input_gives_clear_errors() {
    let e = BagReader::open(std::path::Path::new("/nonexistent/bag"))
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("/nonexistent/bag"), "{e}");
    let e = BagReader::from_bytes("x.mcap", b"not an mcap file at all".to_vec())
        .err()
        .unwrap()
        .to_string();
    assert!(e.starts_with("x.mcap:"), "{e}");
    // A valid MCAP with another profile is not a rosbag2 bag.
    let mut buf = std::io::Cursor::new(Vec::new());
    let mut w = mcap::WriteOptions::new()
        .profile("other")
        .create(&mut buf)
        .unwrap();
    w.finish().unwrap();
    drop(w);
    let e = BagReader::from_bytes("y.mcap", buf.into_inner())
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("not `ros2`"), "{e}");
    let dir = tmp("exists");
    std::fs::create_dir_all(&dir).unwrap();
    assert!(BagWriter::create(&dir, WriterOptions::default())
        .err()
        .unwrap()
        .to_string()
        .contains("already exists"));
    std::fs::remove_dir_all(&dir).ok();
}

fn small_bag_bytes() -> Vec<u8> {
    let dir = tmp("fuzz_seed");
    let (w, _) = write_bag(
        &dir,
        200,
        WriterOptions {
            chunk_size: 4096,
            ..WriterOptions::default()
        },
    );
    w.finish().unwrap();
    let file = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .find(|p| p.extension().is_some_and(|x| x == "mcap"))
        .unwrap();
    let b = std::fs::read(file).unwrap();
    std::fs::remove_dir_all(&dir).ok();
    b
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]
    /// Random corruption (flipped bytes, truncation) gives an error or a readable bag, never a panic.
    #[test]
    fn corrupted_bags_never_panic(flips in proptest::collection::vec((any::<usize>(), any::<u8>()), 1..8), cut in any::<Option<usize>>()) {
        thread_local!(static SEED: Vec<u8> = small_bag_bytes());
        let mut bytes = SEED.with(|s| s.clone());
        for (pos, val) in flips {
            let i = pos % bytes.len();
            bytes[i] ^= val | 1;
        }
        if let Some(c) = cut {
            bytes.truncate(c % bytes.len());
        }
        if let Ok(r) = BagReader::from_bytes("fuzz.mcap", bytes) {
            let _ = r.info();
            let _ = r.messages(&Filter::default());
        }
    }
}
