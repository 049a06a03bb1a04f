//! Exercise targets (seed 000 Eq. 3-4) and their difficulty order (Eq. 10).
//!
//! Eq. 3 keeps the points of a lattice that lie inside a sphere of radius r = l / 5 (Eq. 4)
//! around the hand at the limiting posture, and inside a box |x - x0|, |y - y0|, |z - z0| <= I.
//! The paper does not give the lattice step; here the points are x0 + step * (i, j, k) for
//! integers with |i|, |j|, |k| <= I (`box_steps`). Points the arm cannot reach inside the
//! patient's range are left out (and counted): a target the patient cannot be moved to safely is
//! not an exercise.

use crate::kin;
use crate::profile::Profile;
use agree_model::ArmModel;
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LatticeParams {
    /// Lattice step, m.
    pub step_m: f64,
    /// I of Eq. 3, in steps.
    pub box_steps: u32,
    /// A target's posture keeps this far inside every joint limit, deg.
    pub limit_margin_deg: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Target {
    /// Index in the lattice (stable for a profile and parameters).
    pub id: u32,
    pub position: [f64; 3],
    /// Eq. 10: distance from the hand at the start posture, m.
    pub difficulty: f64,
    /// A posture that puts the hand on the target, inside the range.
    pub posture: Vec<f64>,
}

/// The ladder of a profile: reachable targets, easiest first.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Ladder {
    pub center: [f64; 3],
    pub radius: f64,
    /// Lattice step, m.
    pub step: f64,
    /// Lattice points inside the sphere and the box.
    pub lattice_count: usize,
    /// Of those, the points outside the patient's reachable range.
    pub unreachable: usize,
    pub targets: Vec<Target>,
}

impl Ladder {
    pub fn build(model: &ArmModel, profile: &Profile, params: &LatticeParams) -> Ladder {
        let center = model.hand_position(&profile.limiting_posture);
        let start = model.hand_position(&profile.start_posture);
        let radius = profile.limb_length / 5.0;
        let margin = params.limit_margin_deg.to_radians();
        let n = params.box_steps as i32;
        let (mut lattice_count, mut unreachable, mut targets) = (0, 0, Vec::new());
        let mut id = 0u32;
        for i in -n..=n {
            for j in -n..=n {
                for k in -n..=n {
                    let offset = Vector3::new(i as f64, j as f64, k as f64) * params.step_m;
                    if offset.norm() > radius + 1e-12 {
                        continue;
                    }
                    lattice_count += 1;
                    let p = center + offset;
                    let this = id;
                    id += 1;
                    let seeds = [&profile.limiting_posture, &profile.start_posture];
                    let posture = seeds
                        .iter()
                        .find_map(|s| kin::inverse(model, profile, &p, s, margin, 1e-4));
                    match posture {
                        Some(posture) => targets.push(Target {
                            id: this,
                            position: [p.x, p.y, p.z],
                            difficulty: (p - start).norm(),
                            posture,
                        }),
                        None => unreachable += 1,
                    }
                }
            }
        }
        // Eq. 10, easiest first; the id breaks ties so the order is reproducible.
        targets.sort_by(|a, b| a.difficulty.total_cmp(&b.difficulty).then(a.id.cmp(&b.id)));
        Ladder {
            center: [center.x, center.y, center.z],
            radius,
            step: params.step_m,
            lattice_count,
            unreachable,
            targets,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::{case_study, model};

    #[test]
    fn lattice_count_is_that_of_integer_points_in_the_sphere() {
        let (m, p) = (model(), case_study());
        let params = crate::testing::params().lattice;
        let ladder = Ladder::build(&m, &p, &params);
        // r / step = 0.130 / 0.05 = 2.6: integer points with i^2 + j^2 + k^2 <= 6.76, |i| <= 2.
        let mut expect = 0;
        for i in -2i32..=2 {
            for j in -2i32..=2 {
                for k in -2i32..=2 {
                    let r = (ladder.radius / params.step_m).powi(2);
                    if ((i * i + j * j + k * k) as f64) <= r {
                        expect += 1;
                    }
                }
            }
        }
        assert_eq!(ladder.lattice_count, expect);
        assert_eq!(
            ladder.targets.len() + ladder.unreachable,
            ladder.lattice_count
        );
        // A box of I = 1 keeps the 27 points of the unit cube (all inside the sphere).
        let small = Ladder::build(
            &m,
            &p,
            &LatticeParams {
                box_steps: 1,
                ..params
            },
        );
        assert_eq!(small.lattice_count, 27);
    }

    #[test]
    fn targets_are_reachable_in_range_and_ordered_by_difficulty() {
        let (m, p) = (model(), case_study());
        let ladder = Ladder::build(&m, &p, &crate::testing::params().lattice);
        eprintln!(
            "lattice {} unreachable {} center {:?} start {:?}",
            ladder.lattice_count,
            ladder.unreachable,
            ladder.center,
            m.hand_position(&p.start_posture)
        );
        eprintln!(
            "difficulty {:.3}..{:.3}",
            ladder.targets[0].difficulty,
            ladder.targets.last().unwrap().difficulty
        );
        assert!(!ladder.targets.is_empty());
        let start = m.hand_position(&p.start_posture);
        for w in ladder.targets.windows(2) {
            assert!(w[0].difficulty <= w[1].difficulty);
        }
        for t in &ladder.targets {
            let pos = Vector3::from(t.position);
            assert!((m.hand_position(&t.posture) - pos).norm() < 1e-4);
            assert!(p.within_limits(&t.posture, 0.0));
            assert!(((pos - start).norm() - t.difficulty).abs() < 1e-12);
        }
    }
}
