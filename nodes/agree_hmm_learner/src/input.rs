//! Demonstrations as the learner takes them: uniformly sampled joint trajectories, checked once.

use agree_data::DemoSet;

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum InputError {
    #[error("need at least 2 demonstrations, got {0}")]
    TooFew(usize),
    #[error("demonstration {demo} has {got} joints, demonstration 1 has {expected}")]
    JointCount {
        demo: usize,
        expected: usize,
        got: usize,
    },
    #[error(
        "demonstration {demo}, joint {joint}, sample {sample}: {value} is not a finite number"
    )]
    NotFinite {
        demo: usize,
        joint: String,
        sample: usize,
        value: f64,
    },
    #[error("demonstration {demo} has {samples} samples: at least {min} are needed ({what})")]
    TooShort {
        demo: usize,
        samples: usize,
        min: usize,
        what: &'static str,
    },
    #[error("demonstration {demo} does not move: every joint is constant")]
    Constant { demo: usize },
    #[error("demonstration {demo}: sample times must increase strictly (sample {sample})")]
    Time { demo: usize, sample: usize },
    #[error("fewer than 2 demonstrations are left after screening: {0}")]
    Screened(String),
    #[error("there are no joint names")]
    NoJoints,
}

/// N demonstrations of J joints, all at one sampling rate. `demos[n][j]` = joint j of demo n (rad).
/// Demonstration numbers in errors and reports are 1-based, as in the HuG-MP `rep` column.
#[derive(Debug, Clone, PartialEq)]
pub struct Demos {
    pub joint_names: Vec<String>,
    pub fs: f64,
    pub demos: Vec<Vec<Vec<f64>>>,
}

impl Demos {
    /// Check everything the learner relies on; `min_samples` is the subinterval count.
    pub fn validate(&self, min_samples: usize) -> Result<(), InputError> {
        let j = self.joint_names.len();
        if j == 0 {
            return Err(InputError::NoJoints);
        }
        if self.demos.len() < 2 {
            return Err(InputError::TooFew(self.demos.len()));
        }
        for (n, d) in self.demos.iter().enumerate() {
            if d.len() != j {
                return Err(InputError::JointCount {
                    demo: n + 1,
                    expected: j,
                    got: d.len(),
                });
            }
            let samples = d[0].len();
            if d.iter().any(|x| x.len() != samples) {
                return Err(InputError::JointCount {
                    demo: n + 1,
                    expected: j,
                    got: d.iter().filter(|x| x.len() == samples).count(),
                });
            }
            if samples < min_samples.max(5) {
                return Err(InputError::TooShort {
                    demo: n + 1,
                    samples,
                    min: min_samples.max(5),
                    what: "one per subinterval, and 5 for the jerk",
                });
            }
            for (k, x) in d.iter().enumerate() {
                if let Some((s, v)) = x.iter().enumerate().find(|(_, v)| !v.is_finite()) {
                    return Err(InputError::NotFinite {
                        demo: n + 1,
                        joint: self.joint_names[k].clone(),
                        sample: s,
                        value: *v,
                    });
                }
            }
            let moves = d.iter().any(|x| {
                let (lo, hi) = x
                    .iter()
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| {
                        (l.min(*v), h.max(*v))
                    });
                hi - lo > 1e-9
            });
            if !moves {
                return Err(InputError::Constant { demo: n + 1 });
            }
        }
        Ok(())
    }

    /// From repetitions with their own sample times: the rate is the median sample rate of all
    /// repetitions, and each repetition is resampled onto that grid (linear interpolation) when its
    /// samples are not already evenly spaced.
    pub fn from_demoset(set: &DemoSet) -> Result<Demos, InputError> {
        let j = set.joint_names.len();
        let mut dts = Vec::new();
        for (n, r) in set.repetitions.iter().enumerate() {
            if let Some(s) = r
                .time
                .windows(2)
                .position(|w| w[1].partial_cmp(&w[0]) != Some(std::cmp::Ordering::Greater))
            {
                return Err(InputError::Time {
                    demo: n + 1,
                    sample: s + 1,
                });
            }
            if let Some(row) = r.position.iter().find(|row| row.len() != j) {
                return Err(InputError::JointCount {
                    demo: n + 1,
                    expected: j,
                    got: row.len(),
                });
            }
            dts.extend(r.time.windows(2).map(|w| w[1] - w[0]));
        }
        dts.sort_by(f64::total_cmp);
        let fs = dts.get(dts.len() / 2).map_or(1.0, |dt| 1.0 / dt);
        // Times written with a few decimals give 99.9999... Hz: snap to the integer rate.
        let fs = if (fs - fs.round()).abs() < 1e-6 * fs {
            fs.round()
        } else {
            fs
        };
        let demos = set
            .repetitions
            .iter()
            .map(|r| {
                let uniform = r
                    .time
                    .windows(2)
                    .all(|w| ((w[1] - w[0]) * fs - 1.0).abs() < 1e-3);
                (0..j)
                    .map(|k| {
                        let x = r.joint(k);
                        if uniform || r.time.len() < 2 {
                            x
                        } else {
                            resample_at(&r.time, &x, fs)
                        }
                    })
                    .collect()
            })
            .collect();
        Ok(Demos {
            joint_names: set.joint_names.clone(),
            fs,
            demos,
        })
    }

    /// Samples in demonstration n.
    pub fn len(&self, n: usize) -> usize {
        self.demos[n].first().map_or(0, |x| x.len())
    }

    /// Every demonstration resampled to the mean length (seed 001: time scaling to T_mean).
    pub fn time_scaled(&self) -> Vec<Vec<Vec<f64>>> {
        let total: usize = (0..self.demos.len()).map(|n| self.len(n)).sum();
        let mean = (total as f64 / self.demos.len() as f64).round() as usize;
        self.demos
            .iter()
            .map(|d| d.iter().map(|x| resample(x, mean)).collect())
            .collect()
    }
}

