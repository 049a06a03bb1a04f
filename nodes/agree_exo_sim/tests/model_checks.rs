//! Checks of the simulated device's physics and of its controller, without DDS.

use agree_exo_sim::config::{ExoSimParams, NODE_INFO};
use agree_exo_sim::sim::Simulation;
use agree_msgs::agree_msgs::msg::{ExoStatus, ImpedanceCommand, ModeCommandMode};

fn params(extra: &[&str]) -> ExoSimParams {
    let mut argv = vec!["agree_exo_sim", "--ros-args"];
    for e in extra {
        argv.push("-p");
        argv.push(e);
    }
    NODE_INFO.resolve::<ExoSimParams>(argv).unwrap().params
}

#[test]
fn energy_is_conserved_without_friction_input_or_compensation() {
    let p = params(&[]);
    let mut sim = Simulation::new(&p).unwrap();
    let plant = &mut sim.plant;
    plant.ideal = true;
    plant.q = [-0.6, -0.9, -0.3, 1.0];
    plant.qd = [1.0, -0.8, 1.5, -2.0];
    let zero = [0.0; 4];
    let e0 = plant.energy();
    let mut max_kinetic: f64 = 0.0;
    let mut max_drift: f64 = 0.0;
    for _ in 0..10_000 {
        plant.advance(&zero, &zero, 0.001, p.physics_substeps);
        let ke = plant.model.dynamics.kinetic_energy(&plant.q, &plant.qd);
        max_kinetic = max_kinetic.max(ke);
        max_drift = max_drift.max((plant.energy() - e0).abs());
    }
    // Relative to the energy that moves between kinetic and potential during the run.
    let rel = max_drift / max_kinetic;
    eprintln!("energy drift over 10 s: {max_drift:.3e} J, {rel:.3e} of the peak kinetic energy {max_kinetic:.3} J");
    assert!(rel < 1e-6, "relative drift {rel:e}");
}

#[test]
fn transparent_mode_holds_the_arm_against_gravity() {
    let p = params(&[]);
    let mut sim = Simulation::new(&p).unwrap();
    let q0 = sim.plant.q;
    sim.device
        .request_mode(ModeCommandMode::Transparent, "test", &q0, 0.0)
        .unwrap();
    for _ in 0..10_000 {
        sim.step();
    }
    for j in 0..4 {
        let drift_deg_s = (sim.plant.q[j] - q0[j]).to_degrees().abs() / 10.0;
        eprintln!("joint {j}: transparent-mode drift {drift_deg_s:.5} deg/s");
        assert!(
            drift_deg_s < 0.1,
            "joint {j} drifted {drift_deg_s:.4} deg/s"
        );
    }
}

#[test]
fn without_compensation_the_arm_falls() {
    // The control case of the test above: the e-stop with motors off lets gravity act.
    let p = params(&[
        "controller.estop_behaviour:=off",
        "initial_position_deg:=[-40.0, -50.0, -13.0, 35.0]",
    ]);
    let mut sim = Simulation::new(&p).unwrap();
    let q0 = sim.plant.q;
    sim.device.set_estop(true, "test", &q0, 0.0);
    for _ in 0..1000 {
        sim.step();
    }
    assert!(
        (sim.plant.q[1] - q0[1]).abs() > 0.05,
        "flexion stayed at {}",
        sim.plant.q[1]
    );
}

fn command(sim: &Simulation, position: Vec<f64>) -> ImpedanceCommand {
    ImpedanceCommand {
        joint_names: sim.device.limits.joint_names.clone(),
        position,
        velocity: vec![0.0; 4],
        stiffness: vec![150.0, 150.0, 80.0, 80.0],
        damping: vec![8.0, 8.0, 4.0, 4.0],
        feedforward_torque: vec![0.0; 4],
        ..Default::default()
    }
}

#[test]
fn impedance_mode_tracks_a_setpoint_and_the_watchdog_holds() {
    let p = params(&[]);
    let mut sim = Simulation::new(&p).unwrap();
    let q0 = sim.plant.q;
    sim.device
        .request_mode(ModeCommandMode::Impedance, "test", &q0, 0.0)
        .unwrap();
    let target = vec![q0[0] - 0.2, q0[1] - 0.3, q0[2], q0[3] + 0.3];
    for _ in 0..1500 {
        let c = command(&sim, target.clone());
        let now = sim.time();
        sim.device.command(&c, now).unwrap();
        sim.step();
    }
    for j in 0..4 {
        assert!(
            (sim.plant.q[j] - target[j]).abs() < 0.5f64.to_radians(),
            "joint {j}: {} vs {}",
            sim.plant.q[j],
            target[j]
        );
    }
    // Commands stop: after 50 ms the device holds where it is.
    for _ in 0..60 {
        sim.step();
    }
    let st = sim.device.status();
    assert_eq!(st.mode, ExoStatus::MODE_HOLD);
    assert_eq!(st.watchdog_trips, 1);
    assert!(st.fault_history & ExoStatus::FAULT_COMMAND_TIMEOUT != 0);
}

