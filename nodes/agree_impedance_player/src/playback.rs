//! The player's jobs from offer to outcome, sans-io: every rule about a job lives here, and
//! both drivers (the DDS node and the in-process course) feed it the same inputs and apply the
//! effects it returns. One job at a time: an offer while another plays is not played (its
//! sender gets the outcome and sends again). A job is prepared when offered and started at the
//! next cycle, if the arm is still where it was planned from and the device has reported its
//! mode; the arm is held at every end but an e-stop (the device stopped the motors already,
//! only the operator releases it). Before the process lets go of the device (its last job, a
//! shutdown), the hold is confirmed; a FollowJointTrajectory goal that completed waits for the
//! arm to settle within its tolerances. Then the outcome.

use crate::config::PlayerParams;
use crate::cycle::{Cancel, Cycle, Decision, Device, Ending, STALE_STATE_S};
use crate::goal::{outside_goal, Tolerances};
use crate::job::{begin, outcome_base, refuse, start_refusal, Job, Prepared, Run, Start};
use crate::player::{Measured, Setpoint};
use agree_model::ArmModel;
use agree_msgs::agree_msgs::msg::{
    ExerciseOutcome, ExoStatusMode, ModeCommandMode, PatientProfile,
};

/// A job is planned from joint states at most this old, s.
pub const PREPARE_STATE_S: f64 = 0.2;
/// A prepared job waits this long for joint states fresher than [`STALE_STATE_S`] before it is
/// refused, s: a gap in the stream (a loaded machine, a network hiccup) delays the start, and
/// nothing moves before the arm is seen again at the start posture.
pub const START_WAIT_S: f64 = 1.0;
/// The device is asked to hold again this often until its status shows it, s ...
pub const HOLD_RESEND_S: f64 = 0.2;
/// ... for at most this long, s.
pub const HOLD_CONFIRM_S: f64 = 1.0;

/// What the driver knows at a cycle, or when a job is offered.
#[derive(Debug, Clone, Copy)]
pub struct Inputs<'a> {
    /// A steady clock, s (any origin: only differences are used).
    pub now_s: f64,
    /// The latest joint states in the device's joint order; None without every joint.
    pub measured: Option<&'a Measured>,
    /// Age of the latest joint states, s; None when none has arrived.
    pub state_age_s: Option<f64>,
    /// From the device's stamp to their receipt, s (ROS clock); None when unknown.
    pub state_delay_s: Option<f64>,
    pub device: Option<Device<'a>>,
    /// How many statuses have been received: a confirmation is one received after a request.
    pub statuses: u64,
    pub shutdown: bool,
    /// The goal being played was cancelled.
    pub cancel: bool,
}

impl Inputs<'_> {
    fn measured_within(&self, age_s: f64) -> Option<&Measured> {
        self.measured
            .filter(|_| self.state_age_s.is_some_and(|a| a < age_s))
    }
}

/// A job offered to the player, with the tolerances of the FollowJointTrajectory goal it
/// serves, if it came as one.
pub struct Offer {
    pub job: Job,
    pub goal: Option<Tolerances>,
    /// The process lets go of the device after this job (a one-shot player): the hold is
    /// confirmed before the outcome.
    pub last: bool,
}

/// What a goal's client is told.
#[derive(Debug, Clone, PartialEq)]
pub enum GoalEvent {
    /// Validated and moving.
    Started,
    /// Refused before anything moved, and why.
    Refused(String),
    /// Over: how, in words, and the goal tolerance the arm stayed outside of, if any.
    Done {
        ending: Ending,
        reason: String,
        outside_goal: Option<String>,
    },
}

/// What the driver does, in order.
#[derive(Debug, Clone, PartialEq)]
pub enum Effect {
    /// Ask the device for this mode.
    Mode(ModeCommandMode),
    /// Send this setpoint (as an impedance command), `t` s into the execution.
    Setpoint { t: f64, setpoint: Setpoint },
    /// Publish this outcome (the driver stamps it).
    Outcome(ExerciseOutcome),
    /// Tell the goal's client (only for an offer with a goal).
    Goal(GoalEvent),
}

