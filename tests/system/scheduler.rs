//! agree_rl_scheduler as a user runs it: `train` then `plan` on seed 000's case study (every
//! planned trajectory checked from the CSV files alone), bad input, and the node over DDS: an
//! outcome moves the patient, a restart keeps them there, a new profile re-assesses.

use agree_msgs::agree_msgs::msg::{ExerciseOutcome, ExerciseTarget, PatientProfile};
use agree_msgs::trajectory_msgs::msg::JointTrajectory;
use agree_runtime::topics::{
    EXERCISE_OUTCOME, EXERCISE_TARGET, PATIENT_PROFILE, PLANNED_TRAJECTORY,
};
use agree_runtime::{NoParams, NodeConfig, NodeInfo, RosNode};
use agree_system_tests::{bin, domain, node_command, project_root, run, Proc};
use futures::StreamExt;
use ros2_client::Subscription;
use serde_json::Value;
use std::path::Path;
use std::process::Command;
use std::time::Duration;

fn scheduler(args: &[&str]) -> agree_system_tests::ProcOutput {
    let mut c = Command::new(bin("agree_rl_scheduler"));
    c.args(args).current_dir(project_root());
    run(c, Duration::from_secs(300))
}

fn json(path: &Path) -> Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap()
}

/// A CSV as a header and rows of numbers (empty cells as NaN).
fn csv(path: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut lines = text.lines();
    let header = lines.next().unwrap().split(',').map(String::from).collect();
    let rows = lines
        .map(|l| {
            l.split(',')
                .map(|c| c.parse().unwrap_or(f64::NAN))
                .collect()
        })
        .collect();
    (header, rows)
}

const CASE: &str = "config/patient_case_study.yaml";

/// The case study's policy (TD3, the default), trained once for the suite's tests.
fn trained_policy() -> &'static Path {
    agree_system_tests::case_study_policy()
}

