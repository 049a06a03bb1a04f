//! The scheduler's state machine, without DDS: a patient's profile, the planned ladder, where the
//! patient is on it, and what to do with an outcome or a re-assessment. The node feeds it messages
//! and publishes what it returns.

use crate::config::SchedulerParams;
use crate::env::{EnvParams, ReachEnv};
use crate::lattice::Ladder;
use crate::nn::Mlp;
use crate::plan::{plan_ladder, Plan};
use crate::profile::Profile;
use crate::profile::ProfileError;
use crate::progress::{Applied, PatientState, StateError};
use agree_model::ArmModel;
use agree_msgs::agree_msgs::msg::{
    ExerciseOutcome, ExerciseOutcomePatient, ExerciseOutcomeResult, ExerciseTarget, PatientProfile,
};
use agree_msgs::builtin_interfaces::msg::Duration as RosDuration;
use agree_msgs::builtin_interfaces::msg::Time;
use agree_msgs::geometry_msgs::msg::Point;
use agree_msgs::std_msgs::msg::Header;
use agree_msgs::trajectory_msgs::msg::{JointTrajectory, JointTrajectoryPoint};
use std::path::PathBuf;

pub struct Scheduler {
    pub params: SchedulerParams,
    pub model: ArmModel,
    actor: Mlp,
    env: EnvParams,
    /// The assessed range cut to the device's limits: what planning uses.
    pub effective: Profile,
    /// What the device's limits cut from the assessed range (for the log).
    pub cut: Vec<String>,
    /// The planned targets, easiest first: the ladder's levels.
    pub plans: Vec<Plan>,
    pub lattice_count: usize,
    /// Reachable targets that could not be planned (logged, left off the ladder).
    pub unplanned: Vec<String>,
    pub state: PatientState,
    pub state_dir: PathBuf,
    /// Stamp of the current target's publication: older outcomes are stale.
    published_at: Option<Time>,
}

/// What the scheduler says after a change (see [`Scheduler::announce`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Announcement {
    pub profile: PatientProfile,
    /// `None` when no target could be planned.
    pub target: Option<ExerciseTarget>,
    pub trajectory: JointTrajectory,
}

/// What a handled message changed.
#[derive(Debug, Clone, PartialEq)]
pub enum Event {
    Progressed(Applied),
    Reassessed { levels: usize },
    Ignored(String),
}

