//! Files of the commands: the learning curve (CSV and SVG), `targets.csv`, one CSV per planned
//! trajectory with the reward terms, and an SVG of the planned trajectories.

use crate::lattice::Ladder;
use crate::plan::{Plan, PlanError};
use crate::profile::Profile;
use crate::train::EpisodeLog;
use plotters::prelude::*;
use std::fmt::Write as _;
use std::path::Path;

fn write(path: &Path, text: &str) -> Result<(), String> {
    std::fs::write(path, text).map_err(|e| format!("{}: {e}", path.display()))
}

pub fn write_curve_csv(path: &Path, curve: &[EpisodeLog]) -> Result<(), String> {
    let mut s = String::from(
        "episode,steps,reward,final_distance_m,reached,eval_reached_share,critic_loss\n",
    );
    for e in curve {
        let eval = e
            .eval_reached
            .map(|x| format!("{x:.4}"))
            .unwrap_or_default();
        let _ = writeln!(
            s,
            "{},{},{:.5},{:.5},{},{},{:.6}",
            e.episode, e.steps, e.reward, e.final_distance, e.reached as u8, eval, e.critic_loss
        );
    }
    write(path, &s)
}

/// Per target, in ladder order: the lattice id, position, Eq. 10 difficulty, then what planning
/// gave (empty figures for a target that could not be planned, with the reason).
pub fn write_targets_csv(
    path: &Path,
    ladder: &Ladder,
    plans: &[Result<Plan, PlanError>],
) -> Result<(), String> {
    let mut s = String::from(
        "id,x_m,y_m,z_m,difficulty_m,level,planned,duration_s,final_error_m,policy_final_error_m,\
         max_hand_speed_mps,min_limit_margin_deg,reason\n",
    );
    for (level, (t, p)) in ladder.targets.iter().zip(plans).enumerate() {
        let [x, y, z] = t.position;
        let _ = write!(
            s,
            "{},{x:.5},{y:.5},{z:.5},{:.5},{level},",
            t.id, t.difficulty
        );
        match p {
            Ok(p) => {
                let c = &p.checks;
                let _ = writeln!(
                    s,
                    "1,{:.3},{:.5},{:.5},{:.4},{:.3},",
                    c.duration,
                    c.final_error,
                    c.policy_final_error,
                    c.max_hand_speed,
                    c.min_limit_margin.to_degrees()
                );
            }
            Err(e) => {
                let _ = writeln!(s, "0,,,,,,\"{}\"", e.to_string().replace('"', "'"));
            }
        }
    }
    write(path, &s)
}

pub fn write_trajectory_csv(path: &Path, profile: &Profile, plan: &Plan) -> Result<(), String> {
    let names = &profile.joint_names;
    let mut s = String::from("t_s");
    for n in names {
        let _ = write!(s, ",{n}_rad");
    }
    s.push_str(",hand_x_m,hand_y_m,hand_z_m,hand_speed_mps");
    for n in names {
        let _ = write!(s, ",r_a_{n}");
    }
    s.push_str(",r_s,r_p,r_total\n");
    for p in &plan.points {
        let _ = write!(s, "{:.4}", p.t);
        for q in &p.q {
            let _ = write!(s, ",{q:.6}");
        }
        let [x, y, z] = p.hand;
        let _ = write!(s, ",{x:.5},{y:.5},{z:.5},{:.5}", p.hand_speed);
        for a in &p.reward.azimuth {
            let _ = write!(s, ",{a:.5}");
        }
        let r = &p.reward;
        let _ = writeln!(s, ",{:.5},{:.5},{:.5}", r.speed, r.position, r.total);
    }
    write(path, &s)
}

const BLUE: RGBColor = RGBColor(0, 90, 181);
const RED: RGBColor = RGBColor(220, 50, 32);

fn err_of(path: &Path) -> impl Fn(DrawingAreaErrorKind<std::io::Error>) -> String + '_ {
    move |e| format!("{}: {e}", path.display())
}

