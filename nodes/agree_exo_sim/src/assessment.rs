//! The virtual patient's part in an active assessment: in transparent mode, for each joint and
//! each direction, a few repetitions as far as they comfortably can, then a few as fast as they
//! comfortably can, from the rest posture and back. The patient intends a minimum-jerk movement
//! and their own muscles (a spring-damper with a torque limit, worn down by fatigue) follow it
//! against the arm, the device's residual friction and their own resistance and spasticity.
//!
//! How far "comfortably" is: the comfortable edge of the day (`patient.comfortable_*_deg`, as
//! [`crate::patient::on_session`] gives it), missed by a seeded amount per repetition
//! (`reach_std_deg`). The plan is made once from a seeded RNG, like a demonstration.

use crate::config::{AssessmentParams, PatientParams};
use crate::sim::SimEvent;
use agree_data::assess::{Effort, End};
use agree_data::prompted::{effort_name, end_name, prompt_text};
use agree_model::spline::Quintic;
use agree_model::DOF;
use agree_msgs::agree_msgs::msg::AssessmentPrompt;
use agree_msgs::builtin_interfaces::msg::Time;
use agree_msgs::std_msgs::msg::Header;
use rand::rngs::StdRng;
use rand_distr::{Distribution, Normal};

/// One prompted repetition: joint `joint` from the rest posture to `goal` (rad) and back.
#[derive(Debug, Clone, PartialEq)]
pub struct PlannedTrial {
    pub joint: usize,
    pub toward: End,
    pub effort: Effort,
    /// s from the assessment's start: the prompt, and the end of the return.
    pub start: f64,
    pub end: f64,
    pub goal: f64,
    move_s: f64,
    hold_s: f64,
}

impl PlannedTrial {
    /// The intended angle of the moving joint and its rate at `t` (s from the assessment's start).
    fn intent(&self, rest: f64, t: f64) -> (f64, f64) {
        let d = self.goal - rest;
        let tau = t - self.start;
        let (s, sign) = if tau < self.move_s {
            (tau / self.move_s, 1.0)
        } else if tau < self.move_s + self.hold_s {
            (1.0, 0.0)
        } else {
            (1.0 - (tau - self.move_s - self.hold_s) / self.move_s, -1.0)
        };
        let [p, v, _] = Quintic::min_jerk().at(s.clamp(0.0, 1.0));
        (rest + d * p, sign * d * v / self.move_s)
    }
}

/// The whole protocol as the virtual patient will perform it.
#[derive(Debug, Clone, PartialEq)]
pub struct AssessmentPlan {
    pub trials: Vec<PlannedTrial>,
    pub rest: [f64; DOF],
    pub duration: f64,
}

impl AssessmentPlan {
    /// The protocol for the patient of the day `today`, from `rest` (rad).
    pub fn plan(
        p: &AssessmentParams,
        today: &PatientParams,
        rest: &[f64; DOF],
        rng: &mut StdRng,
    ) -> AssessmentPlan {
        let miss = Normal::new(0.0, p.reach_std_deg.to_radians()).expect("std checked >= 0");
        let mut trials = Vec::new();
        let mut t = p.rest_s;
        for joint in 0..DOF {
            for toward in [End::Max, End::Min] {
                let edge = match toward {
                    End::Max => today.comfortable_max_deg[joint],
                    End::Min => today.comfortable_min_deg[joint],
                }
                .to_radians();
                for effort in [Effort::Far, Effort::Fast] {
                    for _ in 0..p.repetitions {
                        let (goal, move_s, hold_s) = match effort {
                            Effort::Far => (edge + miss.sample(rng), p.far_move_s, p.hold_s),
                            Effort::Fast => (
                                rest[joint] + p.fast_share * (edge - rest[joint]),
                                p.fast_move_s,
                                0.0,
                            ),
                        };
                        let end = t + 2.0 * move_s + hold_s;
                        trials.push(PlannedTrial {
                            joint,
                            toward,
                            effort,
                            start: t,
                            end,
                            goal,
                            move_s,
                            hold_s,
                        });
                        t = end + p.rest_s;
                    }
                }
            }
        }
        AssessmentPlan {
            trials,
            rest: *rest,
            duration: t,
        }
    }

