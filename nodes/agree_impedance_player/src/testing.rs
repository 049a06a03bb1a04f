//! Fixtures of the unit tests.

use crate::trajectory::Trajectory;
use agree_model::ArmModel;

/// A minimum-jerk reach between two postures over `duration`, at 100 Hz, from rest to rest.
pub fn reach(m: &ArmModel, from: [f64; 4], to: [f64; 4], duration: f64) -> Trajectory {
    let n = (duration * 100.0) as usize;
    let mj = agree_model::spline::min_jerk;
    Trajectory {
        joint_names: m.joint_names.clone(),
        t: (0..=n).map(|k| k as f64 / 100.0).collect(),
        q: (0..=n)
            .map(|k| {
                let s = mj(k as f64 / n as f64);
                (0..4).map(|i| from[i] + (to[i] - from[i]) * s).collect()
            })
            .collect(),
        qd: None,
    }
}

/// An execution of a 3 s reach prepared from its first posture with moderate gains and
/// thresholds, and that posture.
pub fn execution() -> (crate::player::Execution, Vec<f64>) {
    use crate::limits::SafetyLimits;
    use crate::modes::AssistanceMode;
    use crate::player::Execution;
    let m = ArmModel::from_defaults();
    let limits = SafetyLimits::device(&m);
    let tr = reach(&m, [-0.3, -0.3, 0.0, 0.6], [-0.5, -1.0, 0.2, 1.2], 3.0);
    let v = crate::validate::validate(&tr, &limits, &m, false).expect("a valid reach");
    let q0 = vec![-0.3, -0.3, 0.0, 0.6];
    let e = Execution::prepare(
        &v,
        &q0,
        &limits,
        &m,
        &motion(),
        AssistanceMode::PassiveAssisted,
        &gains(),
        monitor(),
    )
    .expect("prepared");
    (e, q0)
}

/// The soft start and stop of config/impedance_player.yaml, where their defaults live.
pub fn motion() -> crate::player::MotionParams {
    crate::config::NODE_INFO
        .params_with::<crate::config::PlayerParams>(&[])
        .expect("config/impedance_player.yaml resolves (tested)")
        .motion
}

/// The unit tests' impedance gains.
pub fn gains() -> crate::modes::Gains {
    crate::modes::Gains {
        stiffness: vec![200.0; 4],
        damping: vec![10.0; 4],
    }
}

/// The unit tests' thresholds: 0.1 rad and 8 N m for 0.2 s.
pub fn monitor() -> crate::monitor::MonitorParams {
    crate::monitor::MonitorParams {
        max_tracking_error: vec![0.1; 4],
        tracking_hold_s: 0.2,
        max_interaction_torque: vec![8.0; 4],
        torque_hold_s: 0.2,
        behaviour_work_j: 0.5,
    }
}