enum Phase {
    Idle,
    /// Prepared when offered; starts at the next cycle with fresh joint states.
    Starting {
        prepared: Box<Prepared>,
        out: Box<ExerciseOutcome>,
        offer: OfferInfo,
        /// When the first cycle found the joint states stale.
        stale_since: Option<f64>,
    },
    Playing {
        run: Box<Run>,
        t0: f64,
        last_cycle: f64,
        final_q: Vec<f64>,
        offer: OfferInfo,
    },
    /// Ended and held: waiting for the hold's confirmation and the arm to settle into the goal.
    Closing {
        out: Box<ExerciseOutcome>,
        ending: Ending,
        reason: String,
        /// Statuses received before the hold was asked for, and when it was last asked.
        confirm: Option<(u64, f64, f64)>,
        /// The goal's tolerances, the posture to settle at, and until when.
        settle: Option<(Tolerances, Vec<f64>, f64)>,
        goal: bool,
    },
}

struct OfferInfo {
    origin: String,
    goal: Option<Tolerances>,
    last: bool,
}

/// The player's jobs. `name` is the node's fully qualified name, the device's
/// `mode_requested_by` for its requests; `period_s` its cycle.
pub struct Playback {
    name: String,
    period_s: f64,
    phase: Phase,
    /// Takes offers (lifecycle: active; always, unmanaged).
    active: bool,
    /// The motion playing is stopped gradually because the player left `active`.
    deactivated: bool,
}

impl Playback {
    pub fn new(name: &str, period_s: f64) -> Playback {
        Playback {
            name: name.to_string(),
            period_s,
            phase: Phase::Idle,
            active: true,
            deactivated: false,
        }
    }

    /// Whether offers are taken (lifecycle: active).
    pub fn is_active(&self) -> bool {
        self.active
    }

    /// Takes offers from now on (lifecycle `activate`).
    pub fn activate(&mut self) {
        self.active = true;
    }

    /// Takes no offer from now on (lifecycle `deactivate`, `shutdown`, error processing); a
    /// motion playing stops gradually as a cancel stops it and ends held, its outcome saying
    /// the player was deactivated. Whether a motion was stopped.
    pub fn deactivate(&mut self) -> bool {
        self.active = false;
        let moving = matches!(self.phase, Phase::Starting { .. } | Phase::Playing { .. });
        self.deactivated = moving;
        moving
    }

    /// Nothing offered, playing or closing: the driver may wait for an offer.
    pub fn is_idle(&self) -> bool {
        matches!(self.phase, Phase::Idle)
    }

    /// A job offered: prepared (checked against the device and the patient's profile, planned
    /// from the arm's posture), refused, or not played because another one is.
    pub fn offer(
        &mut self,
        p: &PlayerParams,
        model: &ArmModel,
        offer: Offer,
        profile: Option<&PatientProfile>,
        inputs: &Inputs,
    ) -> Vec<Effect> {
        let job = &offer.job;
        if !self.active {
            let patient = profile.map_or("", |p| p.patient_id.as_str());
            let out = outcome_base(patient, &job.exercise, job.target_id, &model.joint_names);
            let why = "the player is not active (lifecycle): activate it to play".to_string();
            let info = OfferInfo {
                origin: job.origin.clone(),
                goal: offer.goal,
                last: offer.last,
            };
            return refusal(out, &info, why);
        }
        if !self.is_idle() {
            tracing::warn!("{}: arrived during an execution: not played", job.origin);
            return match offer.goal {
                Some(_) => vec![Effect::Goal(GoalEvent::Refused(
                    "another motion was playing".into(),
                ))],
                None => vec![],
            };
        }
        let (out, prepared) = begin(
            p,
            model,
            job,
            profile,
            inputs.measured_within(PREPARE_STATE_S),
            if offer.goal.is_some() {
                Start::Goal
            } else {
                Start::Soft
            },
        );
        let info = OfferInfo {
            origin: job.origin.clone(),
            goal: offer.goal,
            last: offer.last,
        };
        let mut prepared = match prepared {
            Ok(prepared) => prepared,
            Err(why) => return refusal(out, &info, why),
        };
        if prepared.slowed_by > 1.0 {
            tracing::info!(
                "{}: too fast, slowed down by {:.2}x",
                info.origin,
                prepared.slowed_by
            );
        }
        if let Some(t) = &info.goal {
            prepared.exec.set_path_tolerance(t.path.clone());
        }
        tracing::info!(
            "{}: playing {:.2} s ({:.2} s soft start) in {:?}",
            info.origin,
            prepared.exec.duration(),
            prepared.exec.trajectory_start,
            prepared.mode
        );
        if let Some(lowered) = prepared.exec.damping.describe(&model.drive) {
            tracing::info!("{}: {lowered}", info.origin);
        }
        self.deactivated = false;
        self.phase = Phase::Starting {
            prepared: Box::new(prepared),
            out: Box::new(out),
            offer: info,
            stale_since: None,
        };
        vec![]
    }