/// A demonstration left out by [`Demos::screen`], numbered from 1 in the input.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Excluded {
    pub demo: usize,
    pub reason: String,
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

impl Demos {
    /// Leave out repetitions that are not the exercise: a duration outside [min_ratio, max_ratio]
    /// times the median, or a start or end posture further than `max_dev` (rad) from the median
    /// posture on some joint. Returns the kept demonstrations, their input numbers (1-based) and
    /// the reasons for the others.
    pub fn screen(
        &self,
        min_ratio: f64,
        max_ratio: f64,
        max_dev: f64,
    ) -> (Demos, Vec<usize>, Vec<Excluded>) {
        let n = self.demos.len();
        let med_len = median((0..n).map(|k| self.len(k) as f64).collect());
        let joints = self.joint_names.len();
        let med_at = |j: usize, last: bool| {
            median(
                self.demos
                    .iter()
                    .map(|d| if last { d[j][d[j].len() - 1] } else { d[j][0] })
                    .collect(),
            )
        };
        let starts: Vec<f64> = (0..joints).map(|j| med_at(j, false)).collect();
        let ends: Vec<f64> = (0..joints).map(|j| med_at(j, true)).collect();
        let (mut kept, mut numbers, mut excluded) = (Vec::new(), Vec::new(), Vec::new());
        for (k, d) in self.demos.iter().enumerate() {
            let ratio = self.len(k) as f64 / med_len;
            let mut reason = None;
            if ratio < min_ratio || ratio > max_ratio {
                reason = Some(format!(
                    "lasts {:.2} s, {:.0} % of the median {:.2} s",
                    (self.len(k) - 1) as f64 / self.fs,
                    ratio * 100.0,
                    (med_len - 1.0) / self.fs
                ));
            }
            for j in 0..joints {
                if reason.is_some() {
                    break;
                }
                for (what, x, m) in [
                    ("starts", d[j][0], starts[j]),
                    ("ends", d[j][d[j].len() - 1], ends[j]),
                ] {
                    if (x - m).abs() > max_dev {
                        reason = Some(format!(
                            "{what} {:.0} deg from the median {} posture",
                            (x - m).abs().to_degrees(),
                            self.joint_names[j]
                        ));
                        break;
                    }
                }
            }
            match reason {
                Some(reason) => excluded.push(Excluded {
                    demo: k + 1,
                    reason,
                }),
                None => {
                    kept.push(d.clone());
                    numbers.push(k + 1);
                }
            }
        }
        let out = Demos {
            joint_names: self.joint_names.clone(),
            fs: self.fs,
            demos: kept,
        };
        (out, numbers, excluded)
    }
}

/// Linear resampling of x to n samples spanning the same interval (first and last kept).
pub fn resample(x: &[f64], n: usize) -> Vec<f64> {
    if x.len() == n || x.len() < 2 || n < 2 {
        return if n == x.len() {
            x.to_vec()
        } else {
            vec![x.first().copied().unwrap_or(0.0); n]
        };
    }
    let scale = (x.len() - 1) as f64 / (n - 1) as f64;
    (0..n)
        .map(|i| {
            let pos = i as f64 * scale;
            let k = (pos.floor() as usize).min(x.len() - 2);
            let f = pos - k as f64;
            x[k] * (1.0 - f) + x[k + 1] * f
        })
        .collect()
}

