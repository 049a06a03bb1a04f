//! Train then plan on seed 000's case study, DDPG against TD3 over several seeds: wall time,
//! targets reached, and the plans' worst end error, speed and distance to a joint limit.
//! `cargo bench -p agree_rl_scheduler --bench train_plan [-- SEEDS]` (default 5 seeds).

use agree_rl_scheduler::agent::Algo;
use agree_rl_scheduler::config::{SchedulerParams, NODE_INFO};
use agree_rl_scheduler::env::ReachEnv;
use agree_rl_scheduler::lattice::Ladder;
use agree_rl_scheduler::plan::{plan_ladder, summarize};
use agree_rl_scheduler::profile::Profile;
use agree_rl_scheduler::train::train;
use std::time::Instant;

fn main() {
    let seeds: u64 = std::env::args()
        .skip(1)
        .find_map(|a| a.parse().ok())
        .unwrap_or(5);
    let config = NODE_INFO.resolve::<SchedulerParams>(["bench"]).unwrap();
    let (base, model) = (config.params, config.built);
    let profile = Profile::from_yaml(
        agree_rl_scheduler::CASE_STUDY_YAML,
        agree_rl_scheduler::CASE_STUDY_FILE,
        &model.joint_names,
        model.limb_length(),
    )
    .unwrap()
    .within_device(&model.limits)
    .unwrap()
    .0;
    let ladder = Ladder::build(&model, &profile, &base.lattice);
    println!(
        "case study: {} lattice points, {} reachable levels, V_m {} m/s",
        ladder.lattice_count,
        ladder.targets.len(),
        profile.max_hand_speed
    );
    println!(
        "algo  seed  episodes  train_s  plan_s  reached  planned  end_err_mm  policy_err_mm  max_speed  max_accel  min_margin_deg"
    );
    for algo in [Algo::Td3, Algo::Ddpg] {
        let mut times = Vec::new();
        for seed in 1..=seeds {
            let mut p = base.clone();
            p.train.algo = algo;
            p.train.seed = seed;
            let t0 = Instant::now();
            let trained = train(&model, &profile, &ladder, &p.env, &p.train, None, |_| {});
            let train_s = t0.elapsed().as_secs_f64();
            let t1 = Instant::now();
            let env = ReachEnv {
                model: &model,
                profile: &profile,
                params: &p.env,
                gamma: p.train.agent.gamma,
            };
            let plans = plan_ladder(&env, &trained.actor, &ladder);
            let plan_s = t1.elapsed().as_secs_f64();
            let s = summarize(&plans);
            times.push(train_s + plan_s);
            println!(
                "{algo:<5} {seed:>4} {:>9} {train_s:>8.1} {plan_s:>7.3} {:>5}/{:<2} {:>5}/{:<2} {:>11.2} {:>14.1} {:>10.3} {:>10.1} {:>15.1}",
                trained.episodes_run,
                trained.best.reached,
                trained.best.targets,
                s.planned,
                s.targets,
                s.max_final_error * 1e3,
                s.max_policy_final_error * 1e3,
                s.max_hand_speed,
                s.max_joint_accel,
                s.min_limit_margin.to_degrees()
            );
        }
        times.sort_by(f64::total_cmp);
        println!(
            "{algo}: train + plan median {:.1} s, max {:.1} s",
            times[times.len() / 2],
            times[times.len() - 1]
        );
    }
}
