//! The report's SVG plots: the demonstrations against the learned trajectory, the ladder over the
//! session, and the tracking errors per exercise.

use crate::session_log::{ExerciseKind, SessionLog};
use agree_msgs::agree_msgs::msg::ExerciseOutcome;
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

const BLUE: RGBColor = RGBColor(0, 90, 181);
const RED: RGBColor = RGBColor(220, 50, 32);
const GREEN: RGBColor = RGBColor(0, 150, 70);
const GREY: RGBColor = RGBColor(170, 170, 170);
const JOINT_COLOURS: [RGBColor; 4] = [BLUE, RED, GREEN, RGBColor(230, 159, 0)];

pub(crate) fn err<E: std::fmt::Debug>(path: &Path) -> impl Fn(E) -> String + '_ {
    move |e| format!("{}: {e:?}", path.display())
}

/// A white SVG of `size` with one chart: the caption, light grid lines, both axes named.
pub(crate) type Chart<'a, 'b> =
    ChartContext<'a, SVGBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// The series' legend at `position`, then the file written.
pub(crate) fn legend_and_save<'a, 'b>(
    chart: &mut Chart<'a, 'b>,
    root: &'a DrawingArea<SVGBackend<'b>, Shift>,
    path: &Path,
    position: SeriesLabelPosition,
) -> Result<(), String> {
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .position(position)
        .draw()
        .map_err(err(path))?;
    root.present().map_err(err(path))
}

pub(crate) fn chart<'a, 'b>(
    root: &'a DrawingArea<SVGBackend<'b>, Shift>,
    path: &Path,
    caption: &str,
    (x, x_desc): (std::ops::Range<f64>, &str),
    (y, y_desc): (std::ops::Range<f64>, &str),
) -> Result<Chart<'a, 'b>, String> {
    root.fill(&WHITE).map_err(err(path))?;
    let mut chart = ChartBuilder::on(root)
        .caption(caption, ("sans-serif", 16))
        .margin(10)
        .x_label_area_size(30)
        .y_label_area_size(40)
        .build_cartesian_2d(x, y)
        .map_err(err(path))?;
    chart
        .configure_mesh()
        .x_desc(x_desc)
        .y_desc(y_desc)
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(err(path))?;
    Ok(chart)
}

/// Every k-th point, so a 1 kHz curve draws with at most about `MAX_POINTS` (the SVG stays
/// small; the last point is kept).
const MAX_POINTS: usize = 800;

fn thin(points: Vec<(f64, f64)>) -> Vec<(f64, f64)> {
    let step = points.len().div_ceil(MAX_POINTS).max(1);
    let last = points.last().copied();
    let mut out: Vec<(f64, f64)> = points.into_iter().step_by(step).collect();
    if let (Some(l), Some(o)) = (last, out.last()) {
        if *o != l {
            out.push(l);
        }
    }
    out
}

fn range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| {
            (l.min(v), h.max(v))
        });
    if lo > hi {
        (0.0, 1.0)
    } else {
        let pad = ((hi - lo) * 0.05).max(1.0);
        (lo - pad, hi + pad)
    }
}

/// One panel per joint in degrees: each demonstration in grey, the learned trajectory in blue.
pub fn demonstrations(path: &Path, log: &SessionLog) -> Result<(), String> {
    let joints = log.joint_names.len().max(1);
    let root = SVGBackend::new(path, (900, 40 + 200 * joints as u32)).into_drawing_area();
    root.fill(&WHITE).map_err(err(path))?;
    let (head, body) = root.split_vertically(40);
    let title = match &log.learned {
        Some(l) => format!(
            "{}: {} demonstrations (grey) and the learned trajectory ({}, blue)",
            log.exercise,
            log.demos.len(),
            l.method
        ),
        None => format!("{}: {} demonstrations", log.exercise, log.demos.len()),
    };
    head.draw(&Text::new(title, (10, 10), ("sans-serif", 18).into_font()))
        .map_err(err(path))?;
    for (j, area) in body.split_evenly((joints, 1)).iter().enumerate() {
        let mut curves: Vec<(Vec<(f64, f64)>, bool)> = log
            .demos
            .iter()
            .map(|d| {
                let q = d.q.get(j).map_or(&[][..], |q| q.as_slice());
                (
                    d.t.iter()
                        .zip(q)
                        .map(|(t, q)| (*t, q.to_degrees()))
                        .collect(),
                    false,
                )
            })
            .collect();
        if let Some(l) = &log.learned {
            let q = l.q.get(j).map_or(&[][..], |q| q.as_slice());
            curves.push((
                l.t.iter()
                    .zip(q)
                    .map(|(t, q)| (*t, q.to_degrees()))
                    .collect(),
                true,
            ));
        }
        let t_max = curves
            .iter()
            .flat_map(|(c, _)| c.iter().map(|p| p.0))
            .fold(1e-3, f64::max);
        let (lo, hi) = range(curves.iter().flat_map(|(c, _)| c.iter().map(|p| p.1)));
        let name = log.joint_names.get(j).map_or("joint", |s| s.as_str());
        let mut chart = ChartBuilder::on(area)
            .caption(format!("{name} (deg)"), ("sans-serif", 15))
            .margin(8)
            .x_label_area_size(26)
            .y_label_area_size(46)
            .build_cartesian_2d(0.0..t_max, lo..hi)
            .map_err(err(path))?;
        chart
            .configure_mesh()
            .x_desc("t since the repetition's start (s)")
            .light_line_style(RGBColor(235, 235, 235))
            .draw()
            .map_err(err(path))?;
        for (c, learned) in curves {
            let style = if learned {
                BLUE.stroke_width(2)
            } else {
                GREY.stroke_width(1)
            };
            chart
                .draw_series(LineSeries::new(thin(c), style))
                .map_err(err(path))?;
        }
    }
    root.present().map_err(err(path))
}

