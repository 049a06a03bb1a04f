//! Fixtures of the unit tests: the default arm model and seed 000's case-study patient.

use crate::profile::Profile;
use agree_model::ArmModel;

pub fn model() -> ArmModel {
    ArmModel::from_defaults()
}

pub fn case_study() -> Profile {
    let m = model();
    Profile::from_yaml(
        crate::CASE_STUDY_YAML,
        crate::CASE_STUDY_FILE,
        &m.joint_names,
        m.limb_length(),
    )
    .unwrap()
}

/// The case study cut to the device's limits: what the scheduler plans on.
pub fn effective_case_study() -> Profile {
    case_study().within_device(&model().limits).unwrap().0
}

/// The scheduler's default parameters (config/rl_scheduler.yaml).
pub fn params() -> crate::config::SchedulerParams {
    crate::config::NODE_INFO
        .resolve::<crate::config::SchedulerParams>(["t"])
        .unwrap()
        .params
}

/// A TD3 policy trained once for the case study with the default parameters.
pub fn trained() -> &'static (crate::nn::Mlp, crate::env::EnvParams) {
    static TRAINED: std::sync::OnceLock<(crate::nn::Mlp, crate::env::EnvParams)> =
        std::sync::OnceLock::new();
    TRAINED.get_or_init(|| {
        let (m, p, sp) = (model(), effective_case_study(), params());
        let ladder = crate::lattice::Ladder::build(&m, &p, &sp.lattice);
        let t = crate::train::train_reachable(&m, &p, &ladder, &sp.env, &sp.train, None, |_, _| {});
        assert!(t.complete(), "the fixture policy reaches every target");
        assert!(t.unreachable.is_empty());
        (t.trained.actor, sp.env)
    })
}
