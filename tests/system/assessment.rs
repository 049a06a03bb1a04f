//! The active assessment end to end. Offline: `agree_exo_sim simulate --assessment` writes the
//! virtual patient's assessment as a bag, and `agree_recorder assess` measures it into a
//! profile. Live: the recorder runs the assessment with the simulator's virtual patient over
//! DDS, and its bag measured again offline gives the same profile.

use agree_bag::BagReader;
use agree_data::profile::ProfileFile;
use agree_msgs::agree_msgs::msg::{AssessmentPrompt, PatientProfile};
use agree_system_tests::{bin, decode_all, domain, node_command, project_root, run, Proc};
use std::path::Path;
use std::process::Command;
use std::time::Duration;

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
    let dir = agree_system_tests::scratch("offline");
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

/// The recorder asks the simulator's virtual patient for the assessment over DDS, cuts the
/// trials by the prompts as they arrive and publishes the measured profile; measuring its bag
/// again offline gives the same profile. A quicker patient than the default (one repetition per
/// joint and direction: 16 trials in about 40 s instead of 48 in 220 s). What a session does
/// with the measured profile (the ladder and every command inside it) is the course's test
/// (`a_course_that_starts_with_the_assessment_plans_from_the_measured_profile`).
#[test]
fn the_recorder_measures_the_simulated_patient_live_as_offline() {
    let domain = domain();
    let out = agree_system_tests::scratch("live");
    std::fs::create_dir_all(&out).unwrap();
    let mut sim = node_command("agree_exo_sim", domain);
    sim.arg("--ros-args");
    for (name, value) in [
        ("repetitions", "1"),
        ("far_move_s", "1.0"),
        ("hold_s", "0.3"),
        ("fast_move_s", "0.6"),
        ("fast_share", "0.25"),
        ("rest_s", "0.3"),
    ] {
        sim.args(["-p", &format!("patient.assessment.{name}:={value}")]);
    }
    let _sim = Proc::spawn("agree_exo_sim", sim);
    let bag = out.join("bag");
    let yaml = out.join("profile.yaml");
    let mut rec = node_command("agree_recorder", domain);
    rec.args(["--ros-args", "-p"])
        .arg(format!("output:={}", bag.display()))
        .args([
            "-p",
            "topics:=['/joint_states', '/agree/assessment/prompt', '/agree/patient_profile']",
            "-p",
            "assessment.enabled:=true",
            "-p",
            "assessment.ask_simulator:=true",
            "-p",
            "assessment.patient_id:=p104",
            "-p",
        ])
        .arg(format!("assessment.profile_out:={}", yaml.display()));
    let rec = Proc::spawn_watched("agree_recorder", rec);
    let published = rec.wait_for_line(
        &["assessment: PatientProfile published"],
        1,
        Duration::from_secs(180),
    );
    assert!(published.is_some(), "{}", rec.output_so_far());
    // The latched profile reaches the bag, then the recorder stops and closes it.
    std::thread::sleep(Duration::from_millis(500));
    rec.signal(libc::SIGINT);
    let done = rec.wait(Duration::from_secs(20));
    done.expect_success();

    let measured = profile(&yaml);
    assert_eq!(measured.patient_id, "p104");
    assert_eq!(measured.joints.len(), 4, "{:?}", measured.assessment_gaps);
    // One repetition per range end: measured, and said to be unchecked by others (16 ends).
    assert_eq!(
        measured.assessment_gaps.len(),
        16,
        "{:?}",
        measured.assessment_gaps
    );
    assert!(measured
        .assessment_gaps
        .iter()
        .all(|g| g.contains("from 1 ") && g.contains("fewer than the 3 that outvote a bad one")));
    let reader = BagReader::open(&bag).unwrap();
    let prompts = decode_all::<AssessmentPrompt>(&reader, "/agree/assessment/prompt");
    assert_eq!(
        prompts.len(),
        16 * 2 + 1,
        "a start and an end per trial, then finished"
    );
    assert_eq!(prompts.last().unwrap().1.event, AssessmentPrompt::FINISHED);
    // What went out on the topic is the file, joint for joint.
    let profiles = decode_all::<PatientProfile>(&reader, "/agree/patient_profile");
    let p = &profiles.last().expect("the recorder's profile, recorded").1;
    assert_eq!(p.patient_id, "p104");
    for (j, name) in p.joint_names.iter().enumerate() {
        let r = &measured.joints[name];
        assert!(
            (p.min_position[j] - r.min_deg.to_radians()).abs() < 1e-9,
            "{name}"
        );
        assert!(
            (p.max_position[j] - r.max_deg.to_radians()).abs() < 1e-9,
            "{name}"
        );
    }
    // The bag measured again offline: the same profile.
    let again = out.join("again.yaml");
    let mut c = Command::new(bin("agree_recorder"));
    c.args(["assess", "--patient-id", "p104", "--input"])
        .arg(&bag)
        .arg("--out")
        .arg(&again);
    run(c, Duration::from_secs(120)).expect_success();
    assert_eq!(profile(&again), measured);
    let _ = std::fs::remove_dir_all(&out);
}