/// The level offered over the session, with each scheduled exercise's result as a marker
/// (green completed and followed, red otherwise).
pub fn ladder(path: &Path, log: &SessionLog) -> Result<(), String> {
    let root = SVGBackend::new(path, (900, 320)).into_drawing_area();
    let t_max = log
        .ended_s
        .max(log.ladder.last().map_or(1.0, |p| p.t_s + 1.0));
    let top = log.ladder.iter().map(|p| p.level).max().unwrap_or(0) as f64 + 1.0;
    let count = log.ladder.last().map_or(0, |p| p.level_count);
    let mut chart = chart(
        &root,
        path,
        &format!("difficulty ladder ({count} levels): level offered over the session"),
        (0.0..t_max, "t since the session start (s)"),
        (-0.5..top + 0.5, "level"),
    )?;
    // A step line: a level holds until the next offer.
    let mut steps = Vec::new();
    for (i, p) in log.ladder.iter().enumerate() {
        let until = log.ladder.get(i + 1).map_or(t_max, |n| n.t_s);
        steps.push((p.t_s, p.level as f64));
        steps.push((until, p.level as f64));
    }
    chart
        .draw_series(LineSeries::new(steps, BLUE.stroke_width(2)))
        .map_err(err(path))?;
    for e in log
        .exercises
        .iter()
        .filter(|e| e.kind == ExerciseKind::Scheduled)
    {
        let Some(t) = &e.target else { continue };
        let ok = e.result == ExerciseOutcome::RESULT_COMPLETED
            && e.patient_behaviour != ExerciseOutcome::PATIENT_RESISTED;
        let colour = if ok { GREEN } else { RED };
        chart
            .draw_series([Circle::new((e.ended_s, t.level as f64), 5, colour.filled())])
            .map_err(err(path))?;
    }
    root.present().map_err(err(path))
}

/// RMS (filled) and maximum (outline) tracking error per joint for each exercise, degrees.
pub fn tracking(path: &Path, log: &SessionLog) -> Result<(), String> {
    let root = SVGBackend::new(path, (900, 340)).into_drawing_area();
    root.fill(&WHITE).map_err(err(path))?;
    let n = log.exercises.len().max(1);
    let joints = log.joint_names.len().max(1);
    let top = log
        .exercises
        .iter()
        .flat_map(|e| e.max_tracking_error.iter().map(|x| x.to_degrees()))
        .filter(|x| x.is_finite())
        .fold(0.5, f64::max)
        * 1.1;
    let mut chart = ChartBuilder::on(&root)
        .caption(
            "tracking error per exercise: RMS (filled), max (outline), per joint",
            ("sans-serif", 16),
        )
        .margin(10)
        .x_label_area_size(30)
        .y_label_area_size(46)
        .build_cartesian_2d(0.0..n as f64, 0.0..top)
        .map_err(err(path))?;
    chart
        .configure_mesh()
        .x_desc("exercise (in the order played)")
        .y_desc("deg")
        .x_labels(n + 1)
        .x_label_formatter(&|x| format!("{}", x.floor() as usize + 1))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(err(path))?;
    let width = 0.8 / joints as f64;
    for (k, e) in log.exercises.iter().enumerate() {
        for j in 0..joints {
            let x0 = k as f64 + 0.1 + j as f64 * width;
            let colour = JOINT_COLOURS[j % JOINT_COLOURS.len()];
            let rms = e.rms_tracking_error.get(j).map_or(0.0, |x| x.to_degrees());
            let max = e.max_tracking_error.get(j).map_or(0.0, |x| x.to_degrees());
            chart
                .draw_series([
                    Rectangle::new([(x0, 0.0), (x0 + width * 0.9, rms)], colour.filled()),
                    Rectangle::new([(x0, 0.0), (x0 + width * 0.9, max)], colour.stroke_width(1)),
                ])
                .map_err(err(path))?;
        }
    }
    for (j, name) in log.joint_names.iter().enumerate() {
        let colour = JOINT_COLOURS[j % JOINT_COLOURS.len()];
        chart
            .draw_series([Rectangle::new([(0.0, 0.0), (0.0, 0.0)], colour.filled())])
            .map_err(err(path))?
            .label(name.clone())
            .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 12, y + 5)], colour.filled()));
    }
    legend_and_save(&mut chart, &root, path, SeriesLabelPosition::MiddleRight)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thinning_keeps_the_ends_and_bounds_the_size() {
        let pts: Vec<(f64, f64)> = (0..4001).map(|i| (i as f64, 0.0)).collect();
        let t = thin(pts);
        assert!(
            t.len() <= MAX_POINTS + 1 && t.len() > MAX_POINTS / 2,
            "{}",
            t.len()
        );
        assert_eq!((t[0].0, t.last().unwrap().0), (0.0, 4000.0));
        assert_eq!(thin(vec![(1.0, 2.0)]), vec![(1.0, 2.0)]);
    }
}
