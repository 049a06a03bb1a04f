//! The three methods on one set of demonstrations: HMM learning by demonstration (seed 001), TeP
//! (one filtered demonstration) and polynomial regression (seed 002).

use crate::compose::{compose, ComposeError, Composition, Outvote};
use crate::evaluate::median_of;
use crate::filter::{butterworth_lowpass, filtfilt};
use crate::hmm::{Hmm, HmmError};
use crate::input::{Demos, InputError};
use crate::lbg::{lbg, LbgError};
use crate::params::{LearnParams, ParamsError};
use crate::poly::fit_auto;
use crate::primitives::dmp::Dmp;
use crate::primitives::gmr::regress;
use crate::primitives::promp::ProMp;
use crate::primitives::time_normalized;
use crate::smooth::{min_jerk_in_band, JerkError, JerkParams, JerkSolution, Pull};
use crate::stft::key_points;
use crate::sync::{apply_shift, synchronize, SyncReport};
use crate::trajectory::{Settling, Trajectory};
use agree_model::spline::differentiate_at_rate as differentiate;
use rand::{Rng, SeedableRng};
use serde::{Deserialize, Serialize};

/// In this order everywhere: HMM (seed 001's method) first, then the baselines.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    Hmm,
    Tep,
    Poly,
    /// What a lab would use instead (see `primitives`).
    Promp,
    Dmp,
    Gmr,
}

impl Method {
    pub const ALL: [Method; 6] = [
        Method::Hmm,
        Method::Tep,
        Method::Poly,
        Method::Promp,
        Method::Dmp,
        Method::Gmr,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Method::Hmm => "hmm",
            Method::Tep => "tep",
            Method::Poly => "poly",
            Method::Promp => "promp",
            Method::Dmp => "dmp",
            Method::Gmr => "gmr",
        }
    }
}

