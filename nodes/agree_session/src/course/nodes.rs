//! Every node's parameters for a course's sessions: each node's own defaults, then its section of
//! `config/therapy_session.yaml`, then what the launch file sets inline (the parameters a
//! launch argument gives), as `agree_launch` would resolve them for the live session.

use crate::config::{SessionParams, NODE_INFO as SESSION_INFO};
use agree_exo_sim::config::{ExoSimParams, NODE_INFO as SIM_INFO};
use agree_hmm_learner::config::{LearnerNodeParams, NODE_INFO as LEARNER_INFO};
use agree_impedance_player::config::{PlayerParams, NODE_INFO as PLAYER_INFO};
use agree_model::ArmModel;
use agree_recorder::config::{RecorderParams, NODE_INFO as RECORDER_INFO};
use agree_rl_scheduler::config::{SchedulerParams, NODE_INFO as SCHEDULER_INFO};
use agree_runtime::ParamError;

/// The therapy session's parameter file, as the launch file passes it to every node.
pub const SESSION_FILE: &str = "config/therapy_session.yaml";
pub const SESSION_YAML: &str = include_str!("../../../../config/therapy_session.yaml");

/// One session's nodes, as configured for the live session.
#[derive(Debug, Clone)]
pub struct Nodes {
    pub sim: ExoSimParams,
    pub recorder: RecorderParams,
    pub learner: LearnerNodeParams,
    pub scheduler: SchedulerParams,
    pub player: PlayerParams,
    pub session: SessionParams,
    /// The arm models validating the learner's, the scheduler's and the player's parameters
    /// built: what each of them runs on.
    pub models: Models,
}

#[derive(Debug, Clone)]
pub struct Models {
    pub learner: ArmModel,
    pub scheduler: ArmModel,
    pub player: ArmModel,
}

impl Nodes {
    /// `exercise`, `scheduled_exercises` and `repetitions` are the launch arguments of the same
    /// names, passed to the nodes as the launch file passes them.
    pub fn resolve(
        exercise: &str,
        scheduled_exercises: usize,
        repetitions: u32,
    ) -> Result<Nodes, ParamError> {
        let file = [(SESSION_FILE, SESSION_YAML)];
        let sim: ExoSimParams = SIM_INFO.params_with(&file)?;
        let launch = format!(
            "agree_recorder:\n  ros__parameters:\n    session:\n      enabled: true\n      \
             ask_simulator: true\n      exercise: {exercise}\n      repetitions: {repetitions}\n\
             agree_hmm_learner:\n  ros__parameters:\n    max_demonstrations: {repetitions}\n\
             therapy_session:\n  ros__parameters:\n    scheduled_exercises: {scheduled_exercises}\n    \
             demonstrations: {repetitions}\n"
        );
        let with_launch = [(SESSION_FILE, SESSION_YAML), ("the launch file", &launch)];
        let (learner, learner_model) = LEARNER_INFO.built_with(&with_launch)?;
        let (scheduler, scheduler_model) = SCHEDULER_INFO.built_with(&file)?;
        let (player, player_model) = PLAYER_INFO.built_with(&file)?;
        Ok(Nodes {
            sim,
            recorder: RECORDER_INFO.params_with(&with_launch)?,
            learner,
            scheduler,
            player,
            session: SESSION_INFO.params_with(&with_launch)?,
            models: Models {
                learner: learner_model,
                scheduler: scheduler_model,
                player: player_model,
            },
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The learner cuts a JointState bag as the recorder would, reading the recorder's file
    /// without depending on the recorder.
    #[test]
    fn the_learner_segments_with_the_recorders_defaults() {
        let recorder: RecorderParams = RECORDER_INFO.params_with(&[]).unwrap();
        let learner = agree_hmm_learner::load::recorder_segmenter().unwrap();
        assert_eq!(learner, recorder.session.segment);
    }

    #[test]
    fn the_session_file_and_the_launch_arguments_reach_each_node() {
        let n = Nodes::resolve("reach_table", 8, 4).unwrap();
        assert!(n.recorder.session.enabled);
        assert_eq!(n.recorder.session.exercise, "reach_table");
        assert_eq!(n.recorder.session.segment.still_s, 0.2);
        assert_eq!(n.session.scheduled_exercises, 8);
        assert_eq!(n.recorder.session.repetitions, 4);
        assert_eq!(n.session.demonstrations, 4);
        assert_eq!(n.learner.max_demonstrations, 4);
        assert_eq!(n.scheduler.train.algo, agree_rl_scheduler::agent::Algo::Td3);
        assert!(n.player.require_profile);
        // The three share config/agree_model.yaml: one arm.
        assert_eq!(n.models.learner, n.models.player);
        assert_eq!(n.models.scheduler, n.models.player);
        assert_eq!(
            n.sim.patient.comfortable_max_deg,
            vec![5.0, 0.0, 5.0, 120.0]
        );
    }
}