/// Values at t = t0, t0 + 1/fs, ... up to the last time, by linear interpolation.
fn resample_at(time: &[f64], x: &[f64], fs: f64) -> Vec<f64> {
    let t0 = time[0];
    // The epsilon keeps a last sample that rounding would lose (0.05 * 100 = 4.999...).
    let n = ((time[time.len() - 1] - t0) * fs + 1e-6).floor() as usize + 1;
    let mut k = 0;
    (0..n)
        .map(|i| {
            let t = t0 + i as f64 / fs;
            while k + 2 < time.len() && time[k + 1] < t {
                k += 1;
            }
            let f = ((t - time[k]) / (time[k + 1] - time[k])).clamp(0.0, 1.0);
            x[k] * (1.0 - f) + x[k + 1] * f
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use agree_data::Repetition;

    fn demos(lengths: &[usize]) -> Demos {
        Demos {
            joint_names: vec!["a".into(), "b".into()],
            fs: 100.0,
            demos: lengths
                .iter()
                .map(|&n| vec![(0..n).map(|i| i as f64 / n as f64).collect(), vec![0.5; n]])
                .collect(),
        }
    }

    #[test]
    fn time_scaling_to_the_mean_length_keeps_the_end_points() {
        let d = demos(&[100, 140, 120]);
        let s = d.time_scaled();
        for (orig, scaled) in d.demos.iter().zip(&s) {
            assert_eq!(scaled[0].len(), 120);
            assert_eq!(scaled[0][0], orig[0][0]);
            assert!((scaled[0][119] - orig[0].last().unwrap()).abs() < 1e-12);
        }
    }

    #[test]
    fn bad_input_is_named() {
        assert_eq!(demos(&[100]).validate(32), Err(InputError::TooFew(1)));
        let short = demos(&[100, 20]).validate(32).unwrap_err();
        assert!(
            matches!(
                short,
                InputError::TooShort {
                    demo: 2,
                    samples: 20,
                    ..
                }
            ),
            "{short}"
        );
        let mut nan = demos(&[100, 100]);
        nan.demos[1][0][7] = f64::NAN;
        let e = nan.validate(32).unwrap_err();
        assert_eq!(
            e.to_string(),
            "demonstration 2, joint a, sample 7: NaN is not a finite number"
        );
        let mut joints = demos(&[100, 100]);
        joints.demos[0].pop();
        assert!(matches!(
            joints.validate(32),
            Err(InputError::JointCount { demo: 1, .. })
        ));
        let mut still = demos(&[100, 100]);
        still.demos[1][0] = vec![0.2; 100];
        assert_eq!(still.validate(32), Err(InputError::Constant { demo: 2 }));
    }

    #[test]
    fn screening_leaves_out_a_repetition_cut_short() {
        let mut d = demos(&[100, 104, 98, 30, 101]);
        // Demonstration 5 ends elsewhere.
        d.demos[4][0].iter_mut().for_each(|x| *x += 0.0);
        let last = d.demos[4][0].len() - 1;
        d.demos[4][0][last] = 2.0;
        let (kept, numbers, excluded) = d.screen(0.5, 2.0, 30f64.to_radians());
        assert_eq!(numbers, vec![1, 2, 3]);
        assert_eq!(kept.demos.len(), 3);
        assert_eq!(excluded[0].demo, 4);
        assert!(
            excluded[0].reason.contains("lasts 0.29 s"),
            "{}",
            excluded[0].reason
        );
        assert_eq!(excluded[1].demo, 5);
        assert!(
            excluded[1]
                .reason
                .starts_with("ends 58 deg from the median a"),
            "{}",
            excluded[1].reason
        );
    }

    #[test]
    fn from_a_demoset_with_uneven_times() {
        let rep = |times: Vec<f64>| Repetition {
            rep: 1,
            position: times.iter().map(|t| vec![*t, 0.0]).collect(),
            time: times,
        };
        let set = DemoSet {
            joint_names: vec!["a".into(), "b".into()],
            repetitions: vec![
                rep((0..11).map(|i| i as f64 * 0.01).collect()),
                rep(vec![0.0, 0.01, 0.025, 0.03, 0.05]),
            ],
        };
        let d = Demos::from_demoset(&set).unwrap();
        assert!((d.fs - 100.0).abs() < 1e-9);
        assert_eq!(d.len(0), 11);
        // The uneven one is resampled to 0, 0.01, ..., 0.05 and stays linear in time.
        assert_eq!(d.len(1), 6);
        for (i, v) in d.demos[1][0].iter().enumerate() {
            assert!((v - i as f64 * 0.01).abs() < 1e-12);
        }
        let mut bad = set.clone();
        bad.repetitions[0].time[3] = 0.0;
        assert_eq!(
            Demos::from_demoset(&bad),
            Err(InputError::Time { demo: 1, sample: 3 })
        );
    }
}
