//! The statistics of an active assessment (seed 000: the patient's range and speed "recorded by
//! motion sensors"): for each joint and direction the patient moved as far as they comfortably
//! could, a few repetitions each, then as fast; from those repetitions, the active range's edges
//! and the hand speed V_m, each with how it was derived, or why it could not be.
//!
//! Robust by construction, so that one bad sample or one bad repetition does not move a limit:
//! - a repetition's extreme is the farthest posture held for [`HELD_S`] (a running median over
//!   that span): a glitch or a transient overshoot shorter than half of it does not count;
//! - an edge is the median of the repetitions' extremes (of an even count, the one nearer the
//!   range's inside): one overshoot or one repetition cut short among three moves it to the next
//!   repetition's value, not beyond.

use crate::Repetition;

/// Samples in the running median that screens glitches from the positions a hand speed is
/// computed from: 5 ms at 1 kHz.
pub const GLITCH_WINDOW: usize = 5;

/// How long a posture must be held to count as reached, s: the running median of an edge spans
/// it, so a transient overshoot of the approach (or a glitch) shorter than half of it does not
/// count.
pub const HELD_S: f64 = 0.1;

/// Repetitions an edge or V_m needs to be robust to one bad repetition.
pub const ROBUST_REPETITIONS: usize = 3;

/// A repetition whose extreme lies this far from its edge (rad, 10 deg) is named as outvoted:
/// cut short, or an overshoot held.
pub const OUTVOTED_RAD: f64 = 10.0 * std::f64::consts::PI / 180.0;

/// Which end of a joint's range a movement goes toward.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum End {
    Min,
    Max,
}

/// What the patient was asked to do in a repetition.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Effort {
    /// As far as comfortable.
    Far,
    /// As fast as comfortable.
    Fast,
}

/// One prompted repetition and the joint states recorded over it.
#[derive(Debug, Clone, PartialEq)]
pub struct Trial {
    pub joint: usize,
    pub toward: End,
    pub effort: Effort,
    pub samples: Repetition,
}

/// One end of a joint's active range.
#[derive(Debug, Clone, PartialEq)]
pub struct Edge {
    /// rad.
    pub value: f64,
    /// The repetitions it was taken from.
    pub repetitions: usize,
    /// Largest minus smallest repetition extreme, rad.
    pub spread: f64,
    /// The posture (rad, every joint) of the repetition whose extreme is the edge, at that
    /// extreme: where the limiting posture of Eq. 1-2 comes from.
    pub posture: Vec<f64>,
    /// How it was derived, in words.
    pub derivation: String,
}

/// The hand speed the patient reaches (seed 000's V_m).
#[derive(Debug, Clone, PartialEq)]
pub struct Speed {
    /// The fastest movement's median peak hand speed over its fast repetitions, m/s.
    pub peak: f64,
    /// That movement's mean hand speed while moving (above a tenth of the peak), m/s.
    pub mean: f64,
    pub repetitions: usize,
    pub derivation: String,
}

/// What an assessment measured, and what it could not.
#[derive(Debug, Clone, PartialEq)]
pub struct Assessment {
    /// `[min, max]` per joint; `None` where no repetition measured it.
    pub edges: Vec<[Option<Edge>; 2]>,
    pub speed: Option<Speed>,
    /// Every value not measured or measured from fewer than [`ROBUST_REPETITIONS`] repetitions,
    /// in words naming the joint (or the speed).
    pub gaps: Vec<String>,
}

impl Assessment {
    pub fn edge(&self, joint: usize, end: End) -> Option<&Edge> {
        self.edges.get(joint)?[end as usize].as_ref()
    }
}

/// The running median of `x` over `window` samples (shorter at the ends).
pub fn running_median(x: &[f64], window: usize) -> Vec<f64> {
    let half = window / 2;
    let mut buf = Vec::with_capacity(window);
    (0..x.len())
        .map(|i| {
            buf.clear();
            buf.extend_from_slice(&x[i.saturating_sub(half)..(i + half + 1).min(x.len())]);
            buf.sort_by(f64::total_cmp);
            buf[buf.len() / 2]
        })
        .collect()
}

/// The median of `values` sorted toward the range's inside first; of an even count, the middle
/// value nearer the inside. `None` for no values.
fn inner_median(values: &mut [f64], toward: End) -> Option<f64> {
    if values.is_empty() {
        return None;
    }
    values.sort_by(f64::total_cmp);
    if toward == End::Max {
        values.reverse();
    }
    // Sorted from the farthest to the innermost: the lower middle of an even count is inner.
    Some(values[values.len() / 2])
}

