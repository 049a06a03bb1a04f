//! `agree_rl_scheduler`: the scheduling node (by default; ROS args after --ros-args), and the
//! `train` and `plan` commands.

use agree_model::ArmModel;
use agree_rl_scheduler::config::{self, SchedulerParams, NODE_INFO};
use agree_rl_scheduler::env::ReachEnv;
use agree_rl_scheduler::lattice::Ladder;
use agree_rl_scheduler::plan::{plan_ladder, summarize};
use agree_rl_scheduler::policy::Policy;
use agree_rl_scheduler::profile::Profile;
use agree_rl_scheduler::train::{train_reachable, EpisodeLog};
use agree_rl_scheduler::{agent::Algo, report};
use agree_runtime::NodeConfig;
use anyhow::{anyhow, Context};
use clap::{Parser, Subcommand, ValueEnum};
use indicatif::{ProgressBar, ProgressStyle};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

mod bench;

#[derive(Parser)]
#[command(
    version,
    about = "RL target scheduling for AGREE with seed 000's integrated reward \
             (node by default; ROS args after --ros-args)"
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Clone, Copy, ValueEnum)]
enum AlgoArg {
    Td3,
    Ddpg,
}

#[derive(Subcommand)]
enum Command {
    /// Train a goal-conditioned policy for a patient's ladder; writes policy.json,
    /// learning_curve.csv, learning_curve.svg and train.json.
    Train {
        /// Patient profile YAML (see config/patient_case_study.yaml).
        #[arg(long)]
        profile: PathBuf,
        /// Default: the train.algo parameter (td3).
        #[arg(long, value_enum)]
        algo: Option<AlgoArg>,
        /// Default: the train.seed parameter.
        #[arg(long)]
        seed: Option<u64>,
        /// Most episodes (default: the train.episodes parameter).
        #[arg(long)]
        episodes: Option<usize>,
        /// Output directory (created).
        #[arg(long)]
        out: PathBuf,
    },
    /// Train and plan for N random plausible profiles (ranges narrow to wide and asymmetric,
    /// V_m 0.2 to 1.8 m/s) and print how many plan every reachable target, with the training
    /// times; a release build's figures.
    BenchProfiles {
        /// How many profiles.
        count: u64,
        /// The series (the same seed draws the same profiles).
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Start at this profile of the series (to rerun one, or split a run).
        #[arg(long, default_value_t = 0)]
        skip: u64,
        /// Profiles trained at once (default: the machine's cores).
        #[arg(long)]
        jobs: Option<usize>,
        /// Write one row per profile here (CSV).
        #[arg(long)]
        csv: Option<PathBuf>,
    },
    /// Plan a trajectory to every target of the ladder; writes targets.csv,
    /// trajectories/target_<id>.csv, trajectories.svg and plan.json.
    Plan {
        #[arg(long)]
        profile: PathBuf,
        /// A directory written by `train` (or its policy.json).
        #[arg(long)]
        policy: PathBuf,
        #[arg(long)]
        out: PathBuf,
    },
}

fn main() -> ExitCode {
    agree_runtime::exit_code(run_main())
}

fn run_main() -> anyhow::Result<()> {
    let config = NodeConfig::<SchedulerParams>::from_args(&NODE_INFO, std::env::args())?;
    let _log = agree_runtime::log::init(&config.name, config.args.log_level.as_deref());
    let cli = Cli::parse_from(&config.args.user_args);
    match cli.command {
        None => agree_runtime::block_on(agree_rl_scheduler::node::run_node(config))?,
        Some(Command::Train {
            profile,
            algo,
            seed,
            episodes,
            out,
        }) => {
            let mut p = config.params;
            if let Some(a) = algo {
                p.train.algo = match a {
                    AlgoArg::Td3 => Algo::Td3,
                    AlgoArg::Ddpg => Algo::Ddpg,
                };
            }
            if let Some(s) = seed {
                p.train.seed = s;
            }
            if let Some(n) = episodes {
                p.train.episodes = n;
            }
            // The edited parameters, checked again: the flags against the declared ranges.
            NODE_INFO.check_ranges_of("train", &p.train, "the train command's flags")?;
            let model = config::check(&p)?;
            run_train(&p, &model, &profile, &out)
        }
        Some(Command::Plan {
            profile,
            policy,
            out,
        }) => run_plan(&config.params, &config.built, &profile, &policy, &out),
        Some(Command::BenchProfiles {
            count,
            seed,
            skip,
            jobs,
            csv,
        }) => bench::run(
            &config.params,
            &config.built,
            skip..skip + count,
            seed,
            jobs,
            csv.as_deref(),
        ),
    }
}

