//! One method on one set of demonstrations, scored: what both the node and the command do.

use crate::evaluate::{evaluate, Metrics};
use crate::input::{Demos, Excluded, InputError};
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
    demos.validate(p.subintervals)?;
    let (kept, used, excluded) = demos.screen(
        p.min_duration_ratio,
        p.max_duration_ratio,
        p.max_posture_deviation_deg.to_radians(),
    );
    if kept.demos.len() < 2 {
        let reasons: Vec<String> = excluded
            .iter()
            .map(|e| format!("demonstration {}: {}", e.demo, e.reason))
            .collect();
        return Err(InputError::Screened(reasons.join("; ")).into());
    }
    let (prepared, demo_settling) = bring_to_rest(&kept, p);
    let learned = learn(&prepared, method, p, progress)?;
    let computation_time_s = start.elapsed().as_secs_f64();
    let sync = sync_indices(&demos.joint_names, p);
    // Scored against what the method was given: the end points of the prepared demonstrations.
    let metrics = evaluate(
        &learned.trajectory,
        &prepared,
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
