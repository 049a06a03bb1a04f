//! Random plausible patient profiles, for the scheduler's property test and the
//! `bench-profiles` command: every joint's range from narrow to wide and asymmetric (each end
//! drawn on its own) inside the device's software limits, V_m from 0.2 to 1.8 m/s, and the
//! limiting and start postures inside the range. The intervals are chosen here (assumed, not
//! measured): they span the case study (seed 000), the course's measured patients and a
//! stiffer or a more mobile arm.

use crate::config::SchedulerParams;
use crate::env::ReachEnv;
use crate::lattice::Ladder;
use crate::plan::plan_ladder;
use crate::profile::Profile;
use crate::train::{train_reachable, Attempt};
use agree_model::ArmModel;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

/// Per joint (the device's order): the interval of each range end, deg, and where in the range
/// (0 = min, 1 = max) the limiting and the start posture lie.
struct JointSpread {
    min_deg: (f64, f64),
    max_deg: (f64, f64),
    limiting_at: (f64, f64),
    start_at: (f64, f64),
}

const SPREAD: [JointSpread; 4] = [
    // Shoulder abduction: negative raises the arm sideways; the lattice sits low in the raise.
    JointSpread {
        min_deg: (-97.0, -35.0),
        max_deg: (-8.0, 7.0),
        limiting_at: (0.55, 0.9),
        start_at: (0.6, 0.95),
    },
    // Shoulder flexion: negative raises the arm forward; the lattice high in the raise.
    JointSpread {
        min_deg: (-97.0, -40.0),
        max_deg: (-10.0, 7.0),
        limiting_at: (0.1, 0.45),
        start_at: (0.5, 0.95),
    },
    // Shoulder rotation: internal (negative) and external, both sides.
    JointSpread {
        min_deg: (-72.0, -12.0),
        max_deg: (2.0, 42.0),
        limiting_at: (0.3, 0.7),
        start_at: (0.2, 0.8),
    },
    // Elbow flexion.
    JointSpread {
        min_deg: (3.0, 30.0),
        max_deg: (60.0, 125.0),
        limiting_at: (0.55, 0.9),
        start_at: (0.1, 0.9),
    },
];

/// Slowest and fastest V_m drawn, m/s.
pub const HAND_SPEED: (f64, f64) = (0.2, 1.8);
/// V_a: seed 000's healthy average, not the patient's.
const HEALTHY_HAND_SPEED: f64 = 0.6;

/// Profile `index` of the series drawn from `seed`: the same pair gives the same profile.
pub fn profile(model: &ArmModel, seed: u64, index: u64) -> Profile {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(index);
    let mut draw = |(a, b): (f64, f64)| rng.random_range(a..=b);
    let (mut min, mut max, mut limiting, mut start) = (vec![], vec![], vec![], vec![]);
    for j in &SPREAD {
        let (lo, hi) = (draw(j.min_deg).to_radians(), draw(j.max_deg).to_radians());
        let at = |u: f64| lo + u * (hi - lo);
        limiting.push(at(draw(j.limiting_at)));
        start.push(at(draw(j.start_at)));
        min.push(lo);
        max.push(hi);
    }
    Profile {
        patient_id: format!("plausible_{seed}_{index}"),
        joint_names: model.joint_names.clone(),
        min,
        max,
        limiting_posture: limiting,
        start_posture: start,
        max_hand_speed: draw(HAND_SPEED),
        healthy_hand_speed: HEALTHY_HAND_SPEED,
        limb_length: model.limb_length(),
    }
}

/// What training did for one profile, checked as the scheduler plans: every target of the
/// ladder planned with the trained policy.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Outcome {
    pub patient_id: String,
    pub max_hand_speed: f64,
    pub targets: usize,
    pub reachable: usize,
    /// Reachable targets whose plan passed every check.
    pub planned: usize,
    pub attempts: Vec<Attempt>,
    /// Each reachable target left unplanned, and each unreachable one, with the reason.
    pub misses: Vec<String>,
    pub unreachable: Vec<String>,
}

impl Outcome {
    /// Every reachable target planned.
    pub fn complete(&self) -> bool {
        self.planned == self.reachable
    }

    /// Episodes over every training.
    pub fn episodes(&self) -> usize {
        self.attempts.iter().map(|a| a.episodes).sum()
    }
}

/// One line: speed, targets, what was planned, the trainings.
impl std::fmt::Display for Outcome {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{}: V_m {:.2} m/s, {}/{} reachable planned ({} targets), {} training(s), {} episodes",
            self.patient_id,
            self.max_hand_speed,
            self.planned,
            self.reachable,
            self.targets,
            self.attempts.len(),
            self.episodes()
        )
    }
}