/// The assessed profile, cut to the device's limits (what can be planned on it).
fn load_profile(model: &ArmModel, path: &Path) -> anyhow::Result<Profile> {
    let assessed = Profile::load(path, &model.joint_names, model.limb_length())?;
    let (effective, cut) = assessed
        .within_device(&model.limits)
        .with_context(|| path.display().to_string())?;
    for c in cut {
        tracing::info!("device limits: {c}");
    }
    Ok(effective)
}

fn run_train(
    p: &SchedulerParams,
    model: &ArmModel,
    profile_path: &Path,
    out: &Path,
) -> anyhow::Result<()> {
    let start = Instant::now();
    let profile = load_profile(model, profile_path)?;
    let ladder = Ladder::build(model, &profile, &p.lattice);
    if ladder.targets.is_empty() {
        return Err(anyhow!(
            "{}: no lattice point is reachable inside the patient's range",
            profile_path.display()
        ));
    }
    let bar = ProgressBar::new(p.train.episodes as u64);
    bar.set_style(
        ProgressStyle::with_template("{elapsed:>4} [{bar:30}] episode {pos}/{len} {msg}")
            .expect("valid template"),
    );
    let mut recent = std::collections::VecDeque::new();
    let mut last_eval = 0.0;
    let training = train_reachable(
        model,
        &profile,
        &ladder,
        &p.env,
        &p.train,
        None,
        |attempt, e: &EpisodeLog| {
            if e.episode == 1 {
                recent.clear();
                last_eval = 0.0;
            }
            recent.push_back(e.reward);
            if recent.len() > 25 {
                recent.pop_front();
            }
            if let Some(r) = e.eval_reached {
                last_eval = r;
            }
            bar.set_position(e.episode as u64);
            bar.set_message(format!(
                "training {}: reward {:.1} (mean of 25: {:.1}), greedy reaches {:.0} %",
                attempt + 1,
                e.reward,
                recent.iter().sum::<f64>() / recent.len() as f64,
                100.0 * last_eval
            ));
        },
    );
    bar.finish_and_clear();
    let trained = &training.trained;
    let policy = Policy::from_trained(trained, training.seed, &p.env, &profile);
    policy.save(out)?;
    report::write_curve_csv(&out.join("learning_curve.csv"), &trained.curve)
        .map_err(|e| anyhow!(e))?;
    let title = format!(
        "{} on {}: {} episodes, best greedy {} / {} targets",
        trained.algo.name(),
        profile.patient_id,
        trained.episodes_run,
        trained.best.reached,
        trained.best.targets
    );
    report::plot_curve(&out.join("learning_curve.svg"), &title, &trained.curve)
        .map_err(|e| anyhow!(e))?;
    let summary = serde_json::json!({
        "algo": trained.algo.name(),
        "seed": training.seed,
        "patient_id": profile.patient_id,
        "attempts": training.attempts,
        "unreachable_targets": training.unreachable.iter().map(|u| u.to_string()).collect::<Vec<_>>(),
        "episodes": trained.episodes_run,
        "steps": trained.steps_run,
        "best_episode": trained.best_episode,
        "reached": trained.best.reached,
        "targets": trained.best.targets,
        "mean_final_distance_m": trained.best.mean_final_distance,
        "lattice_count": ladder.lattice_count,
        "unreachable": ladder.unreachable,
        "wall_time_s": start.elapsed().as_secs_f64(),
        "params": p.train,
        "env": p.env,
    });
    let path = out.join("train.json");
    std::fs::write(&path, serde_json::to_string_pretty(&summary)?)
        .with_context(|| path.display().to_string())?;
    for u in &training.unreachable {
        println!("{u}");
    }
    println!(
        "{}: {} training(s), {} episodes in {:.1} s; the best policy (seed {}, episode {}) \
         plans {} of {} reachable targets ({} unreachable)",
        trained.algo.name(),
        training.attempts.len(),
        training.episodes(),
        start.elapsed().as_secs_f64(),
        training.seed,
        trained.best_episode,
        trained.best.reached,
        trained.best.targets,
        training.unreachable.len()
    );
    println!("wrote {}", out.display());
    Ok(())
}

