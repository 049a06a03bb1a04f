//! Training (seed 000 Algorithm 1): episodes from the start posture to the ladder's targets, one
//! agent update per step, a greedy evaluation over every target now and then; the best evaluated
//! policy is the result.

use crate::agent::{Agent, AgentParams, Algo, Noise, Replay};
use crate::env::{EnvParams, EnvState, ReachEnv, ACTION_DIM, STATE_DIM};
use crate::kin;
use crate::lattice::Ladder;
use crate::nn::Mlp;
use crate::profile::Profile;
use crate::reach::Unreachable;
use agree_model::ArmModel;
use nalgebra::Vector3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrainParams {
    pub algo: Algo,
    pub seed: u64,
    /// Most episodes to run.
    pub episodes: usize,
    /// Steps before learning starts.
    pub warmup_steps: usize,
    /// The first episodes are driven by a noisy proportional reach instead of the actor, so the
    /// replay buffer holds arrivals from the start (random actions almost never stop on a
    /// target, and the critic would never see what arriving is worth).
    pub guided_episodes: usize,
    /// Noise sigma of the guided episodes, action units.
    pub guide_noise: f64,
    /// Greedy evaluation over all targets every this many episodes.
    pub eval_every: usize,
    /// Stop once an evaluation reaches every target.
    pub stop_when_all_reached: bool,
    /// Share of episodes whose target is moved off the lattice point by up to half a step
    /// (so the policy is not tied to the exact points).
    pub jitter_share: f64,
    /// m/s. The noise sigmas (`guide_noise`, `agent.exploration_sigma`, `agent.target_noise`
    /// and its clip) are in action units, and a hand component's unit is the patient's speed
    /// cap (`env.speed_fraction` x V_m): for a cap above this speed they are scaled by
    /// speed / cap, so that in m/s the noise stays what it is at this cap. Unscaled, a fast
    /// patient's noise drowned the capture speed and training never saw an arrival.
    pub noise_reference_speed: f64,
    /// Trainings at most, each from another seed (`seed`, `seed` + 1, ...), until one plans
    /// every reachable target; the best is kept.
    pub attempts: usize,
    pub agent: AgentParams,
}

/// One row of the learning curve.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EpisodeLog {
    pub episode: usize,
    pub steps: usize,
    /// Sum of Eq. 9 over the episode (without the absorbing value).
    pub reward: f64,
    pub final_distance: f64,
    pub reached: bool,
    /// Share of the ladder's targets the greedy policy plans safely, when evaluated after this
    /// episode.
    pub eval_reached: Option<f64>,
    pub critic_loss: f64,
}

/// A greedy evaluation over the ladder.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Evaluation {
    pub reached: usize,
    pub targets: usize,
    pub mean_final_distance: f64,
}

impl Evaluation {
    fn better_than(&self, other: &Evaluation) -> bool {
        (self.reached, -self.mean_final_distance) > (other.reached, -other.mean_final_distance)
    }
}

/// Where a training may start: an earlier one's actor and critics.
#[derive(Debug, Clone, PartialEq)]
pub struct Warm {
    pub actor: Mlp,
    pub critics: Vec<Mlp>,
}

pub struct Trained {
    pub algo: Algo,
    pub actor: Mlp,
    /// The critics as they were when `actor` was evaluated best.
    pub critics: Vec<Mlp>,
    pub curve: Vec<EpisodeLog>,
    pub best: Evaluation,
    pub best_episode: usize,
    pub episodes_run: usize,
    pub steps_run: usize,
}

