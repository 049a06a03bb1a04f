//! Off-policy actor-critic agents: DDPG (Lillicrap et al. 2015, as seed 000 uses) and TD3
//! (Fujimoto et al. 2018: twin critics, target policy smoothing, delayed actor updates).

use crate::nn::{Adam, Mlp, Output};
use nalgebra::DMatrix;
use rand::Rng;
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Algo {
    Ddpg,
    Td3,
}

impl Algo {
    pub fn name(self) -> &'static str {
        match self {
            Algo::Ddpg => "ddpg",
            Algo::Td3 => "td3",
        }
    }
}

impl std::fmt::Display for Algo {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AgentParams {
    /// Hidden layer widths of the actor and the critic(s).
    pub hidden: Vec<usize>,
    pub actor_lr: f64,
    pub critic_lr: f64,
    pub gamma: f64,
    pub tau: f64,
    pub batch: usize,
    pub buffer: usize,
    /// TD3: actor and target updates every this many critic updates.
    pub policy_delay: usize,
    /// TD3 target policy smoothing: noise sigma and clip, in action units.
    pub target_noise: f64,
    pub target_noise_clip: f64,
    /// Exploration noise sigma (Gaussian for TD3, Ornstein-Uhlenbeck for DDPG).
    pub exploration_sigma: f64,
    pub ou_theta: f64,
}

/// A transition ring buffer, flat: s, a, r, s', done; in the networks' precision, which is
/// what a batch is fed in.
pub struct Replay {
    s_dim: usize,
    a_dim: usize,
    capacity: usize,
    data: Vec<f32>,
    len: usize,
    next: usize,
}

impl Replay {
    pub fn new(s_dim: usize, a_dim: usize, capacity: usize) -> Replay {
        Replay {
            s_dim,
            a_dim,
            capacity,
            data: vec![0.0; capacity * (2 * s_dim + a_dim + 2)],
            len: 0,
            next: 0,
        }
    }

    fn width(&self) -> usize {
        2 * self.s_dim + self.a_dim + 2
    }

    pub fn len(&self) -> usize {
        self.len
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    pub fn push(&mut self, s: &[f64], a: &[f64], r: f64, s2: &[f64], done: bool) {
        let w = self.width();
        let row = &mut self.data[self.next * w..(self.next + 1) * w];
        let put = |to: &mut [f32], from: &[f64]| {
            assert_eq!(to.len(), from.len(), "a transition of the buffer's sizes");
            to.iter_mut().zip(from).for_each(|(t, f)| *t = *f as f32);
        };
        put(&mut row[..self.s_dim], s);
        put(&mut row[self.s_dim..self.s_dim + self.a_dim], a);
        row[self.s_dim + self.a_dim] = r as f32;
        put(&mut row[self.s_dim + self.a_dim + 1..w - 1], s2);
        row[w - 1] = if done { 1.0 } else { 0.0 };
        self.next = (self.next + 1) % self.capacity;
        self.len = (self.len + 1).min(self.capacity);
    }

    /// A batch: (s, a, r, s', done), one sample per column.
    pub fn sample(&self, n: usize, rng: &mut impl Rng) -> Batch {
        let (sd, ad, w) = (self.s_dim, self.a_dim, self.width());
        let mut b = Batch {
            s: DMatrix::zeros(sd, n),
            a: DMatrix::zeros(ad, n),
            r: DMatrix::zeros(1, n),
            s2: DMatrix::zeros(sd, n),
            done: DMatrix::zeros(1, n),
        };
        for j in 0..n {
            let i = rng.random_range(0..self.len);
            let row = &self.data[i * w..(i + 1) * w];
            b.s.column_mut(j).copy_from_slice(&row[..sd]);
            b.a.column_mut(j).copy_from_slice(&row[sd..sd + ad]);
            b.r[j] = row[sd + ad];
            b.s2.column_mut(j).copy_from_slice(&row[sd + ad + 1..w - 1]);
            b.done[j] = row[w - 1];
        }
        b
    }
}

pub struct Batch {
    pub s: DMatrix<f32>,
    pub a: DMatrix<f32>,
    pub r: DMatrix<f32>,
    pub s2: DMatrix<f32>,
    pub done: DMatrix<f32>,
}

/// Exploration noise: independent Gaussian (TD3) or Ornstein-Uhlenbeck (DDPG, dt = 1).
pub struct Noise {
    algo: Algo,
    sigma: f64,
    theta: f64,
    /// Per action component: the share of `sigma` it gets (see [`Agent::noise_scale`]).
    scale: Vec<f64>,
    state: Vec<f64>,
}

impl Noise {
    /// `scale` gives each action component its share of the sigma (one per component).
    pub fn new(algo: Algo, params: &AgentParams, scale: &[f64]) -> Noise {
        Noise {
            algo,
            sigma: params.exploration_sigma,
            theta: params.ou_theta,
            scale: scale.to_vec(),
            state: vec![0.0; scale.len()],
        }
    }

