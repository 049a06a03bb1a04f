//! The scheduler's state machine, without DDS: a patient's profile, the planned ladder, where the
//! patient is on it, and what to do with an outcome or a re-assessment. The node feeds it messages
//! and publishes what it returns.

use crate::config::SchedulerParams;
use crate::env::{EnvParams, ReachEnv};
use crate::lattice::Ladder;
use crate::nn::Mlp;
use crate::plan::{plan_ladder, Plan};
use crate::profile::Profile;
use crate::progress::{Applied, PatientState, StateError};
use agree_model::ArmModel;
use agree_msgs::agree_msgs::msg::{ExerciseOutcome, ExerciseTarget};
use agree_msgs::builtin_interfaces::msg::Duration as RosDuration;
use agree_msgs::geometry_msgs::msg::Point;
use agree_msgs::std_msgs::msg::Header;
use agree_msgs::trajectory_msgs::msg::{JointTrajectory, JointTrajectoryPoint};
use std::path::PathBuf;

pub struct Scheduler {
    pub params: SchedulerParams,
    pub model: ArmModel,
    actor: Mlp,
    env: EnvParams,
    /// The planned targets, easiest first: the ladder's levels.
    pub plans: Vec<Plan>,
    pub lattice_count: usize,
    /// Reachable targets that could not be planned (logged, left off the ladder).
    pub unplanned: Vec<String>,
    pub state: PatientState,
    pub state_dir: PathBuf,
}

/// What a handled message changed.
#[derive(Debug, Clone, PartialEq)]
pub enum Event {
    Progressed(Applied),
    Reassessed { levels: usize },
    Ignored(String),
}

impl Scheduler {
    /// `profile` is used unless the state directory holds a later assessment of the same patient.
    pub fn new(
        params: SchedulerParams,
        profile: Profile,
        actor: Mlp,
        env: EnvParams,
        state_dir: PathBuf,
    ) -> Result<Scheduler, StateError> {
        let model = params.arm_model();
        let state = match PatientState::load(&state_dir, &profile.patient_id)? {
            Some(s) => s,
            None => PatientState::new(profile, 0),
        };
        let mut s = Scheduler {
            params,
            model,
            actor,
            env,
            plans: Vec::new(),
            lattice_count: 0,
            unplanned: Vec::new(),
            state,
            state_dir,
        };
        s.replan();
        s.state.fit_to(s.plans.len());
        s.state.save(&s.state_dir)?;
        Ok(s)
    }

    pub fn profile(&self) -> &Profile {
        &self.state.profile
    }

    fn replan(&mut self) {
        let profile = &self.state.profile;
        let ladder = Ladder::build(&self.model, profile, &self.params.lattice);
        let env = ReachEnv {
            model: &self.model,
            profile,
            params: &self.env,
            gamma: self.params.train.agent.gamma,
        };
        let (mut plans, mut unplanned) = (Vec::new(), Vec::new());
        for r in plan_ladder(&env, &self.actor, &ladder) {
            match r {
                Ok(p) => plans.push(p),
                Err(e) => unplanned.push(e.to_string()),
            }
        }
        self.lattice_count = ladder.lattice_count;
        self.plans = plans;
        self.unplanned = unplanned;
    }

    /// The current exercise, if the ladder has any level.
    pub fn current(&self) -> Option<&Plan> {
        self.plans.get(self.state.level)
    }

    pub fn on_outcome(&mut self, msg: &ExerciseOutcome, time_s: f64) -> Result<Event, StateError> {
        let Some(current) = self.current() else {
            return Ok(Event::Ignored("the ladder is empty".into()));
        };
        if msg.patient_id != self.state.patient_id {
            return Ok(Event::Ignored(format!(
                "outcome for patient {:?}, scheduling {:?}",
                msg.patient_id, self.state.patient_id
            )));
        }
        if msg.target_id != current.target.id {
            return Ok(Event::Ignored(format!(
                "outcome for target {}, the current target is {}",
                msg.target_id, current.target.id
            )));
        }
        let applied = self.state.apply(
            time_s,
            msg.target_id,
            msg.result,
            msg.patient_behaviour,
            msg.final_hand_error,
            self.params.success_tolerance_m,
            &msg.reason,
        );
        self.state.save(&self.state_dir)?;
        Ok(Event::Progressed(applied))
    }

    /// A new assessment: a profile equal to the current one (e.g. our own latched message
    /// coming back) changes nothing.
    pub fn on_profile(&mut self, profile: Profile) -> Result<Event, StateError> {
        if profile == self.state.profile {
            return Ok(Event::Ignored("the profile is the current one".into()));
        }
        if profile.patient_id != self.state.patient_id {
            // Another patient: their own state, or a fresh one.
            self.state = match PatientState::load(&self.state_dir, &profile.patient_id)? {
                Some(mut s) => {
                    s.reassess(profile, 0);
                    s
                }
                None => PatientState::new(profile, 0),
            };
        } else {
            self.state.reassess(profile, 0);
        }
        self.replan();
        self.state.fit_to(self.plans.len());
        self.state.save(&self.state_dir)?;
        Ok(Event::Reassessed {
            levels: self.plans.len(),
        })
    }