/// `init`, when given, is where the actor and critics start (the patient's earlier training),
/// else they start untrained; either way the result is the best greedy evaluation's.
pub fn train(
    model: &ArmModel,
    profile: &Profile,
    ladder: &Ladder,
    env_params: &EnvParams,
    params: &TrainParams,
    init: Option<&Warm>,
    mut on_episode: impl FnMut(&EpisodeLog),
) -> Trained {
    let algo = params.algo;
    let env = ReachEnv {
        model,
        profile,
        params: env_params,
        gamma: params.agent.gamma,
    };
    let mut rng = ChaCha8Rng::seed_from_u64(params.seed);
    let mut agent = Agent::new(algo, &params.agent, STATE_DIM, ACTION_DIM, &mut rng);
    if let Some(w) = init {
        agent.start_from(&w.actor, &w.critics);
    }
    let noise_scale = noise_scale(&env, params);
    agent.set_noise_scale(&noise_scale);
    let mut replay = Replay::new(STATE_DIM, ACTION_DIM, params.agent.buffer);
    let mut noise = Noise::new(algo, &params.agent, &noise_scale);
    let mut curve = Vec::with_capacity(params.episodes);
    let mut best = Evaluation {
        reached: 0,
        targets: ladder.targets.len(),
        mean_final_distance: f64::INFINITY,
    };
    let (mut best_actor, mut best_episode) = (agent.actor.clone(), 0);
    let mut best_critics = agent.critics().to_vec();
    let mut steps_run = 0;
    let mut episodes_run = 0;
    let jitter = env_params.start_jitter_deg.to_radians();
    // No target, no episode: the untrained actor is returned as it is.
    let episodes = if ladder.targets.is_empty() {
        0
    } else {
        params.episodes
    };
    for episode in 1..=episodes {
        episodes_run = episode;
        let target = pick_target(model, profile, ladder, params.jitter_share, &mut rng);
        let mut start: Vec<f64> = profile
            .start_posture
            .iter()
            .map(|q| q + rng.random_range(-jitter..=jitter))
            .collect();
        kin::clamp(profile, &mut start, 0.0);
        let mut s = env.reset(&start, target);
        noise.reset();
        let (mut total, mut loss_sum, mut updates) = (0.0, 0.0, 0);
        let reached;
        loop {
            let obs = env.observe(&s);
            let a: Vec<f64> = if episode <= params.guided_episodes {
                guide(&env, &s)
                    .iter()
                    .zip(&noise_scale)
                    .map(|(x, scale)| {
                        let e: f64 = rng.sample(StandardNormal);
                        (x + params.guide_noise * scale * e).clamp(-1.0, 1.0)
                    })
                    .collect()
            } else if steps_run < params.warmup_steps {
                (0..ACTION_DIM)
                    .map(|_| rng.random_range(-1.0..1.0))
                    .collect()
            } else {
                let n = noise.sample(&mut rng);
                agent
                    .act(&obs)
                    .iter()
                    .zip(n)
                    .map(|(x, e)| (x + e).clamp(-1.0, 1.0))
                    .collect()
            };
            let step = env.step(&mut s, &a);
            steps_run += 1;
            total += step.reward.total;
            replay.push(
                &obs,
                &a,
                step.learning_reward,
                &env.observe(&s),
                step.captured,
            );
            if steps_run >= params.warmup_steps && replay.len() >= params.agent.batch {
                let b = replay.sample(params.agent.batch, &mut rng);
                loss_sum += agent.update(&b, &mut rng).critic_loss;
                updates += 1;
            }
            if step.captured || step.truncated {
                reached = step.captured;
                break;
            }
        }
        let mut log = EpisodeLog {
            episode,
            steps: s.steps,
            reward: total,
            final_distance: (s.target - s.hand).norm(),
            reached,
            eval_reached: None,
            critic_loss: if updates > 0 {
                loss_sum / updates as f64
            } else {
                0.0
            },
        };
        let mut done = false;
        if steps_run >= params.warmup_steps
            && (episode.is_multiple_of(params.eval_every.max(1)) || episode == params.episodes)
        {
            let e = evaluate(&env, &agent.actor, ladder);
            log.eval_reached = Some(e.reached as f64 / e.targets as f64);
            if e.better_than(&best) {
                best = e;
                best_actor = agent.actor.clone();
                best_critics = agent.critics().to_vec();
                best_episode = episode;
            }
            done = params.stop_when_all_reached && e.reached == e.targets;
        }
        on_episode(&log);
        curve.push(log);
        if done {
            break;
        }
    }
    Trained {
        algo,
        actor: best_actor,
        critics: best_critics,
        curve,
        best,
        best_episode,
        episodes_run,
        steps_run,
    }
}