    /// One cycle: start a prepared job, play the running one, or close the ended one.
    pub fn cycle(&mut self, model: &ArmModel, inputs: &Inputs) -> Vec<Effect> {
        let mut effects = Vec::new();
        let phase = std::mem::replace(&mut self.phase, Phase::Idle);
        self.phase = match phase {
            Phase::Idle => Phase::Idle,
            Phase::Starting {
                prepared,
                out,
                offer,
                stale_since,
            } => {
                if self.deactivated {
                    let why = "the player was deactivated (lifecycle) before the motion started";
                    return refusal(*out, &offer, why.into());
                }
                let measured = inputs.measured_within(STALE_STATE_S);
                if measured.is_none() {
                    let since = stale_since.unwrap_or(inputs.now_s);
                    if inputs.now_s - since < START_WAIT_S {
                        self.phase = Phase::Starting {
                            prepared,
                            out,
                            offer,
                            stale_since: Some(since),
                        };
                        return effects;
                    }
                    let why = format!(
                        "no /joint_states fresher than {:.0} ms for {START_WAIT_S:.1} s after the \
                         motion was prepared ({})",
                        STALE_STATE_S * 1e3,
                        inputs
                            .state_age_s
                            .map_or("none received".into(), |a| format!("the last {a:.2} s old"))
                    );
                    return refusal(*out, &offer, why);
                }
                // Preparing took time: the arm must still be where the soft start begins.
                let why = start_refusal(
                    &model.joint_names,
                    &prepared.start_q,
                    measured,
                    inputs.device.is_some(),
                );
                if let Some(why) = why {
                    return refusal(*out, &offer, why);
                }
                effects.push(Effect::Mode(ModeCommandMode::Impedance));
                if offer.goal.is_some() {
                    effects.push(Effect::Goal(GoalEvent::Started));
                }
                let Prepared { exec, final_q, .. } = *prepared;
                let run = Run::new(exec, final_q.clone(), *out);
                self.play(
                    model,
                    inputs,
                    Box::new(run),
                    inputs.now_s,
                    None,
                    final_q,
                    offer,
                    &mut effects,
                )
            }
            Phase::Playing {
                run,
                t0,
                last_cycle,
                final_q,
                offer,
            } => self.play(
                model,
                inputs,
                run,
                t0,
                Some(last_cycle),
                final_q,
                offer,
                &mut effects,
            ),
            closing @ Phase::Closing { .. } => self.close(model, inputs, closing, &mut effects),
        };
        effects
    }

