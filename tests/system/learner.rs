//! agree_hmm_learner as a user runs it: the `learn` command on the repository's real (HuG-MP) and
//! simulated data, its errors on bad input, and the node between a bag player and a recorder.

use agree_bag::{BagReader, Filter};
use agree_msgs::agree_msgs::msg::LearnedTrajectory;
use agree_system_tests::{bin, domain, node_command, project_root, run, Proc};
use serde_json::Value;
use std::process::Command;
use std::time::Duration;

fn learn(args: &[&str]) -> agree_system_tests::ProcOutput {
    let mut c = Command::new(bin("agree_hmm_learner"));
    c.arg("learn").args(args).current_dir(project_root());
    run(c, Duration::from_secs(120))
}

fn json(path: &std::path::Path) -> Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap()
}

#[test]
fn learns_real_demonstrations_with_every_method() {
    let out = agree_system_tests::scratch("all");
    let o = learn(&[
        "--input",
        "bags/hugmp_S01_motion27.csv",
        "--method",
        "all",
        "--demos",
        "5",
        "--seed",
        "7",
        "--out",
        out.to_str().unwrap(),
    ]);
    o.expect_success();
    assert!(
        o.stdout.contains("5 demonstrations of 4 joints at 100 Hz"),
        "{}",
        o.stdout
    );
    assert!(out.join("comparison.svg").exists());
    let summary = json(&out.join("report.json"));
    for m in ["hmm", "tep", "poly", "promp", "dmp", "gmr"] {
        let dir = out.join(m);
        for f in ["trajectory.csv", "report.json", "plot.svg"] {
            assert!(dir.join(f).exists(), "{m}/{f}");
        }
        let r = json(&dir.join("report.json"));
        assert_eq!(r["method"], m);
        assert_eq!(r["seed"], 7);
        let njs = r["metrics"]["njs"].as_array().unwrap();
        assert_eq!(njs.len(), 4);
        assert!(njs.iter().all(|v| v.as_f64().unwrap() > 0.0));
        assert_eq!(summary["methods"][m]["metrics"], r["metrics"]);
        // Against the repetitions used and all usable ones: every joint's posture, a duration.
        for group in ["used", "all"] {
            let g = &r["metrics"][group];
            assert_eq!(
                g["end_posture_error_deg"].as_array().unwrap().len(),
                4,
                "{m}"
            );
            assert!(g["timing_free_fidelity_deg"].as_f64().unwrap() > 0.0, "{m}");
            let ratio = g["duration_ratio"].as_f64().unwrap();
            assert!((0.5..2.0).contains(&ratio), "{m}: {ratio}");
        }
        // The CSV: t_s then one column per joint in rad, ending at rest.
        let csv = std::fs::read_to_string(dir.join("trajectory.csv")).unwrap();
        let mut lines = csv.lines();
        assert_eq!(
            lines.next().unwrap(),
            "t_s,shoulder_abduction_rad,shoulder_flexion_rad,shoulder_rotation_rad,elbow_flexion_rad"
        );
        let rows: Vec<Vec<f64>> = lines
            .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
            .collect();
        let duration = r["metrics"]["duration_s"].as_f64().unwrap();
        assert!((rows.last().unwrap()[0] - duration).abs() < 1e-6);
        // At rest: the last step is tiny against the largest step of the movement.
        let n = rows.len();
        for j in 1..5 {
            let peak = rows
                .windows(2)
                .map(|w| (w[1][j] - w[0][j]).abs())
                .fold(0.0, f64::max);
            let last = (rows[n - 1][j] - rows[n - 2][j]).abs();
            assert!(
                last < 0.02 * peak,
                "{m}: joint {j} still moving at the end: {last} vs {peak}"
            );
        }
    }
    // The HMM's model and decisions, all in the report.
    let h = &json(&out.join("hmm/report.json"))["hmm"];
    assert_eq!(h["composition"], "aligned");
    let from = h["composed_from"].as_array().unwrap().len();
    let left_out = h["outvoted"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|o| o["kept"] == false)
        .count();
    assert_eq!(from + left_out, 5, "{h}");
    // Composed from the median of what it used: starts and ends there.
    let hmm = json(&out.join("hmm/report.json"));
    for e in hmm["metrics"]["used"]["end_posture_error_deg"]
        .as_array()
        .unwrap()
    {
        assert!(e.as_f64().unwrap().abs() < 1e-6, "{e}");
    }
    let joints = h["joints"].as_array().unwrap();
    assert_eq!(joints.len(), 4);
    for j in joints {
        let states = j["states"].as_u64().unwrap() as usize;
        assert!((2..=32).contains(&states));
        assert_eq!(j["codebook"].as_array().unwrap().len(), 16);
        let symbols = j["symbols"].as_array().unwrap();
        assert_eq!(symbols.len(), 5);
        assert!(symbols.iter().all(|s| s.as_array().unwrap().len() == 32));
        assert_eq!(j["log_likelihood"].as_array().unwrap().len(), 5);
        let pref = j["preferred_demo"].as_u64().unwrap() as usize;
        let ll: Vec<f64> = j["log_likelihood"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect();
        assert!(
            ll.iter().all(|v| *v <= ll[pref - 1]),
            "preferred = most likely"
        );
        // Bakis: nothing backwards, nothing beyond delta = 2.
        for (r, row) in j["a"].as_array().unwrap().iter().enumerate() {
            for (c, v) in row.as_array().unwrap().iter().enumerate() {
                if c < r || c > r + 2 {
                    assert_eq!(v.as_f64().unwrap(), 0.0, "a[{r}][{c}]");
                }
            }
        }
        let history: Vec<f64> = j["training_log_likelihood"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect();
        assert!(
            history.windows(2).all(|w| w[1] >= w[0] - 1e-9),
            "{history:?}"
        );
    }
    // Same seed, same result.
    let again = agree_system_tests::scratch("again");
    learn(&[
        "--input",
        "bags/hugmp_S01_motion27.csv",
        "--demos",
        "5",
        "--seed",
        "7",
        "--out",
        again.to_str().unwrap(),
    ])
    .expect_success();
    assert_eq!(
        std::fs::read_to_string(again.join("trajectory.csv")).unwrap(),
        std::fs::read_to_string(out.join("hmm/trajectory.csv")).unwrap()
    );
}

#[test]
fn learns_from_a_demonstration_bag_and_from_raw_joint_states() {
    let set = agree_system_tests::scratch("set");
    let o = learn(&[
        "--input",
        "bags/sim_reach_table",
        "--out",
        set.to_str().unwrap(),
    ]);
    o.expect_success();
    assert!(o.stdout.contains("(/agree/demonstrations)"), "{}", o.stdout);
    let raw = agree_system_tests::scratch("raw");
    let o = learn(&[
        "--input",
        "bags/sim_reach_table",
        "--topic",
        "/joint_states",
        "--method",
        "tep",
        "--out",
        raw.to_str().unwrap(),
    ]);
    o.expect_success();
    assert!(
        o.stdout.contains("(/joint_states, segmented)"),
        "{}",
        o.stdout
    );
    let r = json(&raw.join("report.json"));
    assert!(r["demonstrations"].as_u64().unwrap() >= 2);
}

/// The real set with repetition 3 held at its first sample (a sensor dropout) and repetition 6
/// cut to its first fifth: both are left out with their reasons and the other eight learn, with
/// the HMM result is smoother than TeP's.
#[test]
fn a_set_with_a_dead_and_a_truncated_repetition_still_learns() {
    let dir = agree_system_tests::scratch("dead");
    std::fs::create_dir_all(&dir).unwrap();
    let text = std::fs::read_to_string(project_root().join("bags/hugmp_S01_motion27.csv")).unwrap();
    let mut lines = text.lines();
    let mut out = String::from(lines.next().unwrap());
    out.push('\n');
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    let first_of_3 = rows.iter().find(|r| r[0] == "3").unwrap().clone();
    let len_6 = rows.iter().filter(|r| r[0] == "6").count();
    let mut seen_6 = 0;
    for r in &rows {
        let row = match r[0] {
            "3" => [&r[..2], &first_of_3[2..]].concat(),
            "6" => {
                seen_6 += 1;
                if seen_6 > len_6 / 5 {
                    continue;
                }
                r.clone()
            }
            _ => r.clone(),
        };
        out += &row.join(",");
        out.push('\n');
    }
    let csv = dir.join("dropout.csv");
    std::fs::write(&csv, out).unwrap();
    let res = dir.join("out");
    let o = learn(&[
        "--input",
        csv.to_str().unwrap(),
        "--method",
        "all",
        "--out",
        res.to_str().unwrap(),
    ]);
    o.expect_success();
    let r = json(&res.join("hmm/report.json"));
    let excluded = r["excluded_demonstrations"].as_array().unwrap();
    let reasons: Vec<(u64, &str)> = excluded
        .iter()
        .map(|e| (e["demo"].as_u64().unwrap(), e["reason"].as_str().unwrap()))
        .collect();
    assert_eq!(reasons.len(), 2, "{reasons:?}");
    assert_eq!(reasons[0].0, 3);
    assert!(reasons[0].1.starts_with("does not move"), "{reasons:?}");
    assert_eq!(reasons[1].0, 6);
    assert!(reasons[1].1.starts_with("lasts"), "{reasons:?}");
    assert_eq!(r["used_demonstrations"].as_array().unwrap().len(), 8);
    let njs = |m: &str| {
        let v = json(&res.join(m).join("report.json"));
        let xs: Vec<f64> = v["metrics"]["njs"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect();
        xs.iter().sum::<f64>() / xs.len() as f64
    };
    assert!(
        njs("hmm") < njs("tep"),
        "hmm {} tep {}",
        njs("hmm"),
        njs("tep")
    );
    assert!(r["metrics"]["fidelity_rms_deg"].as_f64().unwrap() > 0.0);
}

#[test]
fn bad_input_is_refused_with_a_clear_message() {
    let dir = agree_system_tests::scratch("bad");
    std::fs::create_dir_all(&dir).unwrap();
    let one = dir.join("one.csv");
    std::fs::write(
        &one,
        "rep,t_s,a_rad,b_rad\n".to_string()
            + &(0..50)
                .map(|i| format!("1,{:.2},{},0.1\n", i as f64 * 0.01, i as f64 * 0.01))
                .collect::<String>(),
    )
    .unwrap();
    let nan = dir.join("nan.csv");
    let mut text = std::fs::read_to_string(&one).unwrap();
    text += &(0..50)
        .map(|i| {
            let v = if i == 20 {
                "nan".to_string()
            } else {
                format!("{}", i as f64 * 0.01)
            };
            format!("2,{:.2},{v},0.1\n", i as f64 * 0.01)
        })
        .collect::<String>();
    std::fs::write(&nan, text).unwrap();
    let out = dir.join("out");
    for (input, expected) in [
        (
            one.to_str().unwrap(),
            "need at least 2 demonstrations, got 1",
        ),
        // The NaN repetition is left out with its reason; one is too few to learn from.
        (
            nan.to_str().unwrap(),
            "only 1 of 2 demonstrations can be learned from, 2 are needed: demonstration 2: \
             joint a is NaN at sample 20 (0.20 s)",
        ),
        ("no/such/file.csv", "no/such/file.csv"),
    ] {
        let o = learn(&["--input", input, "--out", out.to_str().unwrap()]);
        assert!(!o.status.success(), "{input}");
        assert!(o.stderr.contains(expected), "{input}: {}", o.stderr);
        assert!(!o.stderr.contains("panicked"), "{}", o.stderr);
    }
}

/// bag play -> learner node -> recorder: the DemonstrationSet in the repository's simulated bag
/// comes back as a LearnedTrajectory with its method and metrics.
#[test]
fn the_node_learns_what_it_receives_over_dds() {
    let domain = domain();
    let bag = agree_system_tests::scratch("node_bag");
    let mut rec = node_command("agree_recorder", domain);
    rec.args([
        "--ros-args",
        "-p",
        &format!("output:={}", bag.display()),
        "-p",
        "topics:=['/agree/learned_trajectory']",
    ]);
    let rec = Proc::spawn("agree_recorder", rec);
    let learner = Proc::spawn(
        "agree_hmm_learner",
        node_command("agree_hmm_learner", domain),
    );
    std::thread::sleep(Duration::from_secs(2));
    let mut play = node_command("agree_bag", domain);
    play.args([
        "play",
        project_root()
            .join("bags/sim_reach_table")
            .to_str()
            .unwrap(),
        "--topics",
        "/agree/demonstrations",
        // The set comes at the bag's end, 25 s in: the learner's input, not the bag's timing,
        // is what this test is about.
        "--rate",
        "20",
    ]);
    run(play, Duration::from_secs(60)).expect_success();
    // Learning takes well under a second; the rest is discovery and the recorder's flush.
    std::thread::sleep(Duration::from_secs(3));
    rec.signal(libc::SIGINT);
    learner.signal(libc::SIGINT);
    let l = learner.wait(Duration::from_secs(20));
    rec.wait(Duration::from_secs(20)).expect_success();
    l.expect_success();
    assert!(
        l.stderr.contains("reach_table: hmm from 5 demonstrations"),
        "{}",
        l.stderr
    );
    let r = BagReader::open(&bag).unwrap();
    let msgs = r
        .messages(&Filter {
            topics: vec!["/agree/learned_trajectory".into()],
            ..Filter::default()
        })
        .unwrap();
    assert_eq!(msgs.len(), 1, "{}", l.stderr);
    let m: LearnedTrajectory = agree_msgs::decode(&msgs[0].data).unwrap();
    assert_eq!(m.method, LearnedTrajectory::METHOD_HMM);
    assert_eq!(m.exercise, "reach_table");
    assert_eq!(m.trajectory.joint_names, agree_msgs::JOINT_NAMES);
    let points = &m.trajectory.points;
    assert!(points.len() > 100);
    let last = points.last().unwrap();
    assert!(
        last.velocities.iter().all(|v| v.abs() < 1e-3),
        "ends at rest"
    );
    assert_eq!(last.accelerations.len(), 4);
    assert_eq!(m.metrics.njs.len(), 4);
    assert!(
        m.metrics.hand_end_point_error < 0.03,
        "{}",
        m.metrics.hand_end_point_error
    );
    assert!(m.metrics.computation_time > 0.0 && m.metrics.computation_time < 5.0);
}