/// One training of [`train_reachable`]: its seed and how far it got.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Attempt {
    pub seed: u64,
    pub episodes: usize,
    pub steps: usize,
    pub best: Evaluation,
}

/// What [`train_reachable`] gives: the best training's policy, every attempt, and the targets
/// that no plan can reach whatever the policy (left out of training and of the ladder, each
/// with its reason).
pub struct Training {
    pub trained: Trained,
    /// The seed of the kept training.
    pub seed: u64,
    pub attempts: Vec<Attempt>,
    pub unreachable: Vec<Unreachable>,
}

impl Training {
    /// Whether the kept policy plans every reachable target.
    pub fn complete(&self) -> bool {
        self.trained.best.reached == self.trained.best.targets
    }

    /// Episodes over every attempt.
    pub fn episodes(&self) -> usize {
        self.attempts.iter().map(|a| a.episodes).sum()
    }
}

/// Trains for the ladder's reachable targets ([`crate::reach`]) until a policy plans every one
/// of them: a training that misses one (its greedy evaluation says so) is followed by another
/// from the next seed, up to `params.attempts`; the best is kept. The first starts from `init`
/// when given. `on_episode` gets the attempt (from 0) with each episode.
pub fn train_reachable(
    model: &ArmModel,
    profile: &Profile,
    ladder: &Ladder,
    env_params: &EnvParams,
    params: &TrainParams,
    init: Option<&Warm>,
    mut on_episode: impl FnMut(usize, &EpisodeLog),
) -> Training {
    let env = ReachEnv {
        model,
        profile,
        params: env_params,
        gamma: params.agent.gamma,
    };
    let (reachable, unreachable) = crate::reach::split(&env, ladder);
    let mut attempts = Vec::new();
    let mut kept: Option<(Trained, u64)> = None;
    for k in 0..params.attempts.max(1) {
        let seed = params.seed.wrapping_add(k as u64);
        let this = TrainParams {
            seed,
            ..params.clone()
        };
        // Only the first training starts from `init`: should it miss a target, the others
        // start afresh, so a warm start never leaves a patient worse off than none.
        let start = if k == 0 { init } else { None };
        let trained = train(model, profile, &reachable, env_params, &this, start, |e| {
            on_episode(k, e)
        });
        attempts.push(Attempt {
            seed,
            episodes: trained.episodes_run,
            steps: trained.steps_run,
            best: trained.best,
        });
        let better = kept
            .as_ref()
            .is_none_or(|(t, _)| trained.best.better_than(&t.best));
        if better {
            kept = Some((trained, seed));
        }
        let (best, _) = kept.as_ref().expect("one attempt ran");
        if best.best.reached == best.best.targets {
            break;
        }
    }
    let (trained, seed) = kept.expect("one attempt ran");
    Training {
        trained,
        seed,
        attempts,
        unreachable,
    }
}

/// Each action component's share of the noise sigmas: the hand components' shrinks for a speed
/// cap above `noise_reference_speed` (see [`TrainParams`]); the swivel's unit does not depend on
/// the patient.
fn noise_scale(env: &ReachEnv, params: &TrainParams) -> [f64; ACTION_DIM] {
    let cap = env.hand_speed_cap();
    let hand = if cap > params.noise_reference_speed {
        params.noise_reference_speed / cap
    } else {
        1.0
    };
    [hand, hand, hand, 1.0]
}

