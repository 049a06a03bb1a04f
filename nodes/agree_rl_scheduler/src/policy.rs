//! A trained policy on disk: `policy.json` in a directory, versioned, with what it was trained
//! for (the environment and the profile), so a plan never runs a policy on a task it did not learn.

use crate::agent::Algo;
use crate::env::{EnvParams, ACTION_DIM, STATE_DIM};
use crate::nn::{Mlp, Output};
use crate::profile::Profile;
use crate::train::Evaluation;
use serde::{Deserialize, Serialize};
use std::path::Path;
use thiserror::Error;

pub const FORMAT: &str = "agree_rl_scheduler/policy";
pub const VERSION: u32 = 1;
pub const FILE_NAME: &str = "policy.json";

#[derive(Debug, Error)]
pub enum PolicyError {
    #[error("{path}: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
    #[error("{path}: not a policy file: {message}")]
    Format { path: String, message: String },
    #[error("{path}: {message}")]
    Incompatible { path: String, message: String },
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PolicyFile {
    pub format: String,
    pub version: u32,
    pub algo: Algo,
    pub seed: u64,
    pub state_dim: usize,
    pub action_dim: usize,
    pub sizes: Vec<usize>,
    pub env: EnvParams,
    pub profile: Profile,
    pub episodes: usize,
    pub steps: usize,
    pub best_episode: usize,
    pub reached: usize,
    pub targets: usize,
    /// The actor's weights as it computes them (f32; a file written in f64 reads rounded).
    pub actor: Vec<f32>,
    /// The critics' weights when the actor was evaluated best: where a re-assessed patient's
    /// next training starts. Absent in files written before them (that training starts afresh);
    /// a build before them ignores the field.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub critics: Vec<Vec<f32>>,
}

pub struct Policy {
    pub file: PolicyFile,
    pub actor: Mlp,
}

impl Policy {
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        actor: Mlp,
        algo: Algo,
        seed: u64,
        env: &EnvParams,
        profile: &Profile,
        episodes: usize,
        steps: usize,
        best_episode: usize,
        eval: &Evaluation,
    ) -> Policy {
        Policy {
            file: PolicyFile {
                format: FORMAT.into(),
                version: VERSION,
                algo,
                seed,
                state_dim: STATE_DIM,
                action_dim: ACTION_DIM,
                sizes: actor.sizes(),
                env: env.clone(),
                profile: profile.clone(),
                episodes,
                steps,
                best_episode,
                reached: eval.reached,
                targets: eval.targets,
                actor: actor.parameters(),
                critics: Vec::new(),
            },
            actor,
        }
    }

    /// The best policy of a training run, with what it was trained for.
    pub fn from_trained(
        trained: &crate::train::Trained,
        seed: u64,
        env: &EnvParams,
        profile: &Profile,
    ) -> Policy {
        let mut policy = Policy::new(
            trained.actor.clone(),
            trained.algo,
            seed,
            env,
            profile,
            trained.episodes_run,
            trained.steps_run,
            trained.best_episode,
            &trained.best,
        );
        policy.file.critics = trained.critics.iter().map(|c| c.parameters()).collect();
        policy
    }

    /// The actor and critics to start a next training from; `None` when the file keeps no
    /// critics or they do not fit the actor's hidden layers.
    pub fn warm(&self) -> Option<crate::train::Warm> {
        let sizes = &self.file.sizes;
        let mut critic_sizes = vec![STATE_DIM + ACTION_DIM];
        critic_sizes.extend(sizes.get(1..sizes.len().checked_sub(1)?)?);
        critic_sizes.push(1);
        let critics: Option<Vec<Mlp>> = self
            .file
            .critics
            .iter()
            .map(|c| Mlp::from_parameters(&critic_sizes, Output::Linear, c))
            .collect();
        let critics = critics.filter(|c| !c.is_empty())?;
        Some(crate::train::Warm {
            actor: self.actor.clone(),
            critics,
        })
    }

    pub fn save(&self, dir: &Path) -> Result<(), PolicyError> {
        let path = dir.join(FILE_NAME);
        let io = |source| PolicyError::Io {
            path: path.display().to_string(),
            source,
        };
        std::fs::create_dir_all(dir).map_err(io)?;
        let text = serde_json::to_string(&self.file).expect("a policy serializes");
        // Write then rename: a policy is never seen half written.
        let tmp = dir.join(format!("{FILE_NAME}.tmp"));
        std::fs::write(&tmp, text).map_err(io)?;
        std::fs::rename(&tmp, &path).map_err(io)
    }