impl std::fmt::Display for Method {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum LearnError {
    #[error(transparent)]
    Input(#[from] InputError),
    #[error(transparent)]
    Params(#[from] ParamsError),
    #[error("joint {joint}: {source}")]
    Codebook { joint: String, source: LbgError },
    #[error("joint {joint}: {source}")]
    Hmm { joint: String, source: HmmError },
    #[error("joint {joint}: jerk minimization: {source}")]
    Smoothing { joint: String, source: JerkError },
    #[error("joint {joint}: too few samples for a polynomial fit")]
    Poly { joint: String },
    #[error(transparent)]
    Compose(#[from] ComposeError),
    #[error("learner.tep_demo: demonstration {want} does not exist ({have} given)")]
    TepDemo { want: usize, have: usize },
}

/// The trained model of one joint and what it concluded, as report.json shows it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct JointModel {
    pub joint: String,
    pub states: usize,
    /// Active STFT columns (key points) before clamping to [2, subintervals].
    pub stft_key_points: usize,
    pub stft_columns: usize,
    pub codebook: Vec<Vec<f64>>,
    /// LBG distortion at 1, 2, 4, ... codewords.
    pub codebook_distortion: Vec<f64>,
    /// Symbol sequence of every demonstration.
    pub symbols: Vec<Vec<usize>>,
    pub pi: Vec<f64>,
    pub a: Vec<Vec<f64>>,
    pub b: Vec<Vec<f64>>,
    /// Baum-Welch total log-likelihood per iteration.
    pub training_log_likelihood: Vec<f64>,
    /// log P(O_n | lambda) of every demonstration.
    pub log_likelihood: Vec<f64>,
    /// 1-based among the demonstrations used (report.json's `used_demonstrations` gives their
    /// numbers in the input).
    pub preferred_demo: usize,
    /// The most likely state sequence of every demonstration (what aligns them).
    pub state_paths: Vec<Vec<usize>>,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct HmmReport {
    /// Samples of every demonstration after time scaling.
    pub mean_length: usize,
    pub joints: Vec<JointModel>,
    /// Algorithm 1, delays in s (elbow onset minus shoulder onset).
    pub sync: Option<SyncSeconds>,
    /// The jerk minimization of every joint.
    pub smoothing: Vec<SmoothingReport>,
    pub composition: Composition,
    /// The demonstrations composed (1-based among those used) and the ones outvoted, with why.
    pub composed_from: Vec<usize>,
    pub outvoted: Vec<Outvote>,
    /// Why more than one in five were outvoted, when they were.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub outvote_note: Option<String>,
}

/// What the jerk minimization of one joint did (angles in deg).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SmoothingReport {
    pub joint: String,
    /// The band's half-width: median and largest over the samples.
    pub band_median_deg: f64,
    pub band_max_deg: f64,
    /// Integrated squared jerk of the composed trajectory and of the result (rad^2/s^5).
    pub composed_jerk_integral: f64,
    #[serde(flatten)]
    pub solution: JerkSolution,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SyncSeconds {
    pub demo_delay_s: Option<f64>,
    pub composed_delay_s: Option<f64>,
    pub elbow_shift_s: f64,
}

/// What a method did beyond its trajectory.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(untagged)]
pub enum Details {
    Hmm(Box<HmmReport>),
    Tep {
        demo: usize,
    },
    Poly {
        orders: Vec<usize>,
        mse: Vec<f64>,
    },
    Promp(Box<PrompReport>),
    Dmp {
        weights_per_joint: usize,
        samples: usize,
    },
    Gmr {
        components: usize,
        em_iterations: usize,
        samples: usize,
    },
}

/// What the ProMP fit concluded; `std` (per joint and sample, rad) draws its 2-sigma band.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PrompReport {
    pub weights_per_joint: usize,
    pub em_iterations: usize,
    pub variance: f64,
    /// Median over the samples of the 2-sigma band's half-width, per joint, deg.
    pub band_median_deg: Vec<f64>,
    #[serde(skip)]
    pub std: Vec<Vec<f64>>,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Learned {
    pub method: Method,
    pub trajectory: Trajectory,
    pub details: Details,
    pub settling: Settling,
}

impl Learned {
    /// The demonstrations (indices among those given) the trajectory was learned from: all of
    /// them but the ones the aligned composition outvoted.
    pub fn learned_from(&self, given: usize) -> Vec<usize> {
        let out: &[Outvote] = match &self.details {
            Details::Hmm(h) => &h.outvoted,
            _ => &[],
        };
        (0..given)
            .filter(|r| !out.iter().any(|o| o.demo == r + 1 && !o.kept))
            .collect()
    }
}

/// Run one method. `progress` is told each finished step (name), for a command-line progress bar.
pub fn learn(
    demos: &Demos,
    method: Method,
    p: &LearnParams,
    progress: &mut dyn FnMut(&str),
) -> Result<Learned, LearnError> {
    p.check()?;
    demos.validate(p.subintervals)?;
    let mut out = match method {
        Method::Hmm => learn_hmm(demos, p, progress)?,
        Method::Tep => tep(demos, p)?,
        Method::Poly => poly(demos, p)?,
        Method::Promp => promp(demos, p),
        Method::Dmp => dmp(demos, p),
        Method::Gmr => gmr(demos, p),
    };
    out.settling = out.trajectory.settle(&p.settle());
    progress(method.name());
    Ok(out)
}

/// Demonstrations that start or end in motion (a recording cut without its rest, as HuG-MP's with
/// idle time removed) get the same quintic lead-in from rest and lead-out to rest that a played
/// trajectory gets, before any method sees them: every method then learns a movement from rest to
/// rest. End velocity and acceleration are read from a low-passed copy (the TeP filter), so sensor
/// noise does not set them. Returns the prepared demonstrations and what was added to each.
pub fn bring_to_rest(demos: &Demos, p: &LearnParams) -> (Demos, Vec<Settling>) {
    let sections = butterworth_lowpass(p.tep_order, p.tep_cutoff_hz, demos.fs);
    let mut out = demos.clone();
    let mut added = Vec::new();
    for d in out.demos.iter_mut() {
        let smooth: Vec<Vec<f64>> = d.iter().map(|x| filtfilt(&sections, x)).collect();
        let velocity: Vec<Vec<f64>> = smooth.iter().map(|x| differentiate(x, demos.fs)).collect();
        let acceleration = velocity
            .iter()
            .map(|v| differentiate(v, demos.fs))
            .collect();
        let mut t = Trajectory {
            joint_names: demos.joint_names.clone(),
            fs: demos.fs,
            position: std::mem::take(d),
            velocity,
            acceleration,
        };
        added.push(t.settle(&p.settle()));
        *d = t.position;
    }
    (out, added)
}

/// One feature vector per subinterval of one joint: mean position (normalized by the joint's range
/// over all demonstrations) and mean velocity (normalized by its peak speed).
fn features(scaled: &[Vec<Vec<f64>>], joint: usize, k: usize) -> Vec<Vec<Vec<f64>>> {
    let (mut lo, mut hi, mut vmax) = (f64::INFINITY, f64::NEG_INFINITY, 0.0f64);
    let vel: Vec<Vec<f64>> = scaled
        .iter()
        .map(|d| differentiate(&d[joint], 1.0))
        .collect();
    for (d, v) in scaled.iter().zip(&vel) {
        for x in &d[joint] {
            lo = lo.min(*x);
            hi = hi.max(*x);
        }
        vmax = v.iter().fold(vmax, |m, x| m.max(x.abs()));
    }
    let range = if hi - lo > 0.0 { hi - lo } else { 1.0 };
    let vmax = if vmax > 0.0 { vmax } else { 1.0 };
    scaled
        .iter()
        .zip(&vel)
        .map(|(d, v)| {
            let n = d[joint].len();
            (0..k)
                .map(|s| {
                    let (a, b) = (s * n / k, ((s + 1) * n / k).max(s * n / k + 1));
                    let len = (b - a) as f64;
                    let pos = d[joint][a..b].iter().map(|x| (x - lo) / range).sum::<f64>() / len;
                    let vel = v[a..b].iter().sum::<f64>() / len / vmax;
                    vec![pos, vel]
                })
                .collect()
        })
        .collect()
}

/// Initial emissions: subintervals spread evenly over the states (left to right), each state's
/// symbol histogram, floored, perturbed by the seeded noise and normalized.
fn initial_model(
    states: usize,
    symbols: usize,
    seqs: &[Vec<usize>],
    p: &LearnParams,
    rng: &mut impl Rng,
) -> Hmm {
    let mut h = Hmm::bakis(states, symbols, p.bakis_delta);
    let mut counts = vec![vec![0.0; symbols]; states];
    for seq in seqs {
        for (t, s) in seq.iter().enumerate() {
            counts[t * states / seq.len()][*s] += 1.0;
        }
    }
    for (i, row) in counts.iter().enumerate() {
        let total: f64 = row.iter().sum();
        let mut probs: Vec<f64> = row
            .iter()
            .map(|c| {
                let base = (c + 1e-3) / (total + 1e-3 * symbols as f64);
                base * (1.0 + p.init_noise * rng.random::<f64>())
            })
            .collect();
        let sum: f64 = probs.iter().sum();
        probs.iter_mut().for_each(|x| *x /= sum);
        for (k, v) in probs.into_iter().enumerate() {
            h.b[(i, k)] = v;
        }
    }
    h
}

/// One joint's quantized demonstrations and initial model, before Baum-Welch.
struct Untrained {
    joint: String,
    states: usize,
    stft_key_points: usize,
    stft_columns: usize,
    codebook: Vec<Vec<f64>>,
    codebook_distortion: Vec<f64>,
    symbols: Vec<Vec<usize>>,
    hmm: Hmm,
}

/// Baum-Welch, then every demonstration's likelihood and state path.
fn train_joint(u: Untrained, p: &LearnParams) -> Result<JointModel, LearnError> {
    let hmm_err = |source| LearnError::Hmm {
        joint: u.joint.clone(),
        source,
    };
    let mut h = u.hmm;
    let history = h
        .train(
            &u.symbols,
            p.baum_welch_max_iter,
            p.baum_welch_tol,
            p.emission_floor,
        )
        .map_err(hmm_err)?;
    let ll: Vec<f64> = u
        .symbols
        .iter()
        .map(|s| h.log_likelihood(s))
        .collect::<Result<_, _>>()
        .map_err(hmm_err)?;
    let state_paths: Vec<Vec<usize>> = u
        .symbols
        .iter()
        .map(|s| h.viterbi(s))
        .collect::<Result<_, _>>()
        .map_err(hmm_err)?;
    // argmax, the first on ties.
    let preferred = ll
        .iter()
        .enumerate()
        .fold(0, |best, (n, v)| if *v > ll[best] { n } else { best });
    let states = u.states;
    Ok(JointModel {
        joint: u.joint,
        states,
        stft_key_points: u.stft_key_points,
        stft_columns: u.stft_columns,
        codebook: u.codebook,
        codebook_distortion: u.codebook_distortion,
        symbols: u.symbols,
        pi: h.pi.clone(),
        a: (0..states)
            .map(|r| h.a.row(r).iter().copied().collect())
            .collect(),
        b: (0..states)
            .map(|r| h.b.row(r).iter().copied().collect())
            .collect(),
        training_log_likelihood: history,
        log_likelihood: ll,
        preferred_demo: preferred + 1,
        state_paths,
    })
}

fn learn_hmm(
    demos: &Demos,
    p: &LearnParams,
    progress: &mut dyn FnMut(&str),
) -> Result<Learned, LearnError> {
    let scaled = demos.time_scaled();
    let mean_length = scaled[0][0].len();
    let k = p.subintervals;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(p.seed);
    let mut untrained = Vec::new();
    for (j, name) in demos.joint_names.iter().enumerate() {
        let feats = features(&scaled, j, k);
        let all: Vec<Vec<f64>> = feats.iter().flatten().cloned().collect();
        let (cb, distortion) =
            lbg(&all, p.codebook_size, p.lbg_eps, p.lbg_max_iter).map_err(|source| {
                LearnError::Codebook {
                    joint: name.clone(),
                    source,
                }
            })?;
        let symbols: Vec<Vec<usize>> = feats
            .iter()
            .map(|f| f.iter().map(|v| cb.quantize(v)).collect())
            .collect();
        // States from the STFT of the mean velocity over the demonstrations.
        let mean_vel: Vec<f64> = {
            let vels: Vec<Vec<f64>> = scaled
                .iter()
                .map(|d| differentiate(&d[j], demos.fs))
                .collect();
            (0..mean_length)
                .map(|i| vels.iter().map(|v| v[i]).sum::<f64>() / vels.len() as f64)
                .collect()
        };
        let sub = (mean_length / k).max(1);
        let kp = key_points(
            &mean_vel,
            sub * p.stft_window_subintervals,
            sub * p.stft_hop_subintervals,
            p.stft_energy_floor,
        );
        let states = if p.states > 0 {
            p.states
        } else {
            kp.active.clamp(2, k)
        };
        // The seeded draws stay in joint order; the training itself runs per joint in parallel.
        let h = initial_model(states, p.codebook_size, &symbols, p, &mut rng);
        untrained.push(Untrained {
            joint: name.clone(),
            states,
            stft_key_points: kp.active,
            stft_columns: kp.columns,
            codebook: cb.codewords.clone(),
            codebook_distortion: distortion,
            symbols,
            hmm: h,
        });
    }
    let trained: Vec<Result<JointModel, LearnError>> = std::thread::scope(|s| {
        let handles: Vec<_> = untrained
            .into_iter()
            .map(|u| s.spawn(move || train_joint(u, p)))
            .collect();
        handles
            .into_iter()
            .map(|h| h.join().unwrap_or_else(|e| std::panic::resume_unwind(e)))
            .collect()
    });
    let mut joints = Vec::new();
    for t in trained {
        let t = t?;
        progress(&t.joint);
        joints.push(t);
    }
    let (mut composed, mut bands, mut medians, sync_demos, outvoted, composed_from) =
        match p.composition {
            // Seed 001: the per-joint preferences, bands and medians over the time-scaled copies.
            Composition::Preferred => {
                let composed: Vec<Vec<f64>> = joints
                    .iter()
                    .enumerate()
                    .map(|(j, m)| scaled[m.preferred_demo - 1][j].clone())
                    .collect();
                let (bands, medians) = (0..composed.len())
                    .map(|j| band_and_median(&scaled, j, p))
                    .unzip();
                let all: Vec<usize> = (1..=scaled.len()).collect();
                (composed, bands, medians, scaled, Vec::new(), all)
            }
            Composition::Aligned => {
                let paths: Vec<Vec<Vec<usize>>> =
                    joints.iter().map(|m| m.state_paths.clone()).collect();
                let states: Vec<usize> = joints.iter().map(|m| m.states).collect();
                let c = compose(
                    &demos.demos,
                    demos.fs,
                    &demos.joint_names,
                    &paths,
                    &states,
                    p,
                )?;
                let from = c.kept.iter().map(|r| r + 1).collect();
                // Algorithm 1 compares with the delays as demonstrated, not as aligned.
                let kept = c.kept.iter().map(|&r| demos.demos[r].clone()).collect();
                (c.composed, c.band, c.median, kept, c.outvoted, from)
            }
        };
    // Algorithm 1 on the composition, its band and median shifted with it.
    let length = composed[0].len();
    let sync = sync_indices(&demos.joint_names, p).map(|(shoulder, elbow)| {
        let r: SyncReport = synchronize(
            &mut composed,
            &sync_demos,
            &shoulder,
            elbow,
            p.onset_fraction,
        );
        for (j, (b, m)) in bands.iter_mut().zip(medians.iter_mut()).enumerate() {
            apply_shift(b, j, elbow, r.elbow_shift);
            apply_shift(m, j, elbow, r.elbow_shift);
        }
        SyncSeconds {
            demo_delay_s: r.demo_delay.map(|d| d / demos.fs),
            composed_delay_s: r.composed_delay.map(|d| d / demos.fs),
            elbow_shift_s: r.elbow_shift as f64 / demos.fs,
        }
    });
    // The aligned composition lasts the median duration; a shift by Algorithm 1 keeps it, the
    // whole composition brought back to its length (the delay scales with it).
    if p.composition == Composition::Aligned {
        for x in composed
            .iter_mut()
            .chain(bands.iter_mut())
            .chain(medians.iter_mut())
        {
            if x.len() != length {
                *x = crate::input::resample(x, length);
            }
        }
    }
    let left_out = outvoted.iter().filter(|o| !o.kept).count();
    let outvote_note = (left_out * 5 > demos.demos.len()).then(|| {
        format!(
            "{} of {} repetitions outvoted, more than one in five: each disagrees with the \
             majority of {} as its reason says",
            left_out,
            demos.demos.len(),
            composed_from.len()
        )
    });
    // Jerk minimization inside a band as wide as the demonstrations' own spread.
    let jp = JerkParams {
        knot_spacing_s: p.knot_spacing_s,
        checks_per_span: p.jerk_checks_per_span,
    };
    // One quadratic program per joint, solved and sampled in parallel.
    let n = composed[0].len();
    type Solved = (SmoothingReport, [Vec<f64>; 3]);
    let solved: Vec<Result<Solved, LearnError>> = std::thread::scope(|s| {
        let handles: Vec<_> = composed
            .iter()
            .zip(&bands)
            .zip(&medians)
            .zip(&demos.joint_names)
            .map(|(((x, band), median), name)| {
                let jp = &jp;
                s.spawn(move || {
                    let pull = (p.jerk_median_pull > 0.0).then_some(Pull {
                        target: median,
                        weight: p.jerk_median_pull,
                    });
                    let solution = min_jerk_in_band(x, band, pull.as_ref(), demos.fs, jp).map_err(
                        |source| LearnError::Smoothing {
                            joint: name.clone(),
                            source,
                        },
                    )?;
                    let mut sorted = band.clone();
                    sorted.sort_by(f64::total_cmp);
                    let samples = crate::trajectory::sample_spline(&solution.spline, demos.fs, n);
                    Ok((
                        SmoothingReport {
                            joint: name.clone(),
                            band_median_deg: sorted[sorted.len() / 2].to_degrees(),
                            band_max_deg: sorted[sorted.len() - 1].to_degrees(),
                            composed_jerk_integral: sampled_jerk_integral(x, demos.fs),
                            solution,
                        },
                        samples,
                    ))
                })
            })
            .collect();
        handles
            .into_iter()
            .map(|h| h.join().unwrap_or_else(|e| std::panic::resume_unwind(e)))
            .collect()
    });
    let mut trajectory = Trajectory {
        joint_names: demos.joint_names.clone(),
        fs: demos.fs,
        position: Vec::new(),
        velocity: Vec::new(),
        acceleration: Vec::new(),
    };
    let mut smoothing = Vec::new();
    for r in solved {
        let (report, [q, v, a]) = r?;
        smoothing.push(report);
        trajectory.position.push(q);
        trajectory.velocity.push(v);
        trajectory.acceleration.push(a);
    }
    Ok(Learned {
        method: Method::Hmm,
        trajectory,
        details: Details::Hmm(Box::new(HmmReport {
            mean_length,
            joints,
            sync,
            smoothing,
            composition: p.composition,
            composed_from,
            outvoted,
            outvote_note,
        })),
        settling: Settling::default(),
    })
}

/// For joint j at each sample of the time-scaled demonstrations: the jerk minimization's band
/// half-width (their standard deviation there times `jerk_band_std`, at least the floor: what the
/// demonstrator's own repetitions allow the trajectory to differ by) and their median.
pub fn band_and_median(
    scaled: &[Vec<Vec<f64>>],
    j: usize,
    p: &LearnParams,
) -> (Vec<f64>, Vec<f64>) {
    let n = scaled[0][j].len();
    let count = scaled.len() as f64;
    let floor = p.jerk_band_floor_deg.to_radians();
    let mut column = vec![0.0; scaled.len()];
    (0..n)
        .map(|i| {
            for (c, d) in column.iter_mut().zip(scaled) {
                *c = d[j][i];
            }
            let mean = column.iter().sum::<f64>() / count;
            let var = column.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / count;
            let median = median_of(&mut column);
            ((p.jerk_band_std * var.sqrt()).max(floor), median)
        })
        .unzip()
}

/// Integrated squared jerk of samples, by the third difference (for the report only).
fn sampled_jerk_integral(x: &[f64], fs: f64) -> f64 {
    let dt = 1.0 / fs;
    x.windows(4)
        .map(|w| ((w[3] - 3.0 * w[2] + 3.0 * w[1] - w[0]) / dt.powi(3)).powi(2) * dt)
        .sum()
}

/// Algorithm 1's joints by name; None when the input lacks them (synchronization is skipped).
pub fn sync_indices(names: &[String], p: &LearnParams) -> Option<(Vec<usize>, usize)> {
    let find = |n: &str| names.iter().position(|x| x == n);
    let shoulder = p
        .shoulder_joints
        .iter()
        .map(|n| find(n))
        .collect::<Option<Vec<_>>>()?;
    Some((shoulder, find(&p.elbow_joint)?))
}

/// TeP: one demonstration through the zero-phase Butterworth filter.
fn tep(demos: &Demos, p: &LearnParams) -> Result<Learned, LearnError> {
    let d = demos.demos.get(p.tep_demo - 1).ok_or(LearnError::TepDemo {
        want: p.tep_demo,
        have: demos.demos.len(),
    })?;
    let sections = butterworth_lowpass(p.tep_order, p.tep_cutoff_hz, demos.fs);
    let position = d.iter().map(|x| filtfilt(&sections, x)).collect();
    Ok(Learned {
        method: Method::Tep,
        trajectory: Trajectory::from_positions(demos.joint_names.clone(), demos.fs, position),
        details: Details::Tep { demo: p.tep_demo },
        settling: Settling::default(),
    })
}

/// Seed 002: per joint one polynomial in normalized time through all demonstrations, played over
/// the demonstrations' mean duration.
fn poly(demos: &Demos, p: &LearnParams) -> Result<Learned, LearnError> {
    let scaled = demos.time_scaled();
    let n = scaled[0][0].len();
    let duration = (n - 1) as f64 / demos.fs;
    let (mut orders, mut mse) = (Vec::new(), Vec::new());
    let mut tr = Trajectory {
        joint_names: demos.joint_names.clone(),
        fs: demos.fs,
        position: Vec::new(),
        velocity: Vec::new(),
        acceleration: Vec::new(),
    };
    for (j, name) in demos.joint_names.iter().enumerate() {
        // Each demonstration with its own normalized time (seed 002), not the time-scaled copy.
        let per_demo: Vec<Vec<f64>> = demos.demos.iter().map(|d| d[j].clone()).collect();
        let fit = fit_auto(&per_demo, p.poly_min_reduction, p.poly_max_order).ok_or_else(|| {
            LearnError::Poly {
                joint: name.clone(),
            }
        })?;
        let s_of = |i: usize| i as f64 / (n - 1) as f64;
        let pva: Vec<[f64; 3]> = (0..n).map(|i| fit.eval_derivatives(s_of(i))).collect();
        tr.position.push(pva.iter().map(|v| v[0]).collect());
        tr.velocity
            .push(pva.iter().map(|v| v[1] / duration).collect());
        tr.acceleration
            .push(pva.iter().map(|v| v[2] / (duration * duration)).collect());
        orders.push(fit.order());
        mse.push(fit.mse);
    }
    Ok(Learned {
        method: Method::Poly,
        trajectory: tr,
        details: Details::Poly { orders, mse },
        settling: Settling::default(),
    })
}

/// ProMP on the repetitions time-normalized to their median length; its mean over that length.
fn promp(demos: &Demos, p: &LearnParams) -> Learned {
    let reps = time_normalized(demos);
    let n = reps[0][0].len();
    let fit = ProMp::imitate(&reps, p.promp_weights);
    let (mean, std) = fit.mean_and_std(n);
    let band_median_deg = std
        .iter()
        .map(|s| median_of(&mut s.iter().map(|v| 2.0 * v.to_degrees()).collect::<Vec<_>>()))
        .collect();
    Learned {
        method: Method::Promp,
        trajectory: Trajectory::from_positions(demos.joint_names.clone(), demos.fs, mean),
        details: Details::Promp(Box::new(PrompReport {
            weights_per_joint: p.promp_weights,
            em_iterations: fit.iterations,
            variance: fit.variance,
            band_median_deg,
            std,
        })),
        settling: Settling::default(),
    }
}

/// A DMP fitted to the per-sample mean of the time-normalized repetitions, run open loop.
fn dmp(demos: &Demos, p: &LearnParams) -> Learned {
    let reps = time_normalized(demos);
    let n = reps[0][0].len();
    let mean: Vec<Vec<f64>> = (0..demos.joint_names.len())
        .map(|j| {
            (0..n)
                .map(|s| reps.iter().map(|r| r[j][s]).sum::<f64>() / reps.len() as f64)
                .collect()
        })
        .collect();
    let fit = Dmp::imitate(&mean, 1.0 / demos.fs, p.dmp_weights);
    let position = fit.open_loop();
    Learned {
        method: Method::Dmp,
        trajectory: Trajectory::from_positions(demos.joint_names.clone(), demos.fs, position),
        details: Details::Dmp {
            weights_per_joint: p.dmp_weights,
            samples: n,
        },
        settling: Settling::default(),
    }
}

/// GMR on (phase, q) of the time-normalized repetitions, each fitted at most
/// `gmr_samples_per_repetition` samples (a mixture of a few components gains nothing from
/// 1 kHz), the conditional mean at the median length. The angles are in degrees while it fits,
/// as a lab fits HuG-MP's recordings: `gmr`'s initial unit covariances are not invariant to
/// units, and in radians they are far wider than the movement (median fidelity on the 210
/// HuG-MP sets 4.44 deg fitted in radians, 3.79 in degrees).
fn gmr(demos: &Demos, p: &LearnParams) -> Learned {
    let reps = time_normalized(demos);
    let n = reps[0][0].len();
    let fit_len = n.min(p.gmr_samples_per_repetition);
    let sparse: Vec<Vec<Vec<f64>>> = reps
        .iter()
        .map(|r| {
            r.iter()
                .map(|x| {
                    let x: Vec<f64> = x.iter().map(|v| v.to_degrees()).collect();
                    crate::input::resample(&x, fit_len)
                })
                .collect()
        })
        .collect();
    let (degrees, _, em_iterations) = regress(&sparse, p.gmr_components, n);
    let position = degrees
        .into_iter()
        .map(|x| x.into_iter().map(f64::to_radians).collect())
        .collect();
    Learned {
        method: Method::Gmr,
        trajectory: Trajectory::from_positions(demos.joint_names.clone(), demos.fs, position),
        details: Details::Gmr {
            components: p.gmr_components,
            em_iterations,
            samples: fit_len,
        },
        settling: Settling::default(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Five reaches of four joints; demonstration `odd` gets an extra back-and-forth in the middle.
    fn reaches(odd: usize) -> Demos {
        let fs = 100.0;
        let mj = agree_model::spline::min_jerk;
        let demos = (0..5)
            .map(|n| {
                let len = 200 + 7 * n;
                (0..4)
                    .map(|j| {
                        (0..len)
                            .map(|i| {
                                let s = i as f64 / (len - 1) as f64;
                                let amp = 0.5 + 0.1 * j as f64 + 0.01 * n as f64;
                                let bump = if n == odd {
                                    0.25 * (-((s - 0.5) / 0.06).powi(2)).exp()
                                } else {
                                    0.0
                                };
                                amp * mj((s - 0.1 - 0.02 * j as f64) / 0.7) + bump
                            })
                            .collect()
                    })
                    .collect()
            })
            .collect();
        Demos {
            joint_names: agree_msgs::JOINT_NAMES
                .iter()
                .map(|s| s.to_string())
                .collect(),
            fs,
            demos,
            unusable: Vec::new(),
        }
    }

    /// From the code as of f193b30 (before issue 13's changes), per joint and demonstration.
    const GOLDEN_LOG_LIKELIHOODS: [[f64; 5]; 4] = [
        [
            -15.72728583271752,
            -25.71800728372821,
            -14.733833472017771,
            -14.115990052852952,
            -14.116000608145649,
        ],
        [
            -16.16265743426927,
            -26.242069874479125,
            -14.491209682740074,
            -14.491209682740074,
            -14.491209682740074,
        ],
        [
            -15.405596922739965,
            -21.664456687186163,
            -14.124813587799693,
            -13.837269447495785,
            -13.837269447495785,
        ],
        [
            -15.810343826016952,
            -23.12933004093171,
            -15.810343826016952,
            -15.985038800890377,
            -15.985038800890377,
        ],
    ];

    fn hmm_report(l: &Learned) -> &HmmReport {
        match &l.details {
            Details::Hmm(h) => h,
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn the_odd_demonstration_is_never_preferred() {
        let p = crate::config::default_learn_params();
        for odd in [0, 2, 4] {
            let l = learn(&reaches(odd), Method::Hmm, &p, &mut |_| {}).unwrap();
            for j in &hmm_report(&l).joints {
                assert_ne!(
                    j.preferred_demo,
                    odd + 1,
                    "joint {}: {:?}",
                    j.joint,
                    j.log_likelihood
                );
            }
        }
    }

    #[test]
    fn deterministic_for_a_seed_and_from_rest_to_rest() {
        let d = reaches(1);
        let p = LearnParams {
            composition: Composition::Preferred,
            ..crate::config::default_learn_params()
        };
        let a = learn(&d, Method::Hmm, &p, &mut |_| {}).unwrap();
        let b = learn(&d, Method::Hmm, &p, &mut |_| {}).unwrap();
        assert_eq!(a, b);
        let t = &a.trajectory;
        assert!(t.starts_and_ends_at_rest(1e-9, 1e-9));
        // Seed 001's composition: jerk minimization keeps the composed end points, the
        // preferred demonstrations' ends.
        for (j, m) in hmm_report(&a).joints.iter().enumerate() {
            let demo = &d.demos[m.preferred_demo - 1][j];
            assert!((t.position[j][0] - demo[0]).abs() < 1e-12);
            assert!((t.position[j][t.len() - 1] - demo[demo.len() - 1]).abs() < 1e-12);
        }
        // Every method ends at rest after settling.
        for m in Method::ALL {
            let l = learn(&d, m, &p, &mut |_| {}).unwrap();
            assert!(
                l.trajectory
                    .starts_and_ends_at_rest(p.rest_velocity, p.rest_acceleration),
                "{}",
                m.name()
            );
        }
    }

    #[test]
    fn the_aligned_composition_ends_at_the_median_and_lasts_the_median() {
        let d = reaches(2);
        let p = crate::config::default_learn_params();
        assert_eq!(p.composition, Composition::Aligned);
        let l = learn(&d, Method::Hmm, &p, &mut |_| {}).unwrap();
        let t = &l.trajectory;
        assert!(t.starts_and_ends_at_rest(1e-9, 1e-9));
        let mut lengths: Vec<usize> = d.demos.iter().map(|x| x[0].len()).collect();
        lengths.sort();
        assert_eq!(t.len(), lengths[2]);
        for j in 0..4 {
            let mut ends: Vec<f64> = d.demos.iter().map(|x| x[j][x[j].len() - 1]).collect();
            let mut starts: Vec<f64> = d.demos.iter().map(|x| x[j][0]).collect();
            let (end, start) = (median_of(&mut ends), median_of(&mut starts));
            assert!(
                (t.position[j][t.len() - 1] - end).abs() < 1e-12,
                "joint {j}"
            );
            assert!((t.position[j][0] - start).abs() < 1e-12, "joint {j}");
        }
        // The odd demonstration's extra back-and-forth is not in the result: the elbow at mid
        // movement stays within 2 deg of the four others' median there.
        let mid = |x: &[f64]| x[x.len() / 2];
        let mut others: Vec<f64> = (0..5)
            .filter(|&n| n != 2)
            .map(|n| mid(&d.demos[n][3]))
            .collect();
        let want = median_of(&mut others);
        assert!(
            (mid(&t.position[3]) - want).abs() < 2f64.to_radians(),
            "{} vs {want}",
            mid(&t.position[3])
        );
    }

    #[test]
    fn a_repetition_that_ends_elsewhere_is_outvoted_and_named() {
        let mut d = reaches(9);
        // Repetition 4 stops 25 deg short on shoulder flexion.
        let x = &mut d.demos[3][1];
        let n = x.len();
        for (i, v) in x.iter_mut().enumerate() {
            *v -= 25f64.to_radians() * agree_model::spline::min_jerk(i as f64 / (n - 1) as f64);
        }
        let l = learn(
            &d,
            Method::Hmm,
            &crate::config::default_learn_params(),
            &mut |_| {},
        )
        .unwrap();
        let h = hmm_report(&l);
        assert_eq!(h.composed_from, [1, 2, 3, 5]);
        assert_eq!(h.outvoted.len(), 1);
        assert_eq!(h.outvoted[0].demo, 4);
        assert!(
            h.outvoted[0].reason.contains("end at shoulder_flexion"),
            "{}",
            h.outvoted[0].reason
        );
        assert_eq!(l.learned_from(5), [0, 1, 2, 4]);
        assert!(h.outvote_note.is_none());
    }

    #[test]
    fn two_groups_without_a_majority_are_refused_naming_them() {
        let mut d = reaches(9);
        d.demos.truncate(4);
        for r in [0, 1] {
            let x = &mut d.demos[r][3];
            let n = x.len();
            for (i, v) in x.iter_mut().enumerate() {
                *v += 30f64.to_radians() * agree_model::spline::min_jerk(i as f64 / (n - 1) as f64);
            }
        }
        let e = learn(
            &d,
            Method::Hmm,
            &crate::config::default_learn_params(),
            &mut |_| {},
        )
        .unwrap_err()
        .to_string();
        assert!(e.starts_with("no majority among the 4 repetitions (2 agree): repetitions 3, 4 end at elbow_flexion"), "{e}");
        assert!(
            e.contains("and repetitions 1, 2 end at elbow_flexion"),
            "{e}"
        );
        // Seed 001's composition learns it, as the paper would.
        let p = LearnParams {
            composition: Composition::Preferred,
            ..crate::config::default_learn_params()
        };
        assert!(learn(&d, Method::Hmm, &p, &mut |_| {}).is_ok());
    }

    /// The trained models' forward log-likelihoods, to the last bit, as the HMM code gave them
    /// when they were checked against an independent implementation (hmmlearn, to 1e-15): any
    /// change to the recursions that alters their arithmetic shows here.
    #[test]
    fn forward_log_likelihoods_are_unchanged() {
        let l = learn(
            &reaches(1),
            Method::Hmm,
            &crate::config::default_learn_params(),
            &mut |_| {},
        )
        .unwrap();
        let got: Vec<Vec<f64>> = hmm_report(&l)
            .joints
            .iter()
            .map(|j| j.log_likelihood.clone())
            .collect();
        let golden: Vec<Vec<f64>> = GOLDEN_LOG_LIKELIHOODS.iter().map(|r| r.to_vec()).collect();
        if got != golden {
            panic!("log-likelihoods changed: {got:?}");
        }
    }

    #[test]
    fn a_different_seed_trains_from_a_different_start() {
        let d = reaches(3);
        let p = crate::config::default_learn_params();
        let a = learn(&d, Method::Hmm, &p, &mut |_| {}).unwrap();
        let b = learn(&d, Method::Hmm, &LearnParams { seed: 9, ..p }, &mut |_| {}).unwrap();
        assert_ne!(hmm_report(&a).joints[0].b, hmm_report(&b).joints[0].b);
    }

    /// What the node publishes in LearnedTrajectory.method is one of the message's constants.
    #[test]
    fn every_method_has_its_message_constant() {
        use agree_msgs::agree_msgs::msg::LearnedTrajectory as L;
        let constants = [
            L::METHOD_HMM,
            L::METHOD_TEP,
            L::METHOD_POLY,
            L::METHOD_PROMP,
            L::METHOD_DMP,
            L::METHOD_GMR,
        ];
        for m in Method::ALL {
            assert!(constants.contains(&m.name()), "{m}");
        }
    }

    #[test]
    fn bad_parameters_are_named() {
        let d = reaches(0);
        let p = LearnParams {
            codebook_size: 12,
            ..crate::config::default_learn_params()
        };
        let e = learn(&d, Method::Hmm, &p, &mut |_| {}).unwrap_err();
        assert_eq!(
            e.to_string(),
            "learner.codebook_size: 12 must be a power of two"
        );
    }
}