/// Samples in [`HELD_S`] at the repetition's mean sample period, odd, at least
/// [`GLITCH_WINDOW`].
fn held_window(r: &Repetition) -> usize {
    let n = r.time.len();
    if n < 2 {
        return GLITCH_WINDOW;
    }
    let period = (r.time[n - 1] - r.time[0]) / (n - 1) as f64;
    let w = (HELD_S / period).round();
    if !w.is_finite() || w < GLITCH_WINDOW as f64 {
        return GLITCH_WINDOW;
    }
    (w as usize).min(n) | 1
}

/// The farthest glitch-free sample of joint `j` toward `toward`: (its index, its value).
fn extreme(r: &Repetition, j: usize, toward: End) -> Option<(usize, f64)> {
    let clean = running_median(&r.joint(j), held_window(r));
    let better = |a: f64, b: f64| match toward {
        End::Max => a > b,
        End::Min => a < b,
    };
    clean
        .iter()
        .enumerate()
        .filter(|(_, v)| v.is_finite())
        .fold(None, |best: Option<(usize, f64)>, (i, &v)| match best {
            Some((_, b)) if !better(v, b) => best,
            _ => Some((i, v)),
        })
}

/// Half the baseline of the central differences that give joint rates, s. An encoder count
/// (0.003 rad at 2048 per turn) over 1 ms would be 3 rad/s of noise; over 100 ms it is 0.03
/// rad/s, while a minimum-jerk movement of duration T loses 2.7 (h/T)^2 of its peak (1 % at
/// T = 0.5 s).
pub const SPEED_HALF_BASELINE_S: f64 = 0.05;

/// Hand speed along a repetition (m/s), from glitch-screened positions and central differences
/// over +-[`SPEED_HALF_BASELINE_S`] (shorter at the ends).
fn hand_speeds(r: &Repetition, hand_speed: &dyn Fn(&[f64], &[f64]) -> f64) -> Vec<f64> {
    let joints = r.position.first().map_or(0, Vec::len);
    let clean: Vec<Vec<f64>> = (0..joints)
        .map(|j| running_median(&r.joint(j), GLITCH_WINDOW))
        .collect();
    let t = &r.time;
    (0..t.len())
        .map(|i| {
            let a = t.partition_point(|&x| x < t[i] - SPEED_HALF_BASELINE_S);
            let b = t.partition_point(|&x| x <= t[i] + SPEED_HALF_BASELINE_S) - 1;
            let dt = t[b] - t[a];
            if b <= a || dt <= 0.0 {
                return 0.0;
            }
            let q: Vec<f64> = clean.iter().map(|x| x[i]).collect();
            let qd: Vec<f64> = clean.iter().map(|x| (x[b] - x[a]) / dt).collect();
            hand_speed(&q, &qd)
        })
        .collect()
}

/// V_m: per movement (a joint toward one end), the median of its fast repetitions' peak hand
/// speeds (of an even count the slower middle: V_m caps the exercises' speed); then the fastest
/// movement's. A movement from fewer than [`ROBUST_REPETITIONS`] repetitions is a gap.
fn fastest_movement(
    trials: &[Trial],
    joint_names: &[String],
    hand_speed: &dyn Fn(&[f64], &[f64]) -> f64,
    gaps: &mut Vec<String>,
) -> Option<Speed> {
    let mut best: Option<Speed> = None;
    for (j, name) in joint_names.iter().enumerate() {
        for toward in [End::Min, End::Max] {
            let reps: Vec<(f64, f64)> = trials
                .iter()
                .filter(|t| t.joint == j && t.toward == toward && t.effort == Effort::Fast)
                .filter_map(|t| {
                    let v = hand_speeds(&t.samples, hand_speed);
                    let peak = v
                        .iter()
                        .cloned()
                        .filter(|x| x.is_finite())
                        .fold(0.0, f64::max);
                    let moving: Vec<f64> = v.into_iter().filter(|x| *x > 0.1 * peak).collect();
                    (peak > 0.0).then(|| (peak, moving.iter().sum::<f64>() / moving.len() as f64))
                })
                .collect();
            let mut peaks: Vec<f64> = reps.iter().map(|(p, _)| *p).collect();
            let Some(peak) = inner_median(&mut peaks, End::Max) else {
                continue;
            };
            let end = if toward == End::Max { "max" } else { "min" };
            if reps.len() < ROBUST_REPETITIONS {
                gaps.push(format!(
                    "hand speed toward {name} {end}: from {} fast repetition(s), fewer than the \
                     {ROBUST_REPETITIONS} that outvote a bad one",
                    reps.len()
                ));
            }
            if best.as_ref().is_some_and(|b| b.peak >= peak) {
                continue;
            }
            best = Some(Speed {
                peak,
                mean: reps.iter().map(|(_, m)| m).sum::<f64>() / reps.len() as f64,
                repetitions: reps.len(),
                derivation: format!(
                    "the fastest movement (toward {name} {end}): median of its {} fast \
                     repetitions' peak hand speed (positions after a {GLITCH_WINDOW}-sample \
                     running median, central differences over +-{SPEED_HALF_BASELINE_S} s)",
                    reps.len()
                ),
            });
        }
    }
    best
}

