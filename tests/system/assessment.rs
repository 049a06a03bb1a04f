//! The active assessment end to end. Offline: `agree_exo_sim simulate --assessment` writes the
//! virtual patient's assessment as a bag, and `agree_recorder assess` measures it into a
//! profile. Live: the therapy session begun with the assessment (`assessment:=true`) builds its
//! ladder from the measured profile, every impedance command stays inside it, and measuring
//! the session's own bag again offline gives the same profile.

use agree_bag::BagReader;
use agree_data::profile::ProfileFile;
use agree_msgs::agree_msgs::msg::{
    AssessmentPrompt, ExerciseTarget, ImpedanceCommand, PatientProfile,
};
use agree_msgs::trajectory_msgs::msg::JointTrajectory;
use agree_system_tests::{bin, decode_all, domain, node_command, project_root, run, Proc};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("agree_assess_{}_{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn assess(bag: &Path, out: &Path) -> agree_system_tests::ProcOutput {
    let mut c = Command::new(bin("agree_recorder"));
    c.arg("assess")
        .arg("--input")
        .arg(bag)
        .arg("--out")
        .arg(out);
    run(c, Duration::from_secs(120))
}

fn profile(path: &Path) -> ProfileFile {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    ProfileFile::from_yaml(&text).unwrap()
}