    /// The trial under way at `t` (s from the start), if any.
    pub fn trial_at(&self, t: f64) -> Option<usize> {
        self.trials.iter().position(|x| x.start <= t && t < x.end)
    }

    /// The posture the patient intends at `t` and its rate: the rest posture between trials.
    pub fn intent(&self, t: f64) -> ([f64; DOF], [f64; DOF]) {
        let mut q = self.rest;
        let mut qd = [0.0; DOF];
        if let Some(i) = self.trial_at(t) {
            let trial = &self.trials[i];
            let j = trial.joint;
            (q[j], qd[j]) = trial.intent(self.rest[j], t);
        }
        (q, qd)
    }
}

/// The prompt the patient is shown for `event` of `plan`, stamped `stamp` (the clock of the
/// joint states); `None` for an event that is not a prompt.
pub fn prompt(
    event: &SimEvent,
    plan: &AssessmentPlan,
    joint_names: &[String],
    stamp: Time,
    frame_id: &str,
) -> Option<AssessmentPrompt> {
    let count = plan.trials.len() as u32;
    let of_trial = |i: usize, kind: u8| {
        let t = plan.trials.get(i)?;
        let name = joint_names.get(t.joint)?.clone();
        Some(AssessmentPrompt {
            event: kind,
            trial: i as u32,
            joint_name: name.clone(),
            toward: end_name(t.toward).into(),
            effort: effort_name(t.effort).into(),
            text: if kind == AssessmentPrompt::START {
                prompt_text(&name, t.toward, t.effort)
            } else {
                "rest".into()
            },
            ..Default::default()
        })
    };
    let mut m = match event {
        SimEvent::TrialStarted(i) => of_trial(*i, AssessmentPrompt::START)?,
        SimEvent::TrialEnded(i) => of_trial(*i, AssessmentPrompt::END)?,
        SimEvent::AssessmentFinished => AssessmentPrompt {
            event: AssessmentPrompt::FINISHED,
            trial: count,
            text: "the assessment is complete: thank you".into(),
            ..Default::default()
        },
        SimEvent::AssessmentAbandoned { trial, device } => AssessmentPrompt {
            event: AssessmentPrompt::ABANDONED,
            trial: trial.map_or(0, |i| i as u32),
            text: if device.is_empty() {
                "the device left transparent mode: the patient stopped".into()
            } else {
                format!("the device left transparent mode ({device}): the patient stopped")
            },
            ..Default::default()
        },
        _ => return None,
    };
    m.trial_count = count;
    m.header = Header {
        stamp,
        frame_id: frame_id.to_string(),
    };
    Some(m)
}

#[cfg(test)]
mod tests {
    use crate::config::{ExoSimParams, NODE_INFO};
    use crate::headless::{collect_assessment, reachable_range, simulate_assessment};
    use agree_data::assess::{assess, Effort, End};
    use agree_model::{ArmModel, DOF};

    /// The default virtual patient, one 8 deg narrower and one 8 deg wider at every edge (kept
    /// 2 deg inside the device's software limits, which would stop the arm first).
    fn patients() -> Vec<(&'static str, ExoSimParams)> {
        let base = NODE_INFO.resolve::<ExoSimParams>(["t"]).unwrap().params;
        let l = &base.model.limits;
        let mut out = vec![("default", base.clone())];
        for (name, by) in [("narrower", -8.0), ("wider", 8.0)] {
            let mut p = base.clone();
            for j in 0..DOF {
                let pa = &mut p.patient;
                pa.comfortable_min_deg[j] =
                    (pa.comfortable_min_deg[j] - by).max(l.min_deg[j] + 2.0);
                pa.comfortable_max_deg[j] =
                    (pa.comfortable_max_deg[j] + by).min(l.max_deg[j] - 2.0);
            }
            out.push((name, p));
        }
        out
    }

    #[test]
    fn the_assessment_measures_what_the_virtual_patient_reaches() {
        // Each patient's two simulations of the protocol on a thread of its own.
        std::thread::scope(|s| {
            let runs: Vec<_> = patients()
                .into_iter()
                .map(|(name, p)| s.spawn(move || measures_what_it_reaches(name, &p)))
                .collect();
            for r in runs {
                if let Err(panic) = r.join() {
                    std::panic::resume_unwind(panic);
                }
            }
        });
    }