#[test]
fn bad_commands_are_rejected_and_never_applied() {
    let p = params(&[]);
    let mut sim = Simulation::new(&p).unwrap();
    let q0 = sim.plant.q;
    sim.device
        .request_mode(ModeCommandMode::Impedance, "test", &q0, 0.0)
        .unwrap();
    let good = command(&sim, q0.to_vec());
    sim.device.command(&good, 0.0).unwrap();
    let mut nan = good.clone();
    nan.position[1] = f64::NAN;
    let mut far = good.clone();
    far.position[3] = 3.0; // beyond the elbow's hard stop
    let mut stiff = good.clone();
    stiff.stiffness[0] = 1e6;
    let mut names = good.clone();
    names.joint_names.swap(0, 1);
    for (c, needle) in [
        (nan, "not finite"),
        (far, "software limits"),
        (stiff, "stiffness[0]"),
        (names, "joint_names"),
    ] {
        let e = sim.device.command(&c, 0.001).unwrap_err();
        assert!(e.contains(needle), "{e}");
        assert_eq!(
            sim.device.setpoint().unwrap().position,
            q0,
            "a rejected command was applied"
        );
    }
    let st = sim.device.status();
    assert_eq!(st.rejected_commands, 4);
    assert!(st.faults & ExoStatus::FAULT_COMMAND_REJECTED != 0);
    assert!(st.message.contains("joint_names"), "{}", st.message);
}

#[test]
fn estop_latches_until_released() {
    let p = params(&[]);
    let mut sim = Simulation::new(&p).unwrap();
    let q = sim.plant.q;
    sim.device
        .request_mode(ModeCommandMode::Estop, "test", &q, 0.0)
        .unwrap();
    assert_eq!(sim.device.status().mode, ExoStatus::MODE_ESTOP);
    assert!(sim
        .device
        .request_mode(ModeCommandMode::Impedance, "test", &q, 0.1)
        .is_err());
    assert_eq!(sim.device.status().mode, ExoStatus::MODE_ESTOP);
    sim.device.set_estop(false, "test", &q, 0.2);
    assert_eq!(sim.device.status().mode, ExoStatus::MODE_HOLD);
    sim.device
        .request_mode(ModeCommandMode::Transparent, "test", &q, 0.3)
        .unwrap();
    // Damped e-stop: the joints brake, torque opposes motion only.
    sim.plant.qd = [0.5, -0.5, 0.2, 0.3];
    sim.device.set_estop(true, "test", &q, 0.4);
    let tau = sim.device.update(&q, &sim.plant.qd, 0.4);
    for j in 0..4 {
        assert!(tau[j] * sim.plant.qd[j] < 0.0);
    }
}

#[test]
fn software_limits_and_torque_saturation() {
    let p = params(&[]);
    let mut sim = Simulation::new(&p).unwrap();
    let q = sim.plant.q;
    sim.device
        .request_mode(ModeCommandMode::Transparent, "test", &q, 0.0)
        .unwrap();
    let mut beyond = q;
    beyond[3] = 127f64.to_radians(); // past the elbow's software limit (125 deg)
    let tau = sim.device.update(&beyond, &[0.0; 4], 0.0);
    let st = sim.device.status();
    assert!(st.faults & ExoStatus::FAULT_JOINT_LIMIT != 0);
    let grav = sim.model().dynamics.gravity_torque(&beyond);
    assert!(tau[3] < grav[3], "the wall pushes the elbow back");
    let tau = sim.device.update(&q, &[0.0, 0.0, 0.0, 0.0], 0.001);
    assert!(tau
        .iter()
        .zip(&sim.device.limits.max_torque)
        .all(|(t, m)| t.abs() <= *m));
    // Velocity above the limit: safe stop into hold.
    sim.device.update(&q, &[0.0, 5.0, 0.0, 0.0], 0.002);
    let st = sim.device.status();
    assert_eq!(st.mode, ExoStatus::MODE_HOLD);
    assert!(st.fault_history & ExoStatus::FAULT_VELOCITY_LIMIT != 0);
}