#[test]
fn a_simulated_assessment_bag_is_measured_into_a_profile() {
    let dir = tmp("offline");
    std::fs::create_dir_all(&dir).unwrap();
    let bag = dir.join("bag");
    let mut c = Command::new(bin("agree_exo_sim"));
    c.args(["simulate", "--assessment", "--out"]).arg(&bag);
    let o = run(c, Duration::from_secs(120));
    o.expect_success();
    assert!(o.stdout.contains("48 trials"), "{}", o.stdout);
    let yaml = dir.join("profile.yaml");
    let o = assess(&bag, &yaml);
    o.expect_success();
    let p = profile(&yaml);
    // The simulator's default virtual patient (config/exo_sim.yaml), within 3 deg of its
    // comfortable edges (the unit test checks against what it really reaches).
    let expected = [
        ("shoulder_abduction", -80.0, 0.0),
        ("shoulder_flexion", -85.0, 0.0),
        ("shoulder_rotation", -50.0, 30.0),
        ("elbow_flexion", 5.0, 120.0),
    ];
    for (name, lo, hi) in expected {
        let r = &p.joints[name];
        assert!(
            (r.min_deg - lo).abs() < 3.0 && (r.max_deg - hi).abs() < 3.0,
            "{name}: {r:?}\n{}",
            o.stdout
        );
        assert!(p.derivation[&format!("joints.{name}.min_deg")].starts_with("median of 3"));
    }
    assert!(p.assessment_gaps.is_empty(), "{:?}", p.assessment_gaps);
    assert!(
        p.max_hand_speed > 0.5 && p.max_hand_speed < 1.0,
        "{}",
        p.max_hand_speed
    );
    // A bag without the prompts is refused, naming what is missing.
    let stream = dir.join("stream");
    let mut c = Command::new(bin("agree_bag"));
    c.current_dir(project_root())
        .args(["import-csv", "bags/sim_reach_table.csv", "--out"])
        .arg(&stream);
    run(c, Duration::from_secs(60)).expect_success();
    let o = assess(&stream, &dir.join("none.yaml"));
    assert!(!o.status.success());
    assert!(
        o.stderr
            .contains("0 on /agree/assessment/prompt: an assessment needs both"),
        "{}",
        o.stderr
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// The session's parameter file with a quicker virtual patient: the protocol takes about 100 s
/// instead of 220 s. Its fast movements stay as fast as the default patient's (a quarter of the
/// range in 0.6 s instead of 0.4 in 1 s).
fn quick_session_file(dir: &Path) -> PathBuf {
    let text = std::fs::read_to_string(project_root().join("config/therapy_session.yaml")).unwrap();
    let marker = "    patient:\n";
    assert!(text.contains(marker));
    let quick = text.replacen(
        marker,
        "    patient:\n      assessment: {far_move_s: 1.0, hold_s: 0.3, fast_move_s: 0.6, \
         fast_share: 0.25, rest_s: 0.3}\n",
        1,
    );
    let path = dir.join("quick_session.yaml");
    std::fs::write(&path, quick).unwrap();
    path
}

#[test]
fn a_session_begun_with_the_assessment_plays_inside_the_measured_profile() {
    let domain = domain();
    let out = tmp("session");
    std::fs::create_dir_all(&out).unwrap();
    let params = quick_session_file(&out);
    let mut c = node_command("agree_launch", domain);
    c.current_dir(project_root())
        .arg(format!("output:={}", out.display()))
        .arg(format!("params_file:={}", params.display()))
        .args([
            "assessment:=true",
            "patient:=p104",
            "scheduled_exercises:=2",
            "repetitions:=3",
        ]);
    let run = Proc::spawn_watched("agree_launch", c).wait(Duration::from_secs(420));
    run.expect_success();
    assert!(
        run.stdout.contains("therapy session completed"),
        "{}",
        run.stdout
    );

    // The measured profile, as the recorder wrote it.
    let measured = profile(&out.join("profile.yaml"));
    assert_eq!(measured.patient_id, "p104");
    assert_eq!(measured.joints.len(), 4, "{:?}", measured.assessment_gaps);
    let bag = BagReader::open(&out.join("bag")).unwrap();
    let prompts = decode_all::<AssessmentPrompt>(&bag, "/agree/assessment/prompt");
    assert_eq!(prompts.len(), 48 * 2 + 1);
    assert_eq!(prompts.last().unwrap().1.event, AssessmentPrompt::FINISHED);

    // Every profile on the topic is the measured one: the case study never came into force.
    let profiles = decode_all::<PatientProfile>(&bag, "/agree/patient_profile");
    let names = &profiles[0].1.joint_names;
    let range = |j: usize| {
        let r = &measured.joints[&names[j]];
        (r.min_deg.to_radians(), r.max_deg.to_radians())
    };
    assert!(profiles.len() >= 2, "the recorder's and the scheduler's");
    for (_, p) in &profiles {
        assert_eq!(&p.joint_names, names);
        for j in 0..names.len() {
            let (lo, hi) = range(j);
            assert!((p.min_position[j] - lo).abs() < 1e-9 && (p.max_position[j] - hi).abs() < 1e-9);
        }
        assert_eq!(p.patient_id, "p104");
    }
    let first_profile = profiles[0].0;

    // The ladder is built from it: every target and plan came after it, every plan inside it.
    let targets = decode_all::<ExerciseTarget>(&bag, "/agree/exercise_target");
    assert!(
        !targets.is_empty()
            && targets
                .iter()
                .all(|(t, x)| *t > first_profile && x.patient_id == "p104")
    );
    let plans = decode_all::<JointTrajectory>(&bag, "/agree/planned_trajectory");
    for (_, plan) in &plans {
        for point in &plan.points {
            for (j, q) in point.positions.iter().enumerate() {
                let (lo, hi) = range(j);
                assert!(
                    *q >= lo - 1e-9 && *q <= hi + 1e-9,
                    "a plan at {:.2} deg",
                    q.to_degrees()
                );
            }
        }
    }
    // Every impedance command inside it: the session's own check, and this test's.
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report/session.json")).unwrap())
            .unwrap();
    let checked = &summary["commands"];
    assert_eq!(
        (checked["outside"].as_u64(), checked["unchecked"].as_u64()),
        (Some(0), Some(0)),
        "{checked}"
    );
    let commands = decode_all::<ImpedanceCommand>(&bag, "/agree/impedance_command");
    assert!(commands.len() > 5000, "{} commands", commands.len());
    assert!(commands.iter().all(|(t, _)| *t > first_profile));
    for (_, cmd) in &commands {
        for (j, q) in cmd.position.iter().enumerate() {
            let (lo, hi) = range(j);
            assert!(
                *q >= lo && *q <= hi,
                "a command at {:.2} deg",
                q.to_degrees()
            );
        }
    }
    assert!(summary["failure"].is_null(), "{summary}");
    assert_eq!(
        summary["exercises"].as_array().map(Vec::len),
        Some(3),
        "the learned one and two"
    );
    // The report shows the measured profile beside the one the patient had before.
    let md = std::fs::read_to_string(out.join("report/report.md")).unwrap();
    assert!(
        md.contains("## Patient profile")
            && md.contains("The session began with the active assessment")
            && md.contains("| joint | measured | before: `")
            && md.contains("patient_case_study.yaml` |"),
        "{md}"
    );

    // The session's own bag, measured again offline: the same profile.
    let again = out.join("again.yaml");
    let mut c = Command::new(bin("agree_recorder"));
    c.args(["assess", "--patient-id", "p104", "--input"])
        .arg(out.join("bag"))
        .arg("--out")
        .arg(&again);
    agree_system_tests::run(c, Duration::from_secs(120)).expect_success();
    assert_eq!(profile(&again), measured);
    let _ = std::fs::remove_dir_all(&out);
}
