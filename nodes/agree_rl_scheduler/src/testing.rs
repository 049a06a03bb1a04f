//! Fixtures of the unit tests: the default arm model and seed 000's case-study patient.

use crate::profile::Profile;
use agree_model::{ArmModel, HumanParams, ModelParams};
use serde::Deserialize;

#[derive(Deserialize)]
struct Root {
    #[serde(rename = "/**")]
    all: Inner,
}
#[derive(Deserialize)]
struct Inner {
    #[serde(rename = "ros__parameters")]
    params: Groups,
}
#[derive(Deserialize)]
struct Groups {
    model: ModelParams,
    human: HumanParams,
}

pub fn model() -> ArmModel {
    let root: Root = serde_yaml_ng::from_str(agree_model::params::DEFAULTS_YAML).unwrap();
    let g = root.all.params;
    ArmModel::new(&g.model, &g.human).unwrap()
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
