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

/// One box per method: quartiles, whiskers at 1.5 IQR (plotters' convention) and the values
/// beyond them as dots. `log` draws the value axis logarithmically (NJS spans decades).
pub fn box_plot(
    path: &Path,
    title: &str,
    value: &str,
    series: &[(&str, Vec<f64>)],
    log: bool,
) -> Result<(), String> {
    let err = |e: DrawingAreaErrorKind<_>| format!("{}: {e}", path.display());
    let finite: Vec<Vec<f64>> = series
        .iter()
        .map(|(_, v)| {
            v.iter()
                .copied()
                .filter(|x| x.is_finite() && (!log || *x > 0.0))
                .collect()
        })
        .collect();
    let all = finite.iter().flatten().copied();
    let (lo, hi) = all.fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), x| {
        (l.min(x), h.max(x))
    });
    if !lo.is_finite() {
        return Err(format!("{}: no values to plot", path.display()));
    }
    let (lo, hi) = if log {
        (lo / 1.2, hi * 1.2)
    } else {
        let pad = 0.05 * (hi - lo).max(1e-9);
        (lo - pad, hi + pad)
    };
    let root = SVGBackend::new(path, (700, 500)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let names: Vec<&str> = series.iter().map(|(n, _)| *n).collect();
    let mut builder = ChartBuilder::on(&root);
    builder
        .caption(title, ("sans-serif", 20))
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(70);
    let label = |v: &SegmentValue<usize>| match v {
        SegmentValue::CenterOf(i) | SegmentValue::Exact(i) => {
            names.get(*i).map_or(String::new(), |n| {
                format!("{n} (n = {})", finite.get(*i).map_or(0, Vec::len))
            })
        }
        SegmentValue::Last => String::new(),
    };
    let boxes = |i: usize| {
        let q = Quartiles::new(&finite[i]);
        let [low, _, _, _, high] = q.values();
        let outliers: Vec<f64> = finite[i]
            .iter()
            .copied()
            .filter(|x| (*x as f32) < low || (*x as f32) > high)
            .collect();
        (q, outliers)
    };
    macro_rules! draw {
        ($chart:expr) => {{
            let mut chart = $chart;
            chart
                .configure_mesh()
                .disable_x_mesh()
                .x_labels(names.len())
                .x_label_formatter(&label)
                .y_desc(value)
                .draw()
                .map_err(err)?;
            for i in 0..names.len() {
                if finite[i].is_empty() {
                    continue;
                }
                let (q, outliers) = boxes(i);
                let colour = COLOURS[i % COLOURS.len()];
                chart
                    .draw_series([Boxplot::new_vertical(SegmentValue::CenterOf(i), &q)
                        .width(60)
                        .style(colour)])
                    .map_err(err)?;
                chart
                    .draw_series(outliers.iter().map(|v| {
                        Circle::new((SegmentValue::CenterOf(i), *v as f32), 2, colour.filled())
                    }))
                    .map_err(err)?;
            }
        }};
    }
    let x = (0..names.len()).into_segmented();
    if log {
        draw!(builder
            .build_cartesian_2d(x, ((lo as f32)..(hi as f32)).log_scale())
            .map_err(err)?);
    } else {
        draw!(builder
            .build_cartesian_2d(x, (lo as f32)..(hi as f32))
            .map_err(err)?);
    }
    root.present().map_err(err)
}
