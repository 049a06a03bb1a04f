//! The bags shipped in `bags/` open and hold what their README says (no `../shared` needed).

use agree_bag::convert::export_demoset;
use agree_system_tests::project_root;

#[test]
fn hugmp_bag_matches_its_csv() {
    let root = project_root().join("bags");
    let from_bag =
        export_demoset(&root.join("hugmp_S01_motion27"), "/agree/demonstrations").unwrap();
    let from_csv = agree_data::read_csv(&root.join("hugmp_S01_motion27.csv")).unwrap();
    assert_eq!(from_bag.joint_names, agree_msgs::JOINT_NAMES);
    assert_eq!(from_bag.repetitions.len(), 10);
    for (a, b) in from_bag.repetitions.iter().zip(&from_csv.repetitions) {
        assert_eq!(a.rep, b.rep);
        assert_eq!(a.time, b.time);
        for (ra, rb) in a.position.iter().zip(&b.position) {
            for (x, y) in ra.iter().zip(rb) {
                assert!((x - y).abs() < 1e-12);
            }
        }
    }
    // The JointState stream holds every sample too.
    let stream = export_demoset(&root.join("hugmp_S01_motion27"), "/joint_states").unwrap();
    let samples: usize = from_csv.repetitions.iter().map(|r| r.time.len()).sum();
    assert_eq!(stream.repetitions[0].time.len(), samples);
}

#[test]
fn simulated_bag_has_five_repetitions_of_reach_table() {
    let root = project_root().join("bags");
    let r = agree_bag::BagReader::open(&root.join("sim_reach_table")).unwrap();
    let msgs = r
        .messages(&agree_bag::Filter {
            topics: vec!["/agree/demonstrations".into()],
            ..Default::default()
        })
        .unwrap();
    let set: agree_msgs::agree_msgs::msg::DemonstrationSet =
        agree_msgs::decode(&msgs[0].data).unwrap();
    assert_eq!(set.exercise, "reach_table");
    assert_eq!(set.demonstrations.len(), 5);
    assert!(set.source.contains("agree_exo_sim"));
}