    fn measures_what_it_reaches(name: &str, p: &ExoSimParams) {
        let model = ArmModel::new(&p.model, &p.human).unwrap();
        // Measured as a recorder does: the trials cut out of the joint states by the prompts
        // (a protocol that did not finish would be among the gaps).
        let collected = collect_assessment(p).unwrap();
        assert!(collected.gaps.is_empty(), "{:?}", collected.gaps);
        let trials = DOF * 2 * 2 * p.patient.assessment.repetitions;
        assert_eq!(collected.trials.len(), trials);
        let a = assess(&collected.trials, &p.model.joint_names, &|q, qd| {
            model.hand_speed(q, qd)
        });
        // The same run (same seed) in the arm's true state, for V_m's reference.
        let run = simulate_assessment(p).unwrap();
        assert_eq!(run.trials.len(), trials);
        assert!(a.gaps.is_empty(), "{name}: {:?}", a.gaps);
        let reference = reachable_range(p).unwrap();
        for j in 0..DOF {
            for end in [End::Min, End::Max] {
                let measured = a.edge(j, end).unwrap().value.to_degrees();
                let reached = reference[j][end as usize].to_degrees();
                println!(
                    "{name}: joint {j} {end:?}: measured {measured:.2}, reaches {reached:.2} deg"
                );
                assert!(
                    (measured - reached).abs() < 3.0,
                    "{name}: joint {j} {end:?}: measured {measured:.2}, reaches {reached:.2} deg"
                );
            }
        }
        // V_m in the arm's true state: per movement the median fast peak, the fastest.
        let mut vm: f64 = 0.0;
        for j in 0..DOF {
            for end in [End::Min, End::Max] {
                let mut peaks: Vec<f64> = run
                    .trials
                    .iter()
                    .zip(&run.true_peak_hand_speed)
                    .filter(|(t, _)| t.joint == j && t.toward == end && t.effort == Effort::Fast)
                    .map(|(_, v)| *v)
                    .collect();
                peaks.sort_by(f64::total_cmp);
                vm = vm.max(peaks[peaks.len() / 2]);
            }
        }
        let s = a.speed.unwrap();
        println!("{name}: V_m measured {:.4} m/s, true {vm:.4} m/s", s.peak);
        assert!(
            (s.peak - vm).abs() < 0.1 * vm,
            "{name}: V_m {} against {vm}",
            s.peak
        );
    }

    #[test]
    fn leaving_transparent_mode_abandons_the_assessment_and_its_prompt_says_why() {
        use crate::sim::{SimEvent, Simulation};
        use agree_msgs::agree_msgs::msg::{AssessmentPrompt, ModeCommandMode};
        let p = NODE_INFO.resolve::<ExoSimParams>(["t"]).unwrap().params;
        let mut sim = Simulation::new(&p).unwrap();
        let q = sim.plant.q;
        sim.device
            .request_mode(ModeCommandMode::Transparent, "test", &q, 0.0)
            .unwrap();
        let plan = sim.start_assessment().unwrap().clone();
        let mut events = Vec::new();
        for k in 0..3000 {
            sim.step();
            if k == 2000 {
                let (q, t) = (sim.plant.q, sim.time());
                sim.device
                    .request_mode(ModeCommandMode::Hold, "operator", &q, t)
                    .unwrap();
            }
            events.extend(sim.take_events());
        }
        assert!(!sim.assessing());
        let abandoned = events
            .iter()
            .find(|e| matches!(e, SimEvent::AssessmentAbandoned { .. }))
            .expect("abandoned");
        let names = &p.model.joint_names;
        let m = super::prompt(abandoned, &plan, names, Default::default(), "").unwrap();
        assert_eq!(
            (m.event, m.trial, m.trial_count),
            (AssessmentPrompt::ABANDONED, 0, 48)
        );
        assert!(
            m.text.starts_with("the device left transparent mode"),
            "{}",
            m.text
        );
    }
}