/// The assessment of `trials` for `joint_names` (their order is the trials' joint indices).
/// `hand_speed(q, qd)` is the arm model's hand speed, m/s.
pub fn assess(
    trials: &[Trial],
    joint_names: &[String],
    hand_speed: &dyn Fn(&[f64], &[f64]) -> f64,
) -> Assessment {
    let mut gaps = Vec::new();
    let few = |n: usize| {
        format!("{n} repetition(s), fewer than the {ROBUST_REPETITIONS} that outvote a bad one")
    };
    let edges = joint_names
        .iter()
        .enumerate()
        .map(|(j, name)| {
            [End::Min, End::Max].map(|toward| {
                let end = if toward == End::Max { "max" } else { "min" };
                let reached: Vec<(f64, Vec<f64>, u32)> = trials
                    .iter()
                    .filter(|t| t.joint == j && t.toward == toward && t.effort == Effort::Far)
                    .filter_map(|t| {
                        let (i, v) = extreme(&t.samples, j, toward)?;
                        Some((v, t.samples.position[i].clone(), t.samples.rep))
                    })
                    .collect();
                let mut values: Vec<f64> = reached.iter().map(|(v, _, _)| *v).collect();
                let Some(value) = inner_median(&mut values, toward) else {
                    gaps.push(format!("{name} {end}: not measured (no repetition)"));
                    return None;
                };
                if reached.len() < ROBUST_REPETITIONS {
                    gaps.push(format!("{name} {end}: from {}", few(reached.len())));
                }
                let spread = values[0] - values[values.len() - 1];
                let posture = reached
                    .iter()
                    .find(|(v, _, _)| *v == value)
                    .map(|(_, p, _)| p.clone())
                    .unwrap_or_default();
                for (v, _, rep) in &reached {
                    let past = match toward {
                        End::Max => v - value,
                        End::Min => value - v,
                    };
                    if past.abs() > OUTVOTED_RAD {
                        gaps.push(format!(
                            "{name} {end}: trial {rep} {} {:.1} deg {} the edge, outvoted",
                            if past < 0.0 { "stopped" } else { "went" },
                            past.abs().to_degrees(),
                            if past < 0.0 { "short of" } else { "past" },
                        ));
                    }
                }
                Some(Edge {
                    value,
                    repetitions: reached.len(),
                    spread: spread.abs(),
                    derivation: format!(
                        "median of {} repetitions' farthest {end} held for {HELD_S} s (a running \
                         median over that span), spread {:.1} deg",
                        reached.len(),
                        spread.abs().to_degrees()
                    ),
                    posture,
                })
            })
        })
        .collect();
    let speed = fastest_movement(trials, joint_names, hand_speed, &mut gaps);
    if speed.is_none() {
        gaps.push("hand speed: not measured (no fast repetition that moved)".into());
    }
    Assessment { edges, speed, gaps }
}

#[cfg(test)]
mod tests {
    use super::*;

    const RATE: f64 = 1000.0;

    /// A move of joint `j` from 0 to `to` (rad) by minimum jerk over `t` s, held 0.5 s, back.
    fn reach(j: usize, to: f64, t: f64) -> Repetition {
        let n = ((2.0 * t + 0.5) * RATE) as usize;
        let mut r = Repetition {
            rep: 1,
            time: Vec::new(),
            position: Vec::new(),
        };
        for i in 0..n {
            let s = i as f64 / RATE;
            let u = if s < t {
                s / t
            } else if s < t + 0.5 {
                1.0
            } else {
                1.0 - (s - t - 0.5) / t
            };
            let mut q = vec![0.1, -0.2, 0.0, 0.3];
            q[j] += to * (10.0 * u.powi(3) - 15.0 * u.powi(4) + 6.0 * u.powi(5));
            r.time.push(s);
            r.position.push(q);
        }
        r
    }

    fn trial(j: usize, toward: End, effort: Effort, samples: Repetition) -> Trial {
        Trial {
            joint: j,
            toward,
            effort,
            samples,
        }
    }

    fn names() -> Vec<String> {
        ["a", "b", "c", "d"].map(String::from).to_vec()
    }

    /// A lever of 0.5 m on every joint, summed: enough geometry to check the speed.
    fn lever(_q: &[f64], qd: &[f64]) -> f64 {
        0.5 * qd.iter().map(|v| v * v).sum::<f64>().sqrt()
    }

