//! SVG plots a therapist can read without the JSON: one panel per joint, in degrees over time, the
//! demonstrations in grey and each method's trajectory in colour, the preferred demonstration (HMM)
//! drawn darker.

use crate::input::Demos;
use crate::trajectory::Trajectory;
use plotters::prelude::*;
use std::path::Path;

/// One curve to draw over the demonstrations.
pub struct Curve<'a> {
    pub label: String,
    pub trajectory: &'a Trajectory,
}

const COLOURS: [RGBColor; 3] = [
    RGBColor(0, 90, 181),
    RGBColor(220, 50, 32),
    RGBColor(0, 150, 70),
];

/// `preferred[j]` (1-based demo) is highlighted when given.
pub fn plot(
    path: &Path,
    title: &str,
    demos: &Demos,
    curves: &[Curve],
    preferred: Option<&[usize]>,
) -> Result<(), String> {
    let joints = demos.joint_names.len();
    let height = 40 + 220 * joints as u32;
    let root = SVGBackend::new(path, (900, height)).into_drawing_area();
    let err = |e: DrawingAreaErrorKind<_>| format!("{}: {e}", path.display());
    root.fill(&WHITE).map_err(err)?;
    let (head, body) = root.split_vertically(40);
    head.draw(&Text::new(
        title.to_string(),
        (10, 10),
        ("sans-serif", 20).into_font(),
    ))
    .map_err(err)?;
    let panels = body.split_evenly((joints, 1));
    let deg = |x: f64| x.to_degrees();
    for (j, area) in panels.iter().enumerate() {
        let mut t_max: f64 = 0.0;
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for d in &demos.demos {
            t_max = t_max.max((d[j].len() - 1) as f64 / demos.fs);
            for v in &d[j] {
                lo = lo.min(deg(*v));
                hi = hi.max(deg(*v));
            }
        }
        for c in curves {
            t_max = t_max.max(c.trajectory.duration());
            for v in &c.trajectory.position[j] {
                lo = lo.min(deg(*v));
                hi = hi.max(deg(*v));
            }
        }
        let pad = ((hi - lo) * 0.05).max(1.0);
        let mut chart = ChartBuilder::on(area)
            .caption(
                format!("{} (deg)", demos.joint_names[j]),
                ("sans-serif", 16),
            )
            .margin(8)
            .x_label_area_size(28)
            .y_label_area_size(48)
            .build_cartesian_2d(0.0..t_max.max(1e-3), (lo - pad)..(hi + pad))
            .map_err(err)?;
        chart
            .configure_mesh()
            .x_desc("t (s)")
            .light_line_style(RGBColor(235, 235, 235))
            .draw()
            .map_err(err)?;
        for (n, d) in demos.demos.iter().enumerate() {
            let is_pref = preferred.is_some_and(|p| p[j] == n + 1);
            let style = if is_pref {
                RGBColor(90, 90, 90).stroke_width(2)
            } else {
                RGBColor(190, 190, 190).stroke_width(1)
            };
            let s = chart
                .draw_series(LineSeries::new(
                    d[j].iter()
                        .enumerate()
                        .map(|(i, v)| (i as f64 / demos.fs, deg(*v))),
                    style,
                ))
                .map_err(err)?;
            if j == 0 && (n == 0 || is_pref) {
                let label = if is_pref {
                    "preferred demonstration"
                } else {
                    "demonstrations"
                };
                s.label(label)
                    .legend(move |(x, y)| PathElement::new([(x, y), (x + 16, y)], style));
            }
        }
        for (k, c) in curves.iter().enumerate() {
            let style = COLOURS[k % COLOURS.len()].stroke_width(2);
            let t = c.trajectory;
            let s = chart
                .draw_series(LineSeries::new(
                    t.position[j]
                        .iter()
                        .enumerate()
                        .map(|(i, v)| (i as f64 / t.fs, deg(*v))),
                    style,
                ))
                .map_err(err)?;
            if j == 0 {
                s.label(c.label.clone())
                    .legend(move |(x, y)| PathElement::new([(x, y), (x + 16, y)], style));
            }
        }
        if j == 0 {
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .position(SeriesLabelPosition::UpperRight)
                .draw()
                .map_err(err)?;
        }
    }
    root.present().map_err(err)?;
    Ok(())
}
