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
    /// A band to shade around the curve (ProMP's 2 sigma): per joint and sample its half-width
    /// (rad), starting at the given time (s) into the trajectory.
    pub band: Option<(Vec<Vec<f64>>, f64)>,
}

const COLOURS: [RGBColor; 6] = [
    RGBColor(0, 90, 181),
    RGBColor(220, 50, 32),
    RGBColor(0, 150, 70),
    RGBColor(150, 60, 170),
    RGBColor(230, 140, 0),
    RGBColor(0, 160, 170),
];

/// Points drawn per curve at most: a 900-pixel-wide panel shows no more, and a 1 kHz recording
/// would otherwise make the SVG (and the time to write it) ten times larger.
const MAX_POINTS: usize = 1000;

/// (index, value) of every k-th sample and the last, at most about [`MAX_POINTS`].
fn thinned(x: &[f64]) -> impl Iterator<Item = (usize, f64)> + '_ {
    let step = x.len().div_ceil(MAX_POINTS).max(1);
    let last = x.len().saturating_sub(1);
    (0..x.len())
        .step_by(step)
        .chain((!last.is_multiple_of(step)).then_some(last))
        .map(move |i| (i, x[i]))
}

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
                    thinned(&d[j]).map(|(i, v)| (i as f64 / demos.fs, deg(v))),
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
            let colour = COLOURS[k % COLOURS.len()];
            let style = colour.stroke_width(2);
            let t = c.trajectory;
            if let Some((band, start)) = &c.band {
                let first = (start * t.fs).round() as usize;
                let edge = |sign: f64| -> Vec<(f64, f64)> {
                    thinned(&band[j])
                        .filter_map(|(i, w)| {
                            let q = t.position[j].get(first + i)?;
                            Some(((first + i) as f64 / t.fs, deg(q + sign * w)))
                        })
                        .collect()
                };
                let mut outline = edge(1.0);
                outline.extend(edge(-1.0).into_iter().rev());
                chart
                    .draw_series(std::iter::once(Polygon::new(
                        outline,
                        colour.mix(0.18).filled(),
                    )))
                    .map_err(err)?
                    .label(format!(
                        "{}: 2 sigma",
                        c.label.split(' ').next().unwrap_or("")
                    ))
                    .legend(move |(x, y)| {
                        Rectangle::new([(x, y - 4), (x + 16, y + 4)], colour.mix(0.18).filled())
                    });
            }
            let s = chart
                .draw_series(LineSeries::new(
                    thinned(&t.position[j]).map(|(i, v)| (i as f64 / t.fs, deg(v))),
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

/// Tukey's box of one sample: quartiles (linear interpolation), whiskers at the most extreme values
/// within 1.5 IQR of the box, and the values beyond them.
struct TukeyBox {
    whisker_low: f64,
    q1: f64,
    median: f64,
    q3: f64,
    whisker_high: f64,
    outliers: Vec<f64>,
}

impl TukeyBox {
    fn of(values: &[f64]) -> Option<TukeyBox> {
        let mut v = values.to_vec();
        v.sort_by(f64::total_cmp);
        let q = |p: f64| {
            let pos = p * (v.len() - 1) as f64;
            let (k, f) = (pos.floor() as usize, pos.fract());
            v[k] + f * (v[(k + 1).min(v.len() - 1)] - v[k])
        };
        if v.is_empty() {
            return None;
        }
        let (q1, median, q3) = (q(0.25), q(0.5), q(0.75));
        let (lo, hi) = (q1 - 1.5 * (q3 - q1), q3 + 1.5 * (q3 - q1));
        let inside = || v.iter().copied().filter(|x| *x >= lo && *x <= hi);
        Some(TukeyBox {
            whisker_low: inside().fold(f64::INFINITY, f64::min),
            q1,
            median,
            q3,
            whisker_high: inside().fold(f64::NEG_INFINITY, f64::max),
            outliers: v.iter().copied().filter(|x| *x < lo || *x > hi).collect(),
        })
    }
}

/// One box per method (see [`TukeyBox`]) with the sample size in its label. `log` draws the value
/// axis logarithmically (NJS spans decades).
pub fn box_plot(
    path: &Path,
    title: &str,
    value: &str,
    series: &[(&str, Vec<f64>)],
    log: bool,
) -> Result<(), String> {
    let err = |e: DrawingAreaErrorKind<_>| format!("{}: {e}", path.display());
    let boxes: Vec<(String, Option<TukeyBox>)> = series
        .iter()
        .map(|(name, v)| {
            let finite: Vec<f64> = v
                .iter()
                .copied()
                .filter(|x| x.is_finite() && (!log || *x > 0.0))
                .collect();
            (
                format!("{name} (n = {})", finite.len()),
                TukeyBox::of(&finite),
            )
        })
        .collect();
    let (lo, hi) = boxes
        .iter()
        .filter_map(|(_, b)| b.as_ref())
        .flat_map(|b| {
            b.outliers
                .iter()
                .copied()
                .chain([b.whisker_low, b.whisker_high])
        })
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), x| {
            (l.min(x), h.max(x))
        });
    if !lo.is_finite() {
        return Err(format!("{}: no values to plot", path.display()));
    }
    let root = SVGBackend::new(path, (700, 500)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let mut builder = ChartBuilder::on(&root);
    builder
        .caption(title, ("sans-serif", 18))
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(70);
    let n = boxes.len();
    let names: Vec<String> = boxes.iter().map(|(l, _)| l.clone()).collect();
    let label = |x: &f64| {
        let k = x.round();
        if (x - k).abs() < 1e-6 && k >= 0.0 {
            names.get(k as usize).cloned().unwrap_or_default()
        } else {
            String::new()
        }
    };
    let x_range = -0.5..n as f64 - 0.5;
    macro_rules! draw {
        ($chart:expr) => {{
            let mut chart = $chart;
            chart
                .configure_mesh()
                .disable_x_mesh()
                .x_labels(n)
                .x_label_formatter(&label)
                .y_labels(12)
                .y_desc(value)
                .draw()
                .map_err(err)?;
            for (i, (_, b)) in boxes.iter().enumerate() {
                let Some(b) = b else { continue };
                let c = COLOURS[i % COLOURS.len()];
                let x = i as f64;
                let (l, r) = (x - 0.25, x + 0.25);
                let line = |pts: Vec<(f64, f64)>| PathElement::new(pts, c.stroke_width(2));
                chart
                    .draw_series([
                        line(vec![(l, b.q1), (r, b.q1), (r, b.q3), (l, b.q3), (l, b.q1)]),
                        line(vec![(l, b.median), (r, b.median)]),
                        line(vec![(x, b.q3), (x, b.whisker_high)]),
                        line(vec![(x, b.q1), (x, b.whisker_low)]),
                        line(vec![(x - 0.1, b.whisker_high), (x + 0.1, b.whisker_high)]),
                        line(vec![(x - 0.1, b.whisker_low), (x + 0.1, b.whisker_low)]),
                    ])
                    .map_err(err)?;
                chart
                    .draw_series(
                        b.outliers
                            .iter()
                            .map(|v| Circle::new((x, *v), 2, c.filled())),
                    )
                    .map_err(err)?;
            }
        }};
    }
    if log {
        draw!(builder
            // From a power of ten: plotters labels a decade only from its first power on.
            .build_cartesian_2d(
                x_range,
                (10f64.powf(lo.log10().floor())..hi * 1.2).log_scale()
            )
            .map_err(err)?);
    } else {
        let pad = 0.05 * (hi - lo).max(1e-9);
        draw!(builder
            .build_cartesian_2d(x_range, lo - pad..hi + pad)
            .map_err(err)?);
    }
    root.present().map_err(err)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thinning_keeps_both_ends() {
        let x: Vec<f64> = (0..5001).map(f64::from).collect();
        let t: Vec<(usize, f64)> = thinned(&x).collect();
        assert!(t.len() <= MAX_POINTS + 1, "{}", t.len());
        assert_eq!((t[0], t[t.len() - 1]), ((0, 0.0), (5000, 5000.0)));
        assert_eq!(thinned(&x[..10]).count(), 10);
    }

    #[test]
    fn a_tukey_box_puts_whiskers_on_data() {
        let mut v: Vec<f64> = (1..=20).map(f64::from).collect();
        v.push(100.0);
        let b = TukeyBox::of(&v).unwrap();
        // 21 values: quartiles at positions 5, 10 and 15.
        assert_eq!((b.q1, b.median, b.q3), (6.0, 11.0, 16.0));
        // Fences at -9 and 31: every value but 100 is inside; whiskers at 1 and 20.
        assert_eq!((b.whisker_low, b.whisker_high), (1.0, 20.0));
        assert_eq!(b.outliers, vec![100.0]);
        assert!(TukeyBox::of(&[]).is_none());
    }
}