    pub fn reset(&mut self) {
        self.state.iter_mut().for_each(|x| *x = 0.0);
    }

    pub fn sample(&mut self, rng: &mut impl Rng) -> Vec<f64> {
        for (x, scale) in self.state.iter_mut().zip(&self.scale) {
            let n: f64 = rng.sample(StandardNormal);
            let sigma = self.sigma * scale;
            *x = match self.algo {
                Algo::Td3 => sigma * n,
                Algo::Ddpg => *x - self.theta * *x + sigma * n,
            };
        }
        self.state.clone()
    }
}

pub struct Agent {
    pub algo: Algo,
    pub params: AgentParams,
    pub actor: Mlp,
    actor_target: Mlp,
    actor_opt: Adam,
    critics: Vec<Mlp>,
    critic_targets: Vec<Mlp>,
    critic_opts: Vec<Adam>,
    updates: usize,
    /// Per action component, the share of TD3's target smoothing noise it gets: 1 unless
    /// [`Agent::set_noise_scale`] says otherwise.
    noise_scale: Vec<f64>,
}

/// Statistics of one update, for the learning curve.
#[derive(Debug, Clone, Copy, Default)]
pub struct UpdateStats {
    pub critic_loss: f64,
    pub mean_q: f64,
}

impl Agent {
    pub fn new(
        algo: Algo,
        params: &AgentParams,
        s_dim: usize,
        a_dim: usize,
        rng: &mut impl Rng,
    ) -> Agent {
        let sizes = |i: usize, o: usize| {
            let mut v = vec![i];
            v.extend(&params.hidden);
            v.push(o);
            v
        };
        let actor = Mlp::new(&sizes(s_dim, a_dim), Output::Tanh, 3e-3, rng);
        let n_critics = if algo == Algo::Td3 { 2 } else { 1 };
        let critics: Vec<Mlp> = (0..n_critics)
            .map(|_| Mlp::new(&sizes(s_dim + a_dim, 1), Output::Linear, 3e-3, rng))
            .collect();
        Agent {
            algo,
            params: params.clone(),
            actor_target: actor.clone(),
            actor_opt: Adam::new(&actor, params.actor_lr),
            critic_targets: critics.clone(),
            critic_opts: critics
                .iter()
                .map(|c| Adam::new(c, params.critic_lr))
                .collect(),
            critics,
            actor,
            updates: 0,
            noise_scale: vec![1.0; a_dim],
        }
    }

    /// Starts from an earlier training's actor and critics (and their targets), with fresh
    /// optimizers: the critics already value the neighbourhood the actor plans in.
    pub fn start_from(&mut self, actor: &Mlp, critics: &[Mlp]) {
        assert_eq!(
            actor.sizes(),
            self.actor.sizes(),
            "a policy of the agent's sizes"
        );
        assert_eq!(critics.len(), self.critics.len(), "one critic per critic");
        self.actor = actor.clone();
        self.actor_target = actor.clone();
        self.actor_opt = Adam::new(actor, self.params.actor_lr);
        self.critics = critics.to_vec();
        self.critic_targets = critics.to_vec();
        self.critic_opts = critics
            .iter()
            .map(|c| Adam::new(c, self.params.critic_lr))
            .collect();
    }