    /// Loads `dir/policy.json` (or `dir` itself when it is the file).
    pub fn load(dir: &Path) -> Result<Policy, PolicyError> {
        let path = if dir.is_dir() {
            dir.join(FILE_NAME)
        } else {
            dir.to_path_buf()
        };
        let shown = path.display().to_string();
        let text = std::fs::read_to_string(&path).map_err(|source| PolicyError::Io {
            path: shown.clone(),
            source,
        })?;
        let format = |message: String| PolicyError::Format {
            path: shown.clone(),
            message,
        };
        let head: serde_json::Value =
            serde_json::from_str(&text).map_err(|e| format(e.to_string()))?;
        if head.get("format").and_then(|v| v.as_str()) != Some(FORMAT) {
            return Err(format(format!("expected \"format\": \"{FORMAT}\"")));
        }
        let version = head.get("version").and_then(|v| v.as_u64());
        if version != Some(VERSION as u64) {
            return Err(PolicyError::Incompatible {
                path: shown,
                message: format!("version {version:?}; this build reads version {VERSION}"),
            });
        }
        let file: PolicyFile = serde_json::from_value(head).map_err(|e| format(e.to_string()))?;
        if file.state_dim != STATE_DIM || file.action_dim != ACTION_DIM {
            return Err(PolicyError::Incompatible {
                path: shown,
                message: format!(
                    "state/action sizes {}/{}; this build uses {STATE_DIM}/{ACTION_DIM}",
                    file.state_dim, file.action_dim
                ),
            });
        }
        let actor =
            Mlp::from_parameters(&file.sizes, Output::Tanh, &file.actor).ok_or_else(|| {
                format(format!(
                    "{} weights do not fit layers {:?}",
                    file.actor.len(),
                    file.sizes
                ))
            })?;
        if actor.input_dim() != STATE_DIM || actor.output_dim() != ACTION_DIM {
            return Err(format(format!(
                "layers {:?} do not fit the task",
                file.sizes
            )));
        }
        Ok(Policy { file, actor })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::case_study;
    use rand::SeedableRng;

    fn policy() -> Policy {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
        let actor = Mlp::new(&[STATE_DIM, 8, ACTION_DIM], Output::Tanh, 0.1, &mut rng);
        let eval = Evaluation {
            reached: 3,
            targets: 4,
            mean_final_distance: 0.01,
        };
        Policy::new(
            actor,
            Algo::Td3,
            7,
            &crate::testing::params().env,
            &case_study(),
            10,
            500,
            9,
            &eval,
        )
    }

    #[test]
    fn save_and_load_round_trip() {
        let dir = std::env::temp_dir().join(format!("agree_policy_rt_{}", std::process::id()));
        let p = policy();
        p.save(&dir).unwrap();
        let back = Policy::load(&dir).unwrap();
        assert_eq!(back.file, p.file);
        assert_eq!(back.actor, p.actor);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// The critics saved with a policy come back as a warm start; a file without them (written
    /// before they were kept) loads all the same and gives none.
    #[test]
    fn critics_round_trip_as_a_warm_start() {
        let dir = std::env::temp_dir().join(format!("agree_policy_warm_{}", std::process::id()));
        let mut p = policy();
        assert!(p.warm().is_none(), "no critics, no warm start");
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let mut critic = || {
            Mlp::new(
                &[STATE_DIM + ACTION_DIM, 8, 1],
                Output::Linear,
                0.1,
                &mut rng,
            )
        };
        let critics: Vec<Mlp> = vec![critic(), critic()];
        p.file.critics = critics.iter().map(|c| c.parameters()).collect();
        p.save(&dir).unwrap();
        let back = Policy::load(&dir).unwrap();
        let warm = back.warm().expect("critics kept");
        assert_eq!((&warm.actor, &warm.critics), (&p.actor, &critics));
        // A critic that does not fit the actor's hidden layers gives no warm start.
        p.file.critics[1].pop();
        assert!(p.warm().is_none());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn other_versions_and_broken_files_are_refused_by_name() {
        let dir = std::env::temp_dir().join(format!("agree_policy_bad_{}", std::process::id()));
        let p = policy();
        p.save(&dir).unwrap();
        let path = dir.join(FILE_NAME);
        let text = std::fs::read_to_string(&path).unwrap();
        std::fs::write(&path, text.replace("\"version\":1", "\"version\":2")).unwrap();
        let e = Policy::load(&dir).err().unwrap().to_string();
        assert!(
            e.contains("version Some(2)") && e.contains("policy.json"),
            "{e}"
        );
        std::fs::write(&path, text.replace("\"actor\":[", "\"actor\":[1.0,")).unwrap();
        let e = Policy::load(&dir).err().unwrap().to_string();
        assert!(e.contains("weights do not fit"), "{e}");
        std::fs::write(&path, "{}").unwrap();
        assert!(Policy::load(&dir)
            .err()
            .unwrap()
            .to_string()
            .contains("not a policy file"));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
