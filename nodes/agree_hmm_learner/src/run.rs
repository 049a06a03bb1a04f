//! One method on one set of demonstrations, scored: what both the node and the command do.

use crate::evaluate::{evaluate, Metrics};
use crate::input::{Demos, Excluded};
use crate::learn::{bring_to_rest, learn, sync_indices, LearnError, Learned, Method};
use crate::params::LearnParams;
use crate::trajectory::Settling;
use agree_model::ArmModel;
use std::time::Instant;

#[derive(Debug, Clone)]
pub struct Outcome {
    pub learned: Learned,
    pub metrics: Metrics,
    /// Wall time of the learning itself (not the scoring), s.
    pub computation_time_s: f64,
    /// The demonstrations as the method saw them (screened, brought to rest), their numbers in
    /// the input (1-based), the ones left out, and what each kept one got added at its ends.
    pub prepared: Demos,
    pub used: Vec<usize>,
    pub excluded: Vec<Excluded>,
    pub demo_settling: Vec<Settling>,
}

pub fn run(
    demos: &Demos,
    method: Method,
    p: &LearnParams,
    model: Option<&ArmModel>,
    progress: &mut dyn FnMut(&str),
) -> Result<Outcome, LearnError> {
    let start = Instant::now();
    p.check()?;
    demos.check_shape()?;
    // Bad repetitions are left out and listed; fewer than two left is the only error.
    let (kept, used, excluded) = demos.screen(p)?;
    let (prepared, demo_settling) = bring_to_rest(&kept, p);
    let learned = learn(&prepared, method, p, progress)?;
    let computation_time_s = start.elapsed().as_secs_f64();
    let sync = sync_indices(&demos.joint_names, p);
    // Scored against what the method was given: the end points of the prepared demonstrations.
    let learned_from = learned.learned_from(prepared.demos.len());
    let metrics = evaluate(
        &learned.trajectory,
        &prepared,
        &learned_from,
        model,
        sync.as_ref().map(|(s, e)| (s.as_slice(), *e)),
        p.onset_fraction,
    );
    Ok(Outcome {
        learned,
        metrics,
        computation_time_s,
        prepared,
        used,
        excluded,
        demo_settling,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::input::tests::reaches_with;

    #[test]
    fn a_dead_repetition_is_left_out_and_the_others_learned() {
        let set = reaches_with(|r| {
            let still = r.position[0].clone();
            r.position.iter_mut().for_each(|row| *row = still.clone());
        });
        let demos = Demos::from_demoset(&set).unwrap();
        let p = crate::config::default_learn_params();
        let o = run(&demos, Method::Hmm, &p, None, &mut |_| {}).unwrap();
        assert_eq!(o.used, [1, 2, 4, 5]);
        assert_eq!(
            o.excluded,
            [Excluded {
                demo: 3,
                reason: "does not move: every joint is constant (sensor dropout?)".into()
            }]
        );
        assert_eq!(o.prepared.demos.len(), 4);
        assert!(o.learned.trajectory.duration() > 1.0);
    }

    #[test]
    fn fewer_than_two_usable_is_an_error_listing_every_reason() {
        let mut set = reaches_with(|r| r.position[20][0] = f64::NAN);
        set.repetitions.truncate(3);
        set.repetitions[0].time[5] = 0.02;
        let demos = Demos::from_demoset(&set).unwrap();
        let e = run(
            &demos,
            Method::Hmm,
            &crate::config::default_learn_params(),
            None,
            &mut |_| {},
        );
        assert_eq!(
            e.unwrap_err().to_string(),
            "only 1 of 3 demonstrations can be learned from, 2 are needed: \
             demonstration 1: sample times go backwards at sample 5 (0.02 s after 0.04 s); \
             demonstration 3: joint shoulder_abduction is NaN at sample 20 (0.20 s)"
        );
    }
}