    pub fn critics(&self) -> &[Mlp] {
        &self.critics
    }

    /// Scales TD3's target smoothing noise (sigma and clip) per action component: where an
    /// action unit stands for more of the task (a faster patient's hand speed), the same
    /// smoothing in physical units is a smaller share of it.
    pub fn set_noise_scale(&mut self, scale: &[f64]) {
        assert_eq!(scale.len(), self.noise_scale.len(), "one scale per action");
        self.noise_scale = scale.to_vec();
    }

    /// The deterministic action for one state.
    pub fn act(&self, s: &[f64]) -> Vec<f64> {
        act(&self.actor, s)
    }

    pub fn update(&mut self, b: &Batch, rng: &mut impl Rng) -> UpdateStats {
        let p = &self.params;
        let n = b.s.ncols();
        let mut a2 = self.actor_target.forward(&b.s2);
        if self.algo == Algo::Td3 {
            // One sample per column, the action's components in its rows (drawn column by
            // column, in storage order).
            for mut column in a2.column_iter_mut() {
                for (x, scale) in column.iter_mut().zip(&self.noise_scale) {
                    let (sigma, clip) = (p.target_noise * scale, p.target_noise_clip * scale);
                    let e: f64 = rng.sample(StandardNormal);
                    *x = (*x + (sigma * e).clamp(-clip, clip) as f32).clamp(-1.0, 1.0);
                }
            }
        }
        let sa2 = stack(&b.s2, &a2);
        let q2 = self
            .critic_targets
            .iter()
            .map(|c| c.forward(&sa2))
            .reduce(|x, y| x.zip_map(&y, f32::min))
            .expect("at least one critic");
        let gamma = p.gamma as f32;
        let y = DMatrix::from_fn(1, n, |_, j| b.r[j] + gamma * (1.0 - b.done[j]) * q2[j]);
        let sa = stack(&b.s, &b.a);
        let mut stats = UpdateStats::default();
        for (critic, opt) in self.critics.iter_mut().zip(&mut self.critic_opts) {
            let cache = critic.forward_cached(&sa);
            let q = cache.output();
            let err = q - &y;
            stats.critic_loss += f64::from(err.map(|e| e * e).mean());
            stats.mean_q = f64::from(q.mean());
            let g = critic.backward_weights(&cache, &(err * (2.0 / n as f32)));
            opt.step(critic, &g);
        }
        self.updates += 1;
        let delay = if self.algo == Algo::Td3 {
            p.policy_delay.max(1)
        } else {
            1
        };
        if self.updates.is_multiple_of(delay) {
            // Actor: ascend Q1(s, mu(s)); the critic passes dQ/da back to the actor.
            let actor_cache = self.actor.forward_cached(&b.s);
            let a = actor_cache.output();
            let critic = &self.critics[0];
            let cache = critic.forward_cached(&stack(&b.s, a));
            let d_in = critic.backward_input(&cache, &DMatrix::repeat(1, n, -1.0 / n as f32));
            let s_dim = b.s.nrows();
            let da = d_in.rows(s_dim, a.nrows()).into_owned();
            let g = self.actor.backward_weights(&actor_cache, &da);
            self.actor_opt.step(&mut self.actor, &g);
            self.actor_target.soft_update_from(&self.actor, p.tau);
            for (t, c) in self.critic_targets.iter_mut().zip(&self.critics) {
                t.soft_update_from(c, p.tau);
            }
        }
        stats
    }
}

/// A policy's action for one state (the network's precision in, f64 out).
pub fn act(actor: &Mlp, s: &[f64]) -> Vec<f64> {
    actor
        .forward(&DMatrix::from_iterator(
            s.len(),
            1,
            s.iter().map(|&x| x as f32),
        ))
        .iter()
        .map(|&x| f64::from(x))
        .collect()
}

/// [s; a] as one input matrix.
fn stack(s: &DMatrix<f32>, a: &DMatrix<f32>) -> DMatrix<f32> {
    let mut m = DMatrix::zeros(s.nrows() + a.nrows(), s.ncols());
    m.rows_mut(0, s.nrows()).copy_from(s);
    m.rows_mut(s.nrows(), a.nrows()).copy_from(a);
    m
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    /// A one-step bandit, r = -(a - s)^2: the optimal policy is a = s.
    fn bandit(algo: Algo) -> f64 {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let params = AgentParams {
            hidden: vec![32, 32],
            ..crate::testing::params().train.agent
        };
        let mut agent = Agent::new(algo, &params, 1, 1, &mut rng);
        let mut replay = Replay::new(1, 1, 10_000);
        for _ in 0..3000 {
            let s: f64 = rng.random_range(-0.8..0.8);
            let a =
                (agent.act(&[s])[0] + 0.3 * rng.sample::<f64, _>(StandardNormal)).clamp(-1.0, 1.0);
            replay.push(&[s], &[a], -(a - s).powi(2), &[0.0], true);
            if replay.len() >= 64 {
                let b = replay.sample(64, &mut rng);
                agent.update(&b, &mut rng);
            }
        }
        (0..9)
            .map(|i| {
                let s = -0.8 + 0.2 * i as f64;
                (agent.act(&[s])[0] - s).abs()
            })
            .fold(0.0, f64::max)
    }

    #[test]
    fn both_agents_learn_a_bandit() {
        for algo in [Algo::Ddpg, Algo::Td3] {
            let err = bandit(algo);
            assert!(err < 0.1, "{algo:?}: worst action error {err}");
        }
    }

    /// A multi-step task: move a point on [-1, 1] to 0 (s' = s + 0.2 a), paid -|s'| per step
    /// and 1 on arrival. Only bootstrapping through the target critics values moving early.
    fn walk(algo: Algo) -> usize {
        let mut rng = ChaCha8Rng::seed_from_u64(8);
        let params = AgentParams {
            hidden: vec![32, 32],
            gamma: 0.9,
            tau: 0.02,
            ..crate::testing::params().train.agent
        };
        let mut agent = Agent::new(algo, &params, 1, 1, &mut rng);
        let mut replay = Replay::new(1, 1, 20_000);
        let step = |s: f64, a: f64| {
            let s2 = (s + 0.2 * a).clamp(-1.0, 1.0);
            let done = s2.abs() < 0.05;
            (s2, if done { 1.0 } else { -0.1 * s2.abs() }, done)
        };
        for _ in 0..300 {
            let mut s: f64 = rng.random_range(-1.0..1.0);
            for _ in 0..20 {
                let e: f64 = rng.sample(StandardNormal);
                let a = (agent.act(&[s])[0] + 0.4 * e).clamp(-1.0, 1.0);
                let (s2, r, done) = step(s, a);
                replay.push(&[s], &[a], r, &[s2], done);
                if replay.len() >= 64 {
                    let b = replay.sample(64, &mut rng);
                    agent.update(&b, &mut rng);
                }
                s = s2;
                if done {
                    break;
                }
            }
        }
        // Greedy episodes from the ends: steps to arrive (21 = never).
        [-0.9, -0.5, 0.5, 0.9]
            .iter()
            .map(|&s0| {
                let mut s = s0;
                for k in 1..=20 {
                    let (s2, _, done) = step(s, agent.act(&[s])[0]);
                    if done {
                        return k;
                    }
                    s = s2;
                }
                21
            })
            .max()
            .unwrap()
    }

    #[test]
    fn both_agents_learn_a_multi_step_task() {
        for algo in [Algo::Ddpg, Algo::Td3] {
            // 0.9 needs at least 5 steps of 0.2.
            let worst = walk(algo);
            assert!(worst <= 8, "{algo:?}: {worst} steps");
        }
    }

    #[test]
    fn replay_keeps_the_newest_transitions() {
        let mut r = Replay::new(1, 1, 3);
        for i in 0..5 {
            r.push(&[i as f64], &[0.0], i as f64, &[0.0], false);
        }
        assert_eq!(r.len(), 3);
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let b = r.sample(50, &mut rng);
        assert!(b.r.iter().all(|&x| x >= 2.0), "{:?}", b.r);
    }
}