/// Trains a policy for `profile` (cut to the device, as the scheduler does) with `p`'s
/// parameters and plans its whole ladder with it.
pub fn train_and_plan(p: &SchedulerParams, model: &ArmModel, profile: &Profile) -> Outcome {
    let (profile, _) = profile
        .within_device(&model.limits)
        .expect("plausible profiles lie inside the device");
    let ladder = Ladder::build(model, &profile, &p.lattice);
    let training = train_reachable(model, &profile, &ladder, &p.env, &p.train, None, |_, _| {});
    let env = ReachEnv {
        model,
        profile: &profile,
        params: &p.env,
        gamma: p.train.agent.gamma,
    };
    let unreachable: Vec<u32> = training.unreachable.iter().map(|u| u.id).collect();
    let (mut planned, mut misses) = (0, Vec::new());
    for (t, r) in ladder
        .targets
        .iter()
        .zip(plan_ladder(&env, &training.trained.actor, &ladder))
    {
        match r {
            Ok(_) if !unreachable.contains(&t.id) => planned += 1,
            Ok(_) => {}
            Err(e) if !unreachable.contains(&t.id) => misses.push(e.to_string()),
            Err(_) => {}
        }
    }
    Outcome {
        patient_id: profile.patient_id.clone(),
        max_hand_speed: profile.max_hand_speed,
        targets: ladder.targets.len(),
        reachable: ladder.targets.len() - unreachable.len(),
        planned,
        attempts: training.attempts,
        misses,
        unreachable: training.unreachable.iter().map(|u| u.to_string()).collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::{model, params};

    /// The property: whatever the plausible profile, every reachable target gets a plan that
    /// passes every check. Three here, trained side by side (5-25 s of training each in the
    /// test build); `agree_rl_scheduler bench-profiles N` runs the same over hundreds.
    #[test]
    fn every_reachable_target_of_a_plausible_profile_is_planned() {
        let (m, p) = (model(), params());
        // The series' first profile and the two ends of V_m.
        let mut profiles: Vec<Profile> = vec![profile(&m, 1, 0)];
        for (k, v_m) in [(3, HAND_SPEED.0), (4, HAND_SPEED.1)] {
            profiles.push(Profile {
                max_hand_speed: v_m,
                ..profile(&m, 1, k)
            });
        }
        let outcomes: Vec<_> = std::thread::scope(|s| {
            let runs: Vec<_> = profiles
                .iter()
                .map(|profile| s.spawn(|| train_and_plan(&p, &m, profile)))
                .collect();
            runs.into_iter()
                .map(|r| r.join().expect("trains"))
                .collect()
        });
        for o in outcomes {
            assert!(o.targets > 0, "{}: an empty ladder", o.patient_id);
            assert!(o.complete(), "{o}: {:?}; {:?}", o.misses, o.attempts);
            // Unreachable targets carry a reason; a reference plan's failure is not a miss.
            assert!(o.unreachable.iter().all(|u| u.contains("unreachable")));
            eprintln!("{o}");
        }
    }

    #[test]
    fn the_profiles_are_valid_inside_the_device_and_varied() {
        let m = model();
        let profiles: Vec<Profile> = (0..500).map(|i| profile(&m, 7, i)).collect();
        for p in &profiles {
            let (inside, cut) = p.within_device(&m.limits).unwrap();
            assert!(cut.is_empty(), "{cut:?}");
            assert_eq!(&inside, p);
        }
        assert_eq!(profile(&m, 7, 3), profiles[3]);
        assert_ne!(profile(&m, 8, 3), profiles[3]);
        // Narrow and wide, slow and fast: the spread reaches both ends.
        let width = |p: &Profile, j: usize| (p.max[j] - p.min[j]).to_degrees();
        let widths: Vec<f64> = profiles.iter().map(|p| width(p, 1)).collect();
        let (narrow, wide) = widths
            .iter()
            .fold((f64::MAX, 0.0f64), |(a, b), w| (a.min(*w), b.max(*w)));
        assert!(narrow < 45.0 && wide > 95.0, "{narrow} {wide}");
        let speeds: Vec<f64> = profiles.iter().map(|p| p.max_hand_speed).collect();
        assert!(speeds.iter().any(|v| *v < 0.3) && speeds.iter().any(|v| *v > 1.7));
    }
}