    #[allow(clippy::too_many_arguments)]
    fn play(
        &mut self,
        model: &ArmModel,
        inputs: &Inputs,
        mut run: Box<Run>,
        t0: f64,
        last_cycle: Option<f64>,
        final_q: Vec<f64>,
        offer: OfferInfo,
        effects: &mut Vec<Effect>,
    ) -> Phase {
        let t = inputs.now_s - t0;
        let cycle = Cycle {
            t,
            since_last_cycle_s: last_cycle.map(|l| inputs.now_s - l),
            measured: inputs.measured,
            state_age_s: inputs.state_age_s,
            state_delay_s: inputs.state_delay_s,
            device: inputs.device,
            shutdown: inputs.shutdown,
            cancel: if inputs.cancel {
                Some(Cancel::Goal)
            } else {
                self.deactivated.then_some(Cancel::Deactivated)
            },
        };
        let ending = match run.decide(model, &cycle) {
            Decision::Send(setpoint) => {
                effects.push(Effect::Setpoint { t, setpoint });
                return Phase::Playing {
                    run,
                    t0,
                    last_cycle: inputs.now_s,
                    final_q,
                    offer,
                };
            }
            Decision::End(ending) => ending,
        };
        // The one place the arm is held.
        let held = !matches!(ending, Ending::Estop { .. });
        if held {
            effects.push(Effect::Mode(ModeCommandMode::Hold));
        }
        let out = run.finish(&ending, t + self.period_s);
        log_outcome(&offer.origin, &out, t + self.period_s);
        let confirm = (held && (offer.last || inputs.shutdown)).then_some((
            inputs.statuses,
            inputs.now_s,
            inputs.now_s,
        ));
        let settle = match (&offer.goal, &ending) {
            (Some(tol), Ending::Completed) => {
                let until = inputs.now_s + tol.settle_s();
                Some((tol.clone(), final_q, until))
            }
            _ => None,
        };
        let closing = Phase::Closing {
            reason: out.reason.clone(),
            out: Box::new(out),
            ending,
            confirm,
            settle,
            goal: offer.goal.is_some(),
        };
        self.close(model, inputs, closing, effects)
    }

    /// Waits for what must come before the outcome; the outcome once nothing is left to wait for.
    fn close(
        &mut self,
        model: &ArmModel,
        inputs: &Inputs,
        closing: Phase,
        effects: &mut Vec<Effect>,
    ) -> Phase {
        let Phase::Closing {
            out,
            ending,
            reason,
            mut confirm,
            mut settle,
            goal,
        } = closing
        else {
            return closing;
        };
        if let Some((sent, since, resent)) = confirm {
            let holding = inputs.statuses > sent
                && inputs
                    .device
                    .is_some_and(|d| d.mode == ExoStatusMode::Hold && d.requested_by == self.name);
            if holding {
                confirm = None;
            } else if inputs.now_s - since >= HOLD_CONFIRM_S {
                tracing::warn!(
                    "the device did not report holding for this node within {HOLD_CONFIRM_S} s \
                     of the request"
                );
                confirm = None;
            } else if inputs.now_s - resent >= HOLD_RESEND_S {
                effects.push(Effect::Mode(ModeCommandMode::Hold));
                confirm = Some((sent, since, inputs.now_s));
            }
        }
        let mut outside = None;
        if let Some((tol, final_q, until)) = &settle {
            outside = match inputs.measured {
                None => Some("no joint states at the end".to_string()),
                Some(m) => outside_goal(tol, &model.joint_names, final_q, &m.q, &m.qd),
            };
            if outside.is_none() || inputs.now_s >= *until {
                settle = None;
            }
        }
        if confirm.is_some() || settle.is_some() {
            return Phase::Closing {
                out,
                ending,
                reason,
                confirm,
                settle,
                goal,
            };
        }
        if goal {
            effects.push(Effect::Goal(GoalEvent::Done {
                ending,
                reason,
                outside_goal: outside,
            }));
        }
        effects.push(Effect::Outcome(*out));
        Phase::Idle
    }
}

fn refusal(mut out: ExerciseOutcome, offer: &OfferInfo, why: String) -> Vec<Effect> {
    tracing::warn!("{}: rejected, nothing moved: {why}", offer.origin);
    refuse(&mut out, &why);
    let mut effects = Vec::new();
    if offer.goal.is_some() {
        effects.push(Effect::Goal(GoalEvent::Refused(why)));
    }
    effects.push(Effect::Outcome(out));
    effects
}

