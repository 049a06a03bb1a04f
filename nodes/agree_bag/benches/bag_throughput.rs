//! Bag write and read throughput with 1 kHz-style JointState messages (4 joints):
//!   cargo bench -p agree_bag --bench bag_throughput

use agree_bag::{BagReader, BagWriter, Filter, WriterOptions};
use agree_msgs::builtin_interfaces::msg::Time;
use agree_msgs::qos::QosSpec;
use agree_msgs::sensor_msgs::msg::JointState;
use agree_msgs::std_msgs::msg::Header;
use std::time::Instant;

fn main() {
    let n: u64 = std::env::var("AGREE_BENCH_MESSAGES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(300_000);
    let dir = std::env::temp_dir().join(format!("agree_bag_bench_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let names: Vec<String> = agree_msgs::JOINT_NAMES
        .iter()
        .map(|s| s.to_string())
        .collect();
    let t0: i64 = 1_700_000_000_000_000_000;
    let start = Instant::now();
    let mut w = BagWriter::create(&dir, WriterOptions::default()).unwrap();
    let js = w
        .add_typed_topic::<JointState>("/joint_states", vec![QosSpec::reliable_stream(100)])
        .unwrap();
    let mut bytes_total = 0u64;
    for i in 0..n as i64 {
        let t = t0 + i * 1_000_000;
        let x = i as f64 * 1e-3;
        let m = JointState {
            header: Header {
                stamp: Time::from_nanos(t),
                frame_id: "agree_base".into(),
            },
            name: names.clone(),
            position: vec![x.sin(), x.cos(), 0.1 * x.sin(), 1.0 + 0.5 * x.cos()],
            velocity: vec![x.cos(), -x.sin(), 0.1 * x.cos(), -0.5 * x.sin()],
            effort: vec![0.01, -0.02, 0.03, -0.04],
        };
        let b = agree_msgs::encode(&m).unwrap();
        bytes_total += b.len() as u64;
        w.write(js, t as u64, t as u64, &b).unwrap();
    }
    let info = w.finish().unwrap();
    let write_s = start.elapsed().as_secs_f64();
    let size: u64 = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().metadata().unwrap().len())
        .sum();

    let start = Instant::now();
    let r = BagReader::open(&dir).unwrap();
    let all = r.messages(&Filter::default()).unwrap();
    let mut decoded = 0usize;
    for m in &all {
        let j: JointState = agree_msgs::decode(&m.data).unwrap();
        decoded += j.position.len();
    }
    let read_s = start.elapsed().as_secs_f64();
    let start = Instant::now();
    let window = Filter {
        topics: vec![],
        start_ns: Some(t0 as u64 + 100_000_000_000),
        end_ns: Some(t0 as u64 + 110_000_000_000),
    };
    let some = r.messages(&window).unwrap();
    let filter_s = start.elapsed().as_secs_f64();
    assert_eq!(all.len() as u64, info.message_count);
    assert_eq!(decoded, all.len() * 4);
    println!(
        "bag_throughput: {n} JointState messages ({} B of CDR each), zstd chunks",
        bytes_total / n
    );
    println!(
        "  write:  {:.0} msg/s ({write_s:.2} s), file {:.1} MB ({:.1}x smaller than the CDR)",
        n as f64 / write_s,
        size as f64 / 1e6,
        bytes_total as f64 / size as f64
    );
    println!(
        "  read + decode all: {:.0} msg/s ({read_s:.2} s)",
        n as f64 / read_s
    );
    println!(
        "  read a 10 s window through the index: {} messages in {:.1} ms",
        some.len(),
        filter_s * 1e3
    );
    std::fs::remove_dir_all(&dir).ok();
}
