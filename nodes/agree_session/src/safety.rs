//! An independent check of every impedance command against the patient's range: the player
//! validates before it moves, this watches what it actually sent.

use crate::session_log::CommandCheck;
use agree_msgs::agree_msgs::msg::{ImpedanceCommand, PatientProfile};

/// Tolerance on the range's ends, rad (the commands are computed in f64 from splines that end
/// exactly on a limit).
const TOLERANCE: f64 = 1e-9;

impl CommandCheck {
    /// Count `cmd` and check its positions against `profile` (matched by joint name).
    pub fn check(&mut self, cmd: &ImpedanceCommand, profile: Option<&PatientProfile>) {
        self.commands += 1;
        if self.commands == 1 {
            self.min_margin = f64::INFINITY;
        }
        let Some(p) = profile else {
            self.unchecked += 1;
            return;
        };
        let mut outside = None;
        let mut unknown = false;
        for (name, &q) in cmd.joint_names.iter().zip(&cmd.position) {
            // A joint the profile does not name cannot be checked; the others still are.
            let limits = p
                .joint_names
                .iter()
                .position(|n| n == name)
                .and_then(|k| Some((*p.min_position.get(k)?, *p.max_position.get(k)?)));
            let Some((lo, hi)) = limits else {
                unknown = true;
                continue;
            };
            let margin = (q - lo).min(hi - q);
            // NaN fails every comparison: it counts as outside.
            if margin.is_nan() || margin < -TOLERANCE {
                outside.get_or_insert_with(|| {
                    format!(
                        "{name} at {:.2} deg, range [{:.2}, {:.2}] deg",
                        q.to_degrees(),
                        lo.to_degrees(),
                        hi.to_degrees()
                    )
                });
            }
            if margin.is_nan() {
                self.min_margin = f64::NAN;
            } else if !self.min_margin.is_nan() {
                self.min_margin = self.min_margin.min(margin);
            }
        }
        if cmd.position.len() != cmd.joint_names.len() {
            outside.get_or_insert_with(|| {
                format!(
                    "{} positions for {} joints",
                    cmd.position.len(),
                    cmd.joint_names.len()
                )
            });
        }
        if let Some(why) = outside {
            self.outside += 1;
            self.first_violation.get_or_insert(why);
        } else if unknown {
            self.unchecked += 1;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn profile() -> PatientProfile {
        PatientProfile {
            joint_names: vec!["a".into(), "b".into()],
            min_position: vec![-1.0, 0.0],
            max_position: vec![1.0, 2.0],
            ..Default::default()
        }
    }

    fn cmd(names: &[&str], q: &[f64]) -> ImpedanceCommand {
        ImpedanceCommand {
            joint_names: names.iter().map(|s| s.to_string()).collect(),
            position: q.to_vec(),
            ..Default::default()
        }
    }

    #[test]
    fn commands_are_checked_by_joint_name_and_the_margin_kept() {
        let mut c = CommandCheck::default();
        let p = profile();
        c.check(&cmd(&["b", "a"], &[1.5, 0.0]), Some(&p));
        assert_eq!((c.commands, c.outside), (1, 0));
        assert!((c.min_margin - 0.5).abs() < 1e-12);
        // On the end is inside; past it is not.
        c.check(&cmd(&["a", "b"], &[1.0, 0.0]), Some(&p));
        assert_eq!((c.outside, c.min_margin), (0, 0.0));
        c.check(&cmd(&["a", "b"], &[0.0, 2.1]), Some(&p));
        assert_eq!(c.outside, 1);
        assert!(c.first_violation.as_deref().unwrap().starts_with("b at"));
        c.check(&cmd(&["a", "b"], &[f64::NAN, 1.0]), Some(&p));
        assert_eq!(c.outside, 2);
        assert!(c.min_margin.is_nan());
        c.check(&cmd(&["a"], &[0.0, 1.0]), Some(&p));
        assert_eq!(c.outside, 3);
    }

    #[test]
    fn without_a_profile_or_with_other_joints_a_command_is_unchecked() {
        let mut c = CommandCheck::default();
        c.check(&cmd(&["a", "b"], &[0.0, 1.0]), None);
        c.check(&cmd(&["x", "b"], &[0.0, 1.0]), Some(&profile()));
        assert_eq!((c.commands, c.unchecked, c.outside), (2, 2, 0));
        // An unknown joint does not hide a known one out of range.
        c.check(&cmd(&["x", "b"], &[0.0, 3.0]), Some(&profile()));
        assert_eq!((c.unchecked, c.outside), (2, 1));
    }
}