#[derive(Debug, thiserror::Error)]
pub enum ScheduleError {
    #[error(transparent)]
    State(#[from] StateError),
    #[error(transparent)]
    Profile(#[from] ProfileError),
    #[error("policy: {0}")]
    Policy(String),
    #[error(transparent)]
    Model(#[from] agree_model::ModelError),
}

/// Gives the policy for an (effective) profile: loaded, or trained.
pub type PolicySource<'a> = dyn FnMut(&Profile) -> Result<(Mlp, EnvParams), String> + 'a;

impl Scheduler {
    /// Starts from the profile file's assessment, or from the patient's persisted state when the
    /// file has not changed since it was last read (a later assessment may have come by message).
    pub fn start(
        params: SchedulerParams,
        model: ArmModel,
        file_profile: Profile,
        state_dir: PathBuf,
        policy: &mut PolicySource,
    ) -> Result<Scheduler, ScheduleError> {
        Scheduler::open(params, model, file_profile, state_dir)?.start(policy)
    }

    /// The patient's state, before any policy is obtained (training may take a minute; the
    /// profile is known at once and others need it meanwhile).
    /// `model` is the arm validating `params` built.
    pub fn open(
        params: SchedulerParams,
        model: ArmModel,
        file_profile: Profile,
        state_dir: PathBuf,
    ) -> Result<Opened, ScheduleError> {
        // Until a policy is obtained, with the task it will be trained or read for.
        let env = params.env.clone();
        let state = match PatientState::load(&state_dir, &file_profile.patient_id)? {
            Some(mut s) => {
                if s.file_profile.as_ref() != Some(&file_profile) {
                    s.reassess(file_profile.clone(), 0);
                }
                s
            }
            None => PatientState::new(file_profile.clone(), 0),
        };
        let mut s = Scheduler {
            effective: state.profile.clone(),
            cut: Vec::new(),
            params,
            model,
            actor: Mlp {
                layers: Vec::new(),
                output: crate::nn::Output::Tanh,
            },
            env,
            plans: Vec::new(),
            lattice_count: 0,
            unplanned: Vec::new(),
            state,
            state_dir,
            published_at: None,
        };
        s.state.file_profile = Some(file_profile);
        Ok(Opened(s))
    }

    pub fn profile(&self) -> &Profile {
        &self.state.profile
    }

    /// Cuts the assessed range to the device, gets the policy, plans, fits the level, saves.
    fn adopt(&mut self, policy: &mut PolicySource) -> Result<(), ScheduleError> {
        let (effective, cut) = self.state.profile.within_device(&self.model.limits)?;
        let (actor, env) = policy(&effective).map_err(ScheduleError::Policy)?;
        env.check(&self.model.limits)
            .map_err(|(f, m)| ScheduleError::Policy(format!("{f}: {m}")))?;
        (self.effective, self.cut, self.actor, self.env) = (effective, cut, actor, env);
        self.replan();
        let ids: Vec<u32> = self.plans.iter().map(|p| p.target.id).collect();
        self.state.fit_to(&ids);
        self.published_at = None;
        self.state.save(&self.state_dir)?;
        Ok(())
    }

    fn replan(&mut self) {
        let profile = &self.effective;
        let ladder = Ladder::build(&self.model, profile, &self.params.lattice);
        let env = ReachEnv {
            model: &self.model,
            profile,
            params: &self.env,
            gamma: self.params.train.agent.gamma,
        };
        let (mut plans, mut unplanned) = (Vec::new(), Vec::new());
        for (t, r) in ladder
            .targets
            .iter()
            .zip(plan_ladder(&env, &self.actor, &ladder))
        {
            match r {
                Ok(p) => plans.push(p),
                // Whose failure it is: no plan can reach the target, or the policy missed it.
                Err(e) => unplanned.push(match crate::reach::reference_plan(&env, t) {
                    Err(unreachable) => unreachable.to_string(),
                    Ok(_) => format!(
                        "{e} (reachable: a minimum-jerk plan to it passes every check; the \
                         policy misses it)"
                    ),
                }),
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

    /// The node published the current target with this stamp.
    pub fn mark_published(&mut self, stamp: Time) {
        self.published_at = Some(stamp);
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
        // Another exercise (e.g. the learned one played in the same session) may share the
        // target id field's default.
        if msg.exercise != self.params.exercise {
            return Ok(Event::Ignored(format!(
                "outcome of exercise {:?}, scheduling {:?}",
                msg.exercise, self.params.exercise
            )));
        }
        if msg.target_id != current.target.id {
            return Ok(Event::Ignored(format!(
                "outcome for target {}, the current target is {}",
                msg.target_id, current.target.id
            )));
        }
        let stamp = msg.header.stamp.to_nanos();
        if let Some(p) = &self.published_at {
            // A stamped outcome from before the current target was published belongs to an
            // earlier exercise with the same target id (e.g. before a re-assessment).
            if stamp != 0 && stamp < p.to_nanos() {
                return Ok(Event::Ignored(format!(
                    "outcome for target {} stamped before the target was published",
                    msg.target_id
                )));
            }
        }
        // Decoded here: an unknown code (a newer player) moves no one, and says so.
        let codes = ExerciseOutcomeResult::try_from(msg.result)
            .and_then(|r| ExerciseOutcomePatient::try_from(msg.patient_behaviour).map(|b| (r, b)));
        let (result, behaviour) = match codes {
            Ok(c) => c,
            Err(e) => {
                tracing::warn!("outcome for target {} refused: {e}", msg.target_id);
                return Ok(Event::Ignored(format!("{e}: the outcome is refused")));
            }
        };
        let applied = self.state.apply(
            time_s,
            msg.target_id,
            result,
            behaviour,
            msg.final_hand_error,
            self.params.success_tolerance_m,
            &msg.reason,
        );
        self.state.target_id = self.plans.get(self.state.level).map(|p| p.target.id);
        self.state.save(&self.state_dir)?;
        Ok(Event::Progressed(applied))
    }

    /// A new assessment. A profile equal to the current one changes nothing; another patient's
    /// continues from their own persisted state (re-assessed if their limits changed).
    pub fn on_profile(
        &mut self,
        profile: Profile,
        policy: &mut PolicySource,
    ) -> Result<Event, ScheduleError> {
        if profile == self.state.profile {
            return Ok(Event::Ignored("the profile is the current one".into()));
        }
        // A refused profile (the device cannot serve it, no policy) leaves the assessment in
        // force as it was: the state is changed only once the new ladder is adopted.
        let before = self.state.clone();
        let result = self.reassess(profile, policy);
        if result.is_err() {
            self.state = before;
        }
        result
    }

    fn reassess(
        &mut self,
        profile: Profile,
        policy: &mut PolicySource,
    ) -> Result<Event, ScheduleError> {
        if profile.patient_id != self.state.patient_id {
            self.state = match PatientState::load(&self.state_dir, &profile.patient_id)? {
                Some(mut s) => {
                    if s.profile != profile {
                        s.reassess(profile, 0);
                    }
                    s
                }
                None => PatientState::new(profile, 0),
            };
        } else {
            self.state.reassess(profile, 0);
        }
        self.adopt(policy)?;
        Ok(Event::Reassessed {
            levels: self.plans.len(),
        })
    }

    /// Everything to publish after a change, in publication order, all with one stamp: the
    /// assessed profile, the target (the player labels a trajectory with the latest target),
    /// and its trajectory. With a target, outcomes stamped before `header` are stale from now.
    pub fn announce(&mut self, header: Header) -> Announcement {
        let mut profile = self.profile().to_msg();
        profile.header = header.clone();
        let target = self.target_message(header.clone());
        let trajectory = self.trajectory_message(header.clone());
        if target.is_some() {
            self.mark_published(header.stamp);
        }
        Announcement {
            profile,
            target,
            trajectory,
        }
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

    /// The current plan; with an empty ladder an empty trajectory, so a latched earlier one
    /// (other limits, another patient) is not played.
    pub fn trajectory_message(&self, header: Header) -> JointTrajectory {
        match self.current() {
            Some(p) => joint_trajectory(p, &self.model.joint_names, header),
            None => JointTrajectory {
                header,
                joint_names: self.model.joint_names.clone(),
                points: Vec::new(),
            },
        }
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

/// A scheduler whose patient state is loaded and whose policy is still to be obtained.
pub struct Opened(Scheduler);

impl Opened {
    /// The patient's profile, as [`Scheduler::profile`] will give it.
    pub fn profile(&self) -> &Profile {
        self.0.profile()
    }

    /// Obtains the policy, plans and fits the level.
    pub fn start(mut self, policy: &mut PolicySource) -> Result<Scheduler, ScheduleError> {
        self.0.adopt(policy)?;
        Ok(self.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::progress::Verdict;
    use crate::testing::{case_study, model, params, trained};

    fn fixture_policy(_: &Profile) -> Result<(Mlp, EnvParams), String> {
        let (actor, env) = trained();
        Ok((actor.clone(), env.clone()))
    }

    fn scheduler(dir: &std::path::Path) -> Scheduler {
        Scheduler::start(
            params(),
            model(),
            case_study(),
            dir.into(),
            &mut fixture_policy,
        )
        .unwrap()
    }

    fn outcome(s: &Scheduler, result: u8) -> ExerciseOutcome {
        ExerciseOutcome {
            patient_id: s.state.patient_id.clone(),
            exercise: s.params.exercise.clone(),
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
        let j = s.trajectory_message(Header::default());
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
        // So is the outcome of another exercise with the same target id (a learned one).
        let mut learned = outcome(&s, ExerciseOutcome::RESULT_ABORTED_TORQUE);
        learned.exercise = "reach_table".into();
        assert!(matches!(
            s.on_outcome(&learned, 2.5).unwrap(),
            Event::Ignored(m) if m.contains("reach_table")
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
        assert!(matches!(
            s.on_profile(same, &mut fixture_policy).unwrap(),
            Event::Ignored(_)
        ));
        let mut better = case_study();
        better.max[3] = 100f64.to_radians(); // the elbow now flexes to 100 deg
        better.limiting_posture[3] = 80f64.to_radians();
        let Event::Reassessed { levels } =
            s.on_profile(better.clone(), &mut fixture_policy).unwrap()
        else {
            panic!("not re-assessed");
        };
        assert_eq!((s.state.stage, s.state.level), (2, 0));
        assert_eq!(levels, s.plans.len());
        assert!(levels > 0);
        assert_eq!(s.profile(), &better);
        // One the device cannot serve (a start posture past its flexion limit) changes nothing.
        let mut unservable = better.clone();
        unservable.max[1] = 0.3;
        unservable.start_posture[1] = 0.2;
        let level_count = s.plans.len();
        assert!(matches!(
            s.on_profile(unservable, &mut fixture_policy),
            Err(ScheduleError::Profile(_))
        ));
        assert_eq!(
            (s.profile(), s.state.stage, s.plans.len()),
            (&better, 2, level_count)
        );
        for p in &s.plans {
            assert!(s.effective.within_limits(&p.points.last().unwrap().q, 0.0));
        }
        // An edited profile file is a re-assessment at the next start; an unchanged one keeps
        // the assessment received since.
        // The profile is known before a policy is obtained (the player needs it meanwhile).
        let opened = Scheduler::open(params(), model(), case_study(), dir.clone()).unwrap();
        assert_eq!(opened.profile(), &better);
        let again = scheduler(&dir);
        assert_eq!((again.state.stage, again.profile()), (2, &better));
        let mut edited = case_study();
        edited.max_hand_speed = 0.4;
        let opened = Scheduler::open(params(), model(), edited.clone(), dir.clone()).unwrap();
        assert_eq!(opened.profile(), &edited);
        let next = Scheduler::start(
            params(),
            model(),
            edited.clone(),
            dir.clone(),
            &mut fixture_policy,
        )
        .unwrap();
        assert_eq!((next.state.stage, next.profile()), (3, &edited));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn stale_outcomes_are_ignored_and_the_device_cuts_the_range() {
        let dir = std::env::temp_dir().join(format!("agree_stale_{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let mut s = scheduler(&dir);
        assert!(
            s.cut.iter().any(|c| c.starts_with("shoulder_abduction")),
            "{:?}",
            s.cut
        );
        for p in &s.plans {
            for x in &p.points {
                assert!(s.model.limits.min.iter().zip(&x.q).all(|(lo, q)| q >= lo));
                assert!(s.model.limits.max.iter().zip(&x.q).all(|(hi, q)| q <= hi));
            }
        }
        s.mark_published(Time {
            sec: 100,
            nanosec: 0,
        });
        let mut o = outcome(&s, ExerciseOutcome::RESULT_COMPLETED);
        o.header.stamp = Time {
            sec: 99,
            nanosec: 0,
        };
        assert!(matches!(s.on_outcome(&o, 1.0).unwrap(), Event::Ignored(_)));
        // A code this build does not know (a newer player) is refused by its value.
        let mut newer = o.clone();
        newer.header.stamp.sec = 101;
        newer.result = 200;
        match s.on_outcome(&newer, 1.0).unwrap() {
            Event::Ignored(why) => assert_eq!(
                why,
                "unknown ExerciseOutcome result code 200: the outcome is refused"
            ),
            _ => panic!("an unknown result moved the ladder"),
        }
        assert_eq!(s.state.history.len(), 0);
        o.header.stamp = Time {
            sec: 101,
            nanosec: 0,
        };
        assert!(matches!(
            s.on_outcome(&o, 1.0).unwrap(),
            Event::Progressed(_)
        ));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