#[test]
fn same_seed_same_demonstration() {
    let p = params(&[]);
    let a = agree_exo_sim::headless::simulate(&p, "hand_to_mouth", 2, 10).unwrap();
    let b = agree_exo_sim::headless::simulate(&p, "hand_to_mouth", 2, 10).unwrap();
    assert_eq!(a.set, b.set);
    let c =
        agree_exo_sim::headless::simulate(&params(&["seed:=2"]), "hand_to_mouth", 2, 10).unwrap();
    assert_ne!(a.set, c.set);
}

/// The virtual therapist's demonstrations stay in the range of the real HuG-MP ones. Reference
/// figures (7 subjects, 100 Hz, 5-sample smoothing; `examples/compare_hugmp.rs` recomputes them):
/// one-way reaching segments last 1.75 +- 0.48 s with flexion peaks of ~62 deg/s, knee-to-mouth
/// 1.57 s with elbow peaks of ~83 deg/s, 1.2-1.7 sub-movements per segment, the elbow starting
/// 0.10-0.23 s before the shoulder, duration CV 0.10 within a subject. A simulated repetition is
/// out and back (two segments).
#[test]
fn demonstrations_resemble_hugmp() {
    use agree_data::stats::{mean_std, rep_stats};
    let p = params(&[]);
    for (exercise, joint, peak_range) in [
        ("reach_table", 1, (35.0, 110.0)),
        ("hand_to_mouth", 3, (55.0, 150.0)),
    ] {
        let d = agree_exo_sim::headless::simulate(&p, exercise, 8, 10).unwrap();
        assert_eq!(d.set.repetitions.len(), 8);
        let s: Vec<_> = d.set.repetitions.iter().map(|r| rep_stats(r, 5)).collect();
        let (dur, dur_sd) = mean_std(&s.iter().map(|x| x.duration).collect::<Vec<_>>());
        assert!((2.5..6.5).contains(&dur), "{exercise}: mean duration {dur}");
        assert!(
            (0.04..0.25).contains(&(dur_sd / dur)),
            "{exercise}: duration CV {}",
            dur_sd / dur
        );
        let (peak, _) = mean_std(
            &s.iter()
                .map(|x| x.peak_speed[joint].to_degrees())
                .collect::<Vec<_>>(),
        );
        assert!(
            peak > peak_range.0 && peak < peak_range.1,
            "{exercise}: peak speed {peak} deg/s"
        );
        let (sub, _) = mean_std(&s.iter().map(|x| x.submovements as f64).collect::<Vec<_>>());
        assert!(
            (1.8..4.0).contains(&sub),
            "{exercise}: {sub} sub-movements per repetition"
        );
        let (lead, _) = mean_std(
            &s.iter()
                .filter_map(|x| x.elbow_minus_shoulder_onset)
                .collect::<Vec<_>>(),
        );
        assert!(
            (-0.4..0.0).contains(&lead),
            "{exercise}: elbow - shoulder onset {lead} s"
        );
    }
}

/// In impedance mode the virtual patient changes how well the arm follows: a resisting patient
/// pulls it away from the setpoint, a helping one toward it, a spastic one brakes fast motion.
#[test]
fn virtual_patient_resists_or_helps_in_impedance_mode() {
    let error_with = |effort: &str| {
        let p = params(&[&format!("patient.voluntary_effort:={effort}")]);
        let mut sim = Simulation::new(&p).unwrap();
        let q0 = sim.plant.q;
        sim.device
            .request_mode(ModeCommandMode::Impedance, "test", &q0, 0.0)
            .unwrap();
        let target = vec![q0[0], q0[1] - 0.5, q0[2], q0[3] + 0.5];
        let mut c = command(&sim, target.clone());
        c.stiffness = vec![40.0, 40.0, 20.0, 20.0];
        let mut worst: f64 = 0.0;
        for i in 0..3000 {
            let now = sim.time();
            sim.device.command(&c, now).unwrap();
            sim.step();
            if i > 1500 {
                worst = worst.max((sim.plant.q[1] - target[1]).abs());
            }
        }
        worst
    };
    let (passive, resisting, helping) = (error_with("0.0"), error_with("-0.6"), error_with("0.6"));
    assert!(
        resisting > 2.0 * passive,
        "resisting {resisting} vs passive {passive}"
    );
    assert!(helping < passive, "helping {helping} vs passive {passive}");
}