#[test]
fn train_then_plan_reaches_every_target_safely() {
    let policy = trained_policy();
    let curve = csv(&policy.join("learning_curve.csv"));
    assert_eq!(curve.0[0], "episode");
    assert!(!curve.1.is_empty());
    assert!(policy.join("learning_curve.svg").exists());
    let t = json(&policy.join("train.json"));
    assert_eq!(t["algo"], "td3");
    assert_eq!(t["reached"], t["targets"]);
    assert_eq!(json(&policy.join("policy.json"))["version"], 1);

    let out = agree_system_tests::scratch("plan");
    let o = scheduler(&[
        "plan",
        "--profile",
        CASE,
        "--policy",
        policy.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    o.expect_success();
    assert!(out.join("trajectories.svg").exists());
    let plan = json(&out.join("plan.json"));
    // Seed 000 Eq. 3-4 on the case study: r = l / 5 = 0.130 m, a 0.05 m step, I = 2 steps.
    assert_eq!(plan["lattice_count"], 81);
    let levels = plan["levels"].as_u64().unwrap() as usize;
    assert!((50..=80).contains(&levels), "{levels} levels");
    assert_eq!(
        plan["summary"]["planned"].as_u64().unwrap() as usize,
        levels
    );

    let (header, targets) = csv(&out.join("targets.csv"));
    assert_eq!(&header[..5], ["id", "x_m", "y_m", "z_m", "difficulty_m"]);
    assert_eq!(targets.len(), levels);
    // Eq. 10: in order of difficulty, easiest first.
    for w in targets.windows(2) {
        assert!(w[0][4] <= w[1][4]);
    }
    let profile_text = std::fs::read_to_string(project_root().join(CASE)).unwrap();
    assert!(profile_text.contains("max_hand_speed: 0.45"));
    let v_m = 0.45;
    // The case study's ranges (config/patient_case_study.yaml) cut to AGREE's software limits
    // (config/agree_model.yaml), deg.
    let range = [(-97.0, 7.0), (-90.0, 7.0), (-55.0, 42.0), (3.0, 90.0)];
    for row in &targets {
        let id = row[0] as u32;
        let path = out.join(format!("trajectories/target_{id}.csv"));
        let (h, rows) = csv(&path);
        assert_eq!(h[0], "t_s");
        assert_eq!(h[1], "shoulder_abduction_rad");
        assert!(h.contains(&"r_total".to_string()) && h.contains(&"r_a_elbow_flexion".to_string()));
        let col = |name: &str| h.iter().position(|c| c == name).unwrap();
        let (hx, speed) = (col("hand_x_m"), col("hand_speed_mps"));
        for r in &rows {
            for j in 0..4 {
                let deg = r[1 + j].to_degrees();
                assert!(
                    deg >= range[j].0 - 1e-6 && deg <= range[j].1 + 1e-6,
                    "target {id}: joint {j} at {deg} deg"
                );
            }
            assert!(r[speed] <= v_m, "target {id}: {} m/s", r[speed]);
        }
        let last = rows.last().unwrap();
        let end = [last[hx], last[hx + 1], last[hx + 2]];
        let err =
            ((end[0] - row[1]).powi(2) + (end[1] - row[2]).powi(2) + (end[2] - row[3]).powi(2))
                .sqrt();
        assert!(err <= 0.01, "target {id} ends {err} m away");
        assert_eq!(last[speed], 0.0, "target {id} ends at rest");
        // The hand between samples stays under V_m too.
        for w in rows.windows(2) {
            let d = ((w[1][hx] - w[0][hx]).powi(2)
                + (w[1][hx + 1] - w[0][hx + 1]).powi(2)
                + (w[1][hx + 2] - w[0][hx + 2]).powi(2))
            .sqrt();
            assert!(d / (w[1][0] - w[0][0]) <= v_m, "target {id}");
        }
    }
}

#[test]
fn bad_input_is_refused_with_a_clear_message() {
    let dir = agree_system_tests::scratch("bad");
    std::fs::create_dir_all(&dir).unwrap();
    let bad = dir.join("bad.yaml");
    let text = std::fs::read_to_string(project_root().join(CASE)).unwrap();
    std::fs::write(
        &bad,
        text.replace("elbow_flexion: 72.0", "elbow_flexion: 120.0"),
    )
    .unwrap();
    let out = dir.join("out");
    let mut all = Vec::new();
    let o = scheduler(&[
        "train",
        "--profile",
        bad.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    assert!(
        o.stderr.contains("limiting_posture_deg")
            || o.stderr.contains("limiting_posture.elbow_flexion"),
        "{}",
        o.stderr
    );
    assert!(
        o.stderr.contains("outside the patient's range"),
        "{}",
        o.stderr
    );
    all.push(o);
    let o = scheduler(&[
        "plan",
        "--profile",
        CASE,
        "--policy",
        "no/such/dir",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    assert!(o.stderr.contains("no/such/dir"), "{}", o.stderr);
    all.push(o);
    let o = scheduler(&["--ros-args", "-p", "train.algo:=ppo"]);
    assert!(!o.status.success());
    assert!(o.stderr.contains("train.algo"), "{}", o.stderr);
    all.push(o);
    for o in &all {
        assert!(!o.stderr.contains("panicked"), "{}", o.stderr);
    }
}

const INFO: NodeInfo = NodeInfo {
    name: "test_player",
    defaults: &[("inline", "/**:\n  ros__parameters: {}\n")],
};

async fn next<M: serde::de::DeserializeOwned + 'static>(sub: &Subscription<M>, what: &str) -> M {
    let mut s = Box::pin(sub.async_stream());
    tokio::time::timeout(Duration::from_secs(60), s.next())
        .await
        .unwrap_or_else(|_| panic!("no {what} in time"))
        .unwrap()
        .unwrap()
        .0
}

fn start_node(domain: u16, state: &Path) -> Proc {
    let mut c = node_command("agree_rl_scheduler", domain);
    c.current_dir(project_root()).args([
        "--ros-args",
        "-p",
        &format!("policy_dir:={}", trained_policy().display()),
        "-p",
        &format!("state_dir:={}", state.display()),
    ]);
    Proc::spawn("agree_rl_scheduler", c)
}

/// A player's view of the node: it receives the latched target, trajectory and profile, sends an
/// outcome, and sees the patient move up; a restart resumes there; a re-assessment restarts the
/// ladder.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_node_schedules_progresses_and_resumes_over_dds() {
    let domain = domain();
    let state = agree_system_tests::scratch("state");
    trained_policy();
    let mut config = NodeConfig::<NoParams>::from_args(&INFO, ["test_player"]).unwrap();
    config.dds.domain_id = domain;
    let mut node = RosNode::new(&config).unwrap();
    let targets = node.subscription(EXERCISE_TARGET).unwrap();
    let trajectories = node.subscription(PLANNED_TRAJECTORY).unwrap();
    let profiles = node.subscription(PATIENT_PROFILE).unwrap();
    let outcomes = node.publisher(EXERCISE_OUTCOME).unwrap();

    let sched = start_node(domain, &state);
    let t0: ExerciseTarget = next(&targets, "first target").await;
    let j0: JointTrajectory = next(&trajectories, "first trajectory").await;
    let p0: PatientProfile = next(&profiles, "profile").await;
    assert_eq!((t0.patient_id.as_str(), t0.level), ("case_study", 0));
    assert!(t0.level_count >= 50);
    assert_eq!(j0.joint_names, agree_msgs::JOINT_NAMES);
    let last = j0.points.last().unwrap();
    assert!(last.velocities.iter().all(|v| *v == 0.0));
    assert!((p0.max_hand_speed - 0.45).abs() < 1e-12);
    // The outcome publisher must be matched before the outcome goes out.
    tokio::time::sleep(Duration::from_secs(1)).await;
    let done = |t: &ExerciseTarget| ExerciseOutcome {
        patient_id: t.patient_id.clone(),
        exercise: t.exercise.clone(),
        target_id: t.target_id,
        result: ExerciseOutcome::RESULT_COMPLETED,
        patient_behaviour: ExerciseOutcome::PATIENT_FOLLOWED,
        final_hand_error: 0.004,
        ..Default::default()
    };
    outcomes.publish(done(&t0)).unwrap();
    let t1: ExerciseTarget = next(&targets, "next target").await;
    assert_eq!(t1.level, 1);
    assert!(t1.difficulty >= t0.difficulty);
    let resist = ExerciseOutcome {
        patient_behaviour: ExerciseOutcome::PATIENT_RESISTED,
        ..done(&t1)
    };
    outcomes.publish(done(&t1)).unwrap();
    let t2: ExerciseTarget = next(&targets, "third target").await;
    assert_eq!(t2.level, 2);
    outcomes
        .publish(ExerciseOutcome {
            target_id: t2.target_id,
            ..resist
        })
        .unwrap();
    let t3: ExerciseTarget = next(&targets, "easier target").await;
    assert_eq!((t3.level, t3.target_id), (1, t1.target_id));
    sched.signal(libc::SIGINT);
    let o = sched.wait(Duration::from_secs(20));
    o.expect_success();
    assert!(o.stderr.contains("Down: level 2 -> 1"), "{}", o.stderr);

    // Restart: the patient is still at level 1.
    let sched = start_node(domain, &state);
    let mut s = Box::pin(targets.async_stream());
    let t = tokio::time::timeout(Duration::from_secs(60), async {
        loop {
            let (m, _) = s.next().await.unwrap().unwrap();
            // Skip our own late copies from before the restart, if any.
            if m.header.stamp != t3.header.stamp {
                return m;
            }
        }
    })
    .await
    .expect("target after the restart");
    assert_eq!((t.level, t.target_id), (1, t1.target_id));

    // A re-assessment: the elbow now flexes to 100 deg. A new stage from the easiest target.
    let mut better = p0.clone();
    better.max_position[3] = 100f64.to_radians();
    let profile_pub = node.publisher(PATIENT_PROFILE).unwrap();
    tokio::time::sleep(Duration::from_secs(1)).await;
    profile_pub.publish(better).unwrap();
    let t = tokio::time::timeout(Duration::from_secs(60), async {
        loop {
            let (m, _) = s.next().await.unwrap().unwrap();
            if m.level == 0 {
                return m;
            }
        }
    })
    .await
    .expect("target after the re-assessment");
    assert_eq!(t.level, 0);
    sched.signal(libc::SIGINT);
    let o = sched.wait(Duration::from_secs(20));
    o.expect_success();
    assert!(o.stderr.contains("re-assessed: stage 2"), "{}", o.stderr);
    let saved = json(&state.join("case_study.json"));
    assert_eq!(saved["stage"], 2);
    assert_eq!(saved["history"].as_array().unwrap().len(), 3);
}