fn log_outcome(origin: &str, out: &ExerciseOutcome, duration_s: f64) {
    let rms_deg: Vec<String> = out
        .rms_tracking_error
        .iter()
        .map(|e| format!("{:.2}", e.to_degrees()))
        .collect();
    tracing::info!(
        "{origin}: {} in {duration_s:.2} s; RMS tracking error [{}] deg, peak interaction torque \
         {:.2} N m: {}",
        ExerciseOutcome::result_name(out.result),
        rms_deg.join(", "),
        out.peak_interaction_torque,
        out.reason,
    );
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::{job, offer, offered, outcome, params, run, tolerances, Device, DT, NAME};

    #[test]
    fn a_job_is_played_to_its_end_then_held() {
        let (m, mut pb, mut d, e) = offered(None, false);
        assert!(
            e.is_empty() && !pb.is_idle(),
            "prepared, not started: {e:?}"
        );
        let first = pb.cycle(&m, &d.inputs());
        assert_eq!(first[0], Effect::Mode(ModeCommandMode::Impedance));
        assert!(
            matches!(first[1], Effect::Setpoint { t: 0.0, .. }),
            "{first:?}"
        );
        d.take(first, true);
        let (rest, setpoints, holds) = run(&mut pb, &mut d, true);
        let o = outcome(&rest);
        assert_eq!(
            (o.result, o.target_id, o.exercise.as_str()),
            (ExerciseOutcome::RESULT_COMPLETED, 3, "reach_target"),
            "{}",
            o.reason
        );
        // The soft start and stop around 1 s of motion, one setpoint a cycle.
        assert!((1500..6000).contains(&setpoints), "{setpoints} setpoints");
        assert_eq!((holds, d.mode), (1, ExoStatusMode::Hold));
        assert!(o.final_hand_error < 0.01, "{}", o.final_hand_error);
    }

    #[test]
    fn an_offer_during_an_execution_is_not_played() {
        let (m, mut pb, mut d, _) = offered(None, false);
        let p = params();
        let e = pb.cycle(&m, &d.inputs());
        d.take(e, true);
        assert!(pb
            .offer(&p, &m, offer(job(&m), None, false), None, &d.inputs())
            .is_empty());
        assert_eq!(
            pb.offer(
                &p,
                &m,
                offer(job(&m), Some(tolerances()), false),
                None,
                &d.inputs()
            ),
            [Effect::Goal(GoalEvent::Refused(
                "another motion was playing".into()
            ))]
        );
        // The first one plays on, unaffected.
        let (rest, _, _) = run(&mut pb, &mut d, true);
        assert_eq!(outcome(&rest).result, ExerciseOutcome::RESULT_COMPLETED);
    }

    #[test]
    fn an_arm_that_moved_while_the_job_was_prepared_is_not_moved() {
        let (m, mut pb, mut d, _) = offered(Some(tolerances()), false);
        d.m.q[1] += 0.1;
        let e = pb.cycle(&m, &d.inputs());
        assert!(pb.is_idle());
        assert!(!e
            .iter()
            .any(|e| matches!(e, Effect::Mode(_) | Effect::Setpoint { .. })));
        let o = outcome(&e);
        assert_eq!(o.result, ExerciseOutcome::RESULT_REJECTED);
        assert!(o.reason.contains("shoulder_flexion moved"), "{}", o.reason);
        assert!(matches!(&e[0], Effect::Goal(GoalEvent::Refused(why)) if *why == o.reason));
    }

    #[test]
    fn a_gap_in_the_joint_states_delays_the_start_and_a_long_one_refuses_it() {
        let (m, mut pb, mut d, _) = offered(None, false);
        fn stale(d: &Device, age: f64) -> Inputs<'_> {
            Inputs {
                state_age_s: Some(age),
                ..d.inputs()
            }
        }
        // 0.15 s old: nothing is commanded, the job waits.
        for _ in 0..100 {
            assert!(pb.cycle(&m, &stale(&d, 0.15)).is_empty());
            d.now += DT;
        }
        assert!(!pb.is_idle());
        // Fresh again, at the start posture: it starts.
        let e = pb.cycle(&m, &d.inputs());
        assert_eq!(e[0], Effect::Mode(ModeCommandMode::Impedance));
        d.take(e, true);
        let (rest, _, _) = run(&mut pb, &mut d, true);
        assert_eq!(outcome(&rest).result, ExerciseOutcome::RESULT_COMPLETED);

        let (m, mut pb, mut d, _) = offered(Some(tolerances()), false);
        let mut refused = None;
        for _ in 0..2000 {
            let e = pb.cycle(&m, &stale(&d, 0.3 + d.now));
            if !e.is_empty() {
                refused = Some((d.now, e));
                break;
            }
            d.now += DT;
        }
        let (at, e) = refused.expect("refused within 2 s");
        assert!(
            (START_WAIT_S - 2.0 * DT..START_WAIT_S + 2.0 * DT).contains(&at),
            "{at}"
        );
        assert!(!e
            .iter()
            .any(|e| matches!(e, Effect::Mode(_) | Effect::Setpoint { .. })));
        let o = outcome(&e);
        assert_eq!(o.result, ExerciseOutcome::RESULT_REJECTED);
        assert!(
            o.reason
                .contains("no /joint_states fresher than 100 ms for 1.0 s"),
            "{}",
            o.reason
        );
        assert!(matches!(&e[0], Effect::Goal(GoalEvent::Refused(why)) if *why == o.reason));
    }

    #[test]
    fn a_refused_job_says_why_and_moves_nothing() {
        let (m, mut p) = (ArmModel::from_defaults(), params());
        p.require_profile = true;
        let mut pb = Playback::new(NAME, DT);
        let d = Device::new();
        let e = pb.offer(&p, &m, offer(job(&m), None, false), None, &d.inputs());
        assert!(pb.is_idle());
        let o = outcome(&e);
        assert_eq!(
            (o.result, o.reason.as_str()),
            (
                ExerciseOutcome::RESULT_REJECTED,
                "no patient profile received yet"
            )
        );
    }

    #[test]
    fn an_estop_ends_the_job_without_a_hold_request() {
        let (m, mut pb, mut d, _) = offered(None, true);
        for _ in 0..100 {
            let e = pb.cycle(&m, &d.inputs());
            d.take(e, true);
            d.now += DT;
        }
        d.mode = ExoStatusMode::Estop;
        d.by = "operator".into();
        let (rest, _, holds) = run(&mut pb, &mut d, true);
        assert_eq!(outcome(&rest).result, ExerciseOutcome::RESULT_ESTOP);
        assert_eq!(holds, 0, "the operator releases an e-stop, not the player");
    }

    #[test]
    fn a_last_job_waits_for_the_hold_asking_again() {
        let (m, mut pb, mut d, _) = offered(None, true);
        // A device whose statuses stop: the hold is asked for every 0.2 s, for 1 s.
        for _ in 0..10_000 {
            let e = pb.cycle(&m, &d.inputs());
            let ended = e.contains(&Effect::Mode(ModeCommandMode::Hold));
            d.take(e, false);
            d.now += DT;
            if ended {
                break;
            }
        }
        let t_end = d.now;
        let (rest, _, holds) = run(&mut pb, &mut d, false);
        assert_eq!(outcome(&rest).result, ExerciseOutcome::RESULT_COMPLETED);
        assert_eq!(holds, 4, "asked again at 0.2, 0.4, 0.6 and 0.8 s");
        assert!(
            (d.now - t_end - HOLD_CONFIRM_S).abs() < 0.01,
            "{}",
            d.now - t_end
        );
        // A device that confirms: the outcome follows the next status.
        let (_, mut pb, mut d, _) = offered(None, true);
        let (rest, _, holds) = run(&mut pb, &mut d, true);
        assert_eq!(
            (outcome(&rest).result, holds),
            (ExerciseOutcome::RESULT_COMPLETED, 1)
        );
    }

    #[test]
    fn a_goal_hears_started_then_done_before_the_outcome() {
        let (_, mut pb, mut d, _) = offered(Some(tolerances()), false);
        let (rest, _, _) = run(&mut pb, &mut d, true);
        assert_eq!(rest[0], Effect::Goal(GoalEvent::Started));
        assert!(
            matches!(
                &rest[1],
                Effect::Goal(GoalEvent::Done {
                    ending: Ending::Completed,
                    outside_goal: None,
                    ..
                })
            ),
            "{rest:?}"
        );
        assert!(matches!(rest[2], Effect::Outcome(_)) && rest.len() == 3);
    }
}