    pub fn target_message(&self, header: Header) -> Option<ExerciseTarget> {
        let plan = self.current()?;
        let [x, y, z] = plan.target.position;
        Some(ExerciseTarget {
            header,
            patient_id: self.state.patient_id.clone(),
            exercise: self.params.exercise.clone(),
            target_id: plan.target.id,
            level: self.state.level as u32,
            level_count: self.plans.len() as u32,
            position: Point { x, y, z },
            difficulty: plan.target.difficulty,
        })
    }

    pub fn trajectory_message(&self, header: Header) -> Option<JointTrajectory> {
        self.current()
            .map(|p| joint_trajectory(p, &self.state.profile.joint_names, header))
    }
}

/// A plan as a JointTrajectory: positions and velocities at the planner's period.
pub fn joint_trajectory(plan: &Plan, joint_names: &[String], header: Header) -> JointTrajectory {
    JointTrajectory {
        header,
        joint_names: joint_names.to_vec(),
        points: plan
            .points
            .iter()
            .map(|p| JointTrajectoryPoint {
                positions: p.q.clone(),
                velocities: p.qd.clone(),
                accelerations: Vec::new(),
                effort: Vec::new(),
                time_from_start: RosDuration::from_secs_f64(p.t),
            })
            .collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::progress::Verdict;
    use crate::testing::{case_study, params, trained};

    fn scheduler(dir: &std::path::Path) -> Scheduler {
        let (actor, env) = trained();
        Scheduler::new(
            params(),
            case_study(),
            actor.clone(),
            env.clone(),
            dir.into(),
        )
        .unwrap()
    }

    fn outcome(s: &Scheduler, result: u8) -> ExerciseOutcome {
        ExerciseOutcome {
            patient_id: s.state.patient_id.clone(),
            target_id: s.current().unwrap().target.id,
            result,
            patient_behaviour: ExerciseOutcome::PATIENT_FOLLOWED,
            final_hand_error: 0.005,
            ..Default::default()
        }
    }

    #[test]
    fn outcomes_move_the_patient_and_survive_a_restart() {
        let dir = std::env::temp_dir().join(format!("agree_sched_{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let mut s = scheduler(&dir);
        assert_eq!(s.state.level, 0);
        let t0 = s.target_message(Header::default()).unwrap();
        assert_eq!((t0.level, t0.level_count as usize), (0, s.plans.len()));
        // The easiest target first (Eq. 10).
        assert!(s.plans.iter().all(|p| p.target.difficulty >= t0.difficulty));
        let j = s.trajectory_message(Header::default()).unwrap();
        assert_eq!(j.points.len(), s.current().unwrap().points.len());
        for _ in 0..2 {
            let o = outcome(&s, ExerciseOutcome::RESULT_COMPLETED);
            assert!(
                matches!(s.on_outcome(&o, 1.0).unwrap(), Event::Progressed(a) if a.verdict == Verdict::Up)
            );
        }
        assert_eq!(s.state.level, 2);
        // An outcome for another target is stale: ignored.
        let mut stale = outcome(&s, ExerciseOutcome::RESULT_ABORTED_TORQUE);
        stale.target_id = t0.target_id;
        assert!(matches!(
            s.on_outcome(&stale, 2.0).unwrap(),
            Event::Ignored(_)
        ));
        let o = outcome(&s, ExerciseOutcome::RESULT_ABORTED_TORQUE);
        s.on_outcome(&o, 3.0).unwrap();
        assert_eq!(s.state.level, 1);
        // A restart finds the patient where they were.
        let again = scheduler(&dir);
        assert_eq!((again.state.level, again.state.history.len()), (1, 3));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_reassessment_resets_the_limits_and_the_ladder() {
        let dir = std::env::temp_dir().join(format!("agree_reassess_{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let mut s = scheduler(&dir);
        let o = outcome(&s, ExerciseOutcome::RESULT_COMPLETED);
        s.on_outcome(&o, 1.0).unwrap();
        let same = s.profile().clone();
        assert!(matches!(s.on_profile(same).unwrap(), Event::Ignored(_)));
        let mut better = case_study();
        better.max[3] = 100f64.to_radians(); // the elbow now flexes to 100 deg
        better.limiting_posture[3] = 80f64.to_radians();
        let Event::Reassessed { levels } = s.on_profile(better.clone()).unwrap() else {
            panic!("not re-assessed");
        };
        assert_eq!((s.state.stage, s.state.level), (2, 0));
        assert_eq!(levels, s.plans.len());
        assert!(levels > 0);
        assert_eq!(s.profile(), &better);
        for p in &s.plans {
            assert!(better.within_limits(&p.points.last().unwrap().q, 0.0));
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