fn run_plan(
    p: &SchedulerParams,
    model: &ArmModel,
    profile_path: &Path,
    policy_path: &Path,
    out: &Path,
) -> anyhow::Result<()> {
    let start = Instant::now();
    let profile = load_profile(model, profile_path)?;
    let policy = Policy::load(policy_path)?;
    policy
        .file
        .env
        .check(&model.limits)
        .map_err(|(f, m)| anyhow!("{}: {f}: {m}", policy_path.display()))?;
    if policy.file.profile != profile {
        tracing::warn!(
            "{} was trained for patient {:?} with other limits: plans are checked, but retrain \
             for this profile",
            policy_path.display(),
            policy.file.profile.patient_id
        );
    }
    let ladder = Ladder::build(model, &profile, &p.lattice);
    let env = ReachEnv {
        model,
        profile: &profile,
        params: &policy.file.env,
        gamma: p.train.agent.gamma,
    };
    let plans = plan_ladder(&env, &policy.actor, &ladder);
    let summary = summarize(&plans);
    let dir = out.join("trajectories");
    std::fs::create_dir_all(&dir).with_context(|| dir.display().to_string())?;
    report::write_targets_csv(&out.join("targets.csv"), &ladder, &plans).map_err(|e| anyhow!(e))?;
    for plan in plans.iter().flatten() {
        let path = dir.join(format!("target_{}.csv", plan.target.id));
        report::write_trajectory_csv(&path, &profile, plan).map_err(|e| anyhow!(e))?;
    }
    let ok: Vec<_> = plans.iter().flatten().collect();
    report::plot_plans(&out.join("trajectories.svg"), &profile, &ok).map_err(|e| anyhow!(e))?;
    let failures: Vec<String> = plans
        .iter()
        .filter_map(|r| r.as_ref().err().map(|e| e.to_string()))
        .collect();
    let wall = start.elapsed().as_secs_f64();
    let json = serde_json::json!({
        "patient_id": profile.patient_id,
        "policy": policy_path.display().to_string(),
        "algo": policy.file.algo,
        "lattice_count": ladder.lattice_count,
        "unreachable": ladder.unreachable,
        "levels": ladder.targets.len(),
        "radius_m": ladder.radius,
        "summary": summary,
        "failures": failures,
        "wall_time_s": wall,
    });
    let path = out.join("plan.json");
    std::fs::write(&path, serde_json::to_string_pretty(&json)?)
        .with_context(|| path.display().to_string())?;
    for f in &failures {
        tracing::warn!("{f}");
    }
    println!(
        "{} lattice points, {} reachable levels; planned {} of {} in {:.2} s: end error max {:.1} mm, \
         hand speed max {:.3} m/s (V_m {:.2}), closest to a limit {:.1} deg",
        ladder.lattice_count,
        ladder.targets.len(),
        summary.planned,
        summary.targets,
        wall,
        summary.max_final_error * 1e3,
        summary.max_hand_speed,
        profile.max_hand_speed,
        summary.min_limit_margin.to_degrees()
    );
    println!("wrote {}", out.display());
    Ok(())
}