    #[test]
    fn a_glitch_and_an_overshoot_do_not_move_an_edge() {
        let mut glitched = reach(1, 0.8, 1.0);
        glitched.position[700][1] = 2.5; // one sample of a bad encoder read
        glitched.position[701][1] = -2.5;
        // One repetition goes 0.3 rad too far and holds there: the median outvotes it.
        let trials = vec![
            trial(1, End::Max, Effort::Far, glitched),
            trial(1, End::Max, Effort::Far, reach(1, 1.1, 1.0)),
            trial(1, End::Max, Effort::Far, reach(1, 0.78, 1.0)),
        ];
        let a = assess(&trials, &names(), &lever);
        let e = a.edge(1, End::Max).unwrap();
        assert!((e.value - (-0.2 + 0.8)).abs() < 1e-9, "{}", e.value);
        assert_eq!(e.repetitions, 3);
        assert!((e.spread - 0.32).abs() < 1e-9);
        assert!((e.posture[1] - e.value).abs() < 1e-12 && e.posture[0] == 0.1);
        // Every other edge and the speed are reported missing, by name.
        assert!(a.edge(1, End::Min).is_none() && a.edge(0, End::Max).is_none());
        assert!(a
            .gaps
            .iter()
            .any(|g| g == "b min: not measured (no repetition)"));
        assert!(a
            .gaps
            .iter()
            .any(|g| g.starts_with("hand speed: not measured")));
        // The held overshoot is named; the glitch is not even seen.
        let b_max: Vec<_> = a.gaps.iter().filter(|g| g.starts_with("b max")).collect();
        assert_eq!(
            b_max,
            ["b max: trial 1 went 17.2 deg past the edge, outvoted"]
        );
        assert_eq!(a.gaps.len(), 7 + 1 + 1);
    }

    #[test]
    fn a_repetition_cut_short_gives_way_and_two_give_the_inner_one() {
        let trials = vec![
            trial(3, End::Min, Effort::Far, reach(3, -0.9, 1.2)),
            trial(3, End::Min, Effort::Far, reach(3, -0.2, 0.3)),
            trial(3, End::Min, Effort::Far, reach(3, -0.85, 1.1)),
        ];
        let a = assess(&trials, &names(), &lever);
        assert!((a.edge(3, End::Min).unwrap().value - (0.3 - 0.85)).abs() < 1e-9);
        assert!(a
            .gaps
            .contains(&"d min: trial 1 stopped 37.2 deg short of the edge, outvoted".into()));
        let two = assess(&[trials[0].clone(), trials[2].clone()], &names(), &lever);
        let e = two.edge(3, End::Min).unwrap();
        // Of two, the one nearer the inside: the range is not widened on one repetition.
        assert!((e.value - (0.3 - 0.85)).abs() < 1e-9);
        assert!(two
            .gaps
            .iter()
            .any(|g| g.starts_with("d min: from 2 repetition(s)")));
    }

    #[test]
    fn the_hand_speed_is_the_median_fast_peak() {
        // Minimum jerk peaks at 1.875 amplitude / duration; on a 0.5 m lever.
        let trials: Vec<Trial> = [0.8, 0.6, 1.0]
            .iter()
            .map(|&t| trial(0, End::Max, Effort::Fast, reach(0, 0.6, t)))
            .collect();
        // A slower movement of another joint, from two repetitions: a gap, not V_m.
        let mut trials = trials;
        for t in [1.5, 1.8] {
            trials.push(trial(2, End::Min, Effort::Fast, reach(2, -0.6, t)));
        }
        let a = assess(&trials, &names(), &lever);
        let s = a.speed.unwrap();
        // Less the central differences' 2.7 (h / T)^2 = 1 %.
        let expect = 0.5 * 1.875 * 0.6 / 0.8;
        assert!(
            (s.peak - expect).abs() < 0.02 * expect,
            "{} vs {expect}",
            s.peak
        );
        assert!(s.mean > 0.4 * s.peak && s.mean < s.peak);
        assert_eq!(s.repetitions, 3);
        assert!(s
            .derivation
            .starts_with("the fastest movement (toward a max)"));
        let speed_gaps: Vec<_> = a
            .gaps
            .iter()
            .filter(|g| g.starts_with("hand speed"))
            .collect();
        assert_eq!(speed_gaps.len(), 1);
        assert!(speed_gaps[0].starts_with("hand speed toward c min: from 2"));
    }

    #[test]
    fn the_running_median_keeps_steps_and_drops_spikes() {
        let x = [0.0, 0.0, 9.0, 0.0, 0.0, 1.0, 1.0, 1.0, 1.0];
        assert_eq!(
            running_median(&x, 5),
            vec![0.0, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0, 1.0, 1.0]
        );
    }
}