/// Episode reward (light) with its 25-episode mean, and the greedy evaluation's reached share.
pub fn plot_curve(path: &Path, title: &str, curve: &[EpisodeLog]) -> Result<(), String> {
    let err = err_of(path);
    let root = SVGBackend::new(path, (900, 560)).into_drawing_area();
    root.fill(&WHITE).map_err(&err)?;
    let (top, bottom) = root.split_vertically(300);
    let n = curve.len().max(1) as f64;
    let (lo, hi) = curve.iter().fold((0.0f64, 1.0f64), |(lo, hi), e| {
        (lo.min(e.reward), hi.max(e.reward))
    });
    let mut chart = ChartBuilder::on(&top)
        .caption(title, ("sans-serif", 18))
        .margin(8)
        .x_label_area_size(28)
        .y_label_area_size(50)
        .build_cartesian_2d(0.0..n, lo..hi * 1.05)
        .map_err(&err)?;
    chart
        .configure_mesh()
        .y_desc("episode reward (sum of Eq. 9)")
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(&err)?;
    chart
        .draw_series(LineSeries::new(
            curve.iter().map(|e| (e.episode as f64, e.reward)),
            RGBColor(180, 200, 230),
        ))
        .map_err(&err)?;
    let window = 25usize;
    let mean: Vec<(f64, f64)> = (0..curve.len())
        .map(|i| {
            let from = i.saturating_sub(window - 1);
            let w = &curve[from..=i];
            (
                curve[i].episode as f64,
                w.iter().map(|e| e.reward).sum::<f64>() / w.len() as f64,
            )
        })
        .collect();
    chart
        .draw_series(LineSeries::new(mean, BLUE.stroke_width(2)))
        .map_err(&err)?;
    let mut chart = ChartBuilder::on(&bottom)
        .margin(8)
        .x_label_area_size(30)
        .y_label_area_size(50)
        .build_cartesian_2d(0.0..n, 0.0..1.05)
        .map_err(&err)?;
    chart
        .configure_mesh()
        .x_desc("episode")
        .y_desc("targets reached (greedy)")
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(&err)?;
    chart
        .draw_series(LineSeries::new(
            curve
                .iter()
                .filter_map(|e| e.eval_reached.map(|r| (e.episode as f64, r))),
            RED.stroke_width(2),
        ))
        .map_err(&err)?;
    root.present().map_err(&err)
}

/// The planned hand paths seen from the side (y, z) and from the front (x, z), and every hand
/// speed profile against V_m.
pub fn plot_plans(path: &Path, profile: &Profile, plans: &[&Plan]) -> Result<(), String> {
    let err = err_of(path);
    let root = SVGBackend::new(path, (1000, 800)).into_drawing_area();
    root.fill(&WHITE).map_err(&err)?;
    let (top, bottom) = root.split_vertically(430);
    let views = top.split_evenly((1, 2));
    let all = || plans.iter().flat_map(|p| p.points.iter());
    let range = |k: usize| {
        let (lo, hi) = all().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
            (lo.min(p.hand[k]), hi.max(p.hand[k]))
        });
        if lo.is_finite() {
            (lo - 0.02)..(hi + 0.02)
        } else {
            -1.0..1.0
        }
    };
    for (area, (k, label)) in views
        .iter()
        .zip([(1usize, "y (m), posterior"), (0, "x (m), left")])
    {
        let mut chart = ChartBuilder::on(area)
            .caption(
                format!(
                    "{}: hand paths, {} targets",
                    profile.patient_id,
                    plans.len()
                ),
                ("sans-serif", 16),
            )
            .margin(8)
            .x_label_area_size(30)
            .y_label_area_size(50)
            .build_cartesian_2d(range(k), range(2))
            .map_err(&err)?;
        chart
            .configure_mesh()
            .x_desc(label)
            .y_desc("z (m), up")
            .light_line_style(RGBColor(235, 235, 235))
            .draw()
            .map_err(&err)?;
        for (i, p) in plans.iter().enumerate() {
            let c = Palette99::pick(i).mix(0.7);
            chart
                .draw_series(LineSeries::new(
                    p.points.iter().map(|x| (x.hand[k], x.hand[2])),
                    c,
                ))
                .map_err(&err)?;
            let t = p.target.position;
            chart
                .draw_series(std::iter::once(Circle::new((t[k], t[2]), 3, c.filled())))
                .map_err(&err)?;
        }
    }
    let t_max = all().map(|p| p.t).fold(0.1, f64::max);
    let mut chart = ChartBuilder::on(&bottom)
        .caption("hand speed (m/s), V_m in red", ("sans-serif", 16))
        .margin(8)
        .x_label_area_size(30)
        .y_label_area_size(50)
        .build_cartesian_2d(0.0..t_max, 0.0..profile.max_hand_speed * 1.15)
        .map_err(&err)?;
    chart
        .configure_mesh()
        .x_desc("t (s)")
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(&err)?;
    for (i, p) in plans.iter().enumerate() {
        chart
            .draw_series(LineSeries::new(
                p.points.iter().map(|x| (x.t, x.hand_speed)),
                Palette99::pick(i).mix(0.6),
            ))
            .map_err(&err)?;
    }
    chart
        .draw_series(LineSeries::new(
            [
                (0.0, profile.max_hand_speed),
                (t_max, profile.max_hand_speed),
            ],
            RED.stroke_width(2),
        ))
        .map_err(&err)?;
    root.present().map_err(&err)
}