/// The guide: ask for a hand velocity proportional to the error, slow enough near the target
/// to stop within the acceleration limit; no swivel.
fn guide(env: &ReachEnv, s: &EnvState) -> [f64; ACTION_DIM] {
    let e = s.target - s.hand;
    let v_cap = env.hand_speed_cap();
    // Speed that can still brake to rest over the remaining distance.
    let v = (2.0 * env.params.max_hand_accel * 0.7 * e.norm())
        .sqrt()
        .min(v_cap);
    let dir = if e.norm() > 1e-9 { e / e.norm() } else { e };
    let a = dir * (v / v_cap);
    [a.x, a.y, a.z, 0.0]
}

/// A lattice target, or with probability `jitter_share` a reachable point near one.
fn pick_target(
    model: &ArmModel,
    profile: &Profile,
    ladder: &Ladder,
    jitter_share: f64,
    rng: &mut impl Rng,
) -> Vector3<f64> {
    let t = &ladder.targets[rng.random_range(0..ladder.targets.len())];
    let p = Vector3::from(t.position);
    if rng.random::<f64>() >= jitter_share {
        return p;
    }
    let step = 0.5 * ladder.step;
    let offset =
        Vector3::from_fn(|_, _| step * rng.sample::<f64, _>(StandardNormal).clamp(-1.0, 1.0));
    let q = kin::inverse(model, profile, &(p + offset), &t.posture, 0.02, 1e-4);
    if q.is_some() {
        p + offset
    } else {
        p
    }
}

/// Greedy plans from the start posture to every target: a target counts when its plan passes
/// every check (reached, within the limits, under V_m, at rest), so the best policy is the one
/// that can be offered for the most targets. Ties go to the closer arrivals.
pub fn evaluate(env: &ReachEnv, actor: &Mlp, ladder: &Ladder) -> Evaluation {
    let plans = crate::plan::plan_ladder(env, actor, ladder);
    let ok: Vec<f64> = plans
        .iter()
        .flatten()
        .map(|p| p.checks.policy_final_error)
        .collect();
    Evaluation {
        reached: ok.len(),
        targets: ladder.targets.len(),
        // Unplanned targets count as 1 m away.
        mean_final_distance: (ok.iter().sum::<f64>() + (plans.len() - ok.len()) as f64)
            / plans.len().max(1) as f64,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::{case_study, model, params};

    fn short(seed: u64, algo: Algo) -> Trained {
        let (m, p, mut sp) = (model(), case_study(), params());
        sp.train.episodes = 60;
        sp.train.seed = seed;
        sp.train.algo = algo;
        let ladder = Ladder::build(&m, &p, &sp.lattice);
        train(&m, &p, &ladder, &sp.env, &sp.train, None, |_| {})
    }

    #[test]
    fn the_same_seed_gives_the_same_policy() {
        for algo in [Algo::Td3, Algo::Ddpg] {
            let (a, b, c) = (short(4, algo), short(4, algo), short(5, algo));
            assert_eq!(a.actor.parameters(), b.actor.parameters(), "{algo}");
            assert_eq!(a.curve, b.curve);
            assert_ne!(a.actor.parameters(), c.actor.parameters(), "{algo}");
            assert_eq!(a.curve.len(), 60);
        }
    }

    /// A ladder without targets trains nothing: the untrained actor, no episode, no step.
    #[test]
    fn an_empty_ladder_runs_no_episode() {
        let (m, p, mut sp) = (model(), case_study(), params());
        sp.train.episodes = 5;
        let mut ladder = Ladder::build(&m, &p, &sp.lattice);
        ladder.targets.clear();
        let mut logged = 0;
        let t = train(&m, &p, &ladder, &sp.env, &sp.train, None, |_| logged += 1);
        assert_eq!(
            (t.episodes_run, t.steps_run, t.best_episode, logged),
            (0, 0, 0, 0)
        );
        assert!(t.curve.is_empty());
        assert_eq!((t.best.reached, t.best.targets), (0, 0));
    }
}
