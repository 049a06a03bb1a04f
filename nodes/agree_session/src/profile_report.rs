//! The report's patient profile: the one in force, beside the one before it (the profile the
//! patient had before the assessment, or an earlier one of this session), with what the
//! assessment could not measure.

use crate::report::{relative, Sources};
use crate::session_log::{ProfileRecord, SessionLog};
use agree_data::profile::ProfileFile;
use std::fmt::Write as _;
use std::path::Path;

/// A profile's ranges for the table: (min, max) per joint name, V_m.
struct Ranges {
    joints: Vec<(String, f64, f64)>,
    max_hand_speed: f64,
    origin: String,
}

impl Ranges {
    fn of_record(r: &ProfileRecord, origin: String) -> Ranges {
        Ranges {
            joints: (r.joint_names.iter().cloned())
                .zip(r.min_deg.iter().zip(&r.max_deg))
                .map(|(n, (a, b))| (n, *a, *b))
                .collect(),
            max_hand_speed: r.max_hand_speed,
            origin,
        }
    }

    fn of_file(path: &Path, dir: &Path) -> Option<Ranges> {
        let f = ProfileFile::from_yaml(&std::fs::read_to_string(path).ok()?).ok()?;
        Some(Ranges {
            joints: f
                .joints
                .iter()
                .map(|(n, r)| (n.clone(), r.min_deg, r.max_deg))
                .collect(),
            max_hand_speed: f.max_hand_speed,
            origin: format!("`{}`", relative(path, dir)),
        })
    }

    fn cell(&self, joint: &str) -> String {
        match self.joints.iter().find(|(n, _, _)| n == joint) {
            Some((_, a, b)) if a.is_finite() && b.is_finite() => format!("{a:.1} .. {b:.1}"),
            _ => "not measured".into(),
        }
    }
}

pub fn section(log: &SessionLog, sources: &Sources, dir: &Path) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "## Patient profile\n");
    let Some(last) = log.profiles.last() else {
        let _ = writeln!(s, "No patient profile arrived.\n");
        return s;
    };
    let (now, before) = match &log.assessed {
        Some(a) => {
            let file = sources
                .assessment_profile
                .as_ref()
                .map_or(String::new(), |p| format!(" (`{}`)", relative(p, dir)));
            let _ = writeln!(
                s,
                "The session began with the active assessment: the patient moved each joint \
                 as far, then as fast, as comfortable in transparent mode, and the recorder \
                 measured the profile below{file}, with how each value was derived.\n"
            );
            let before = sources
                .previous_profile
                .as_deref()
                .and_then(|p| Ranges::of_file(p, dir));
            (Ranges::of_record(a, "measured".into()), before)
        }
        None => {
            let earlier = log.profiles.len().checked_sub(2).map(|k| &log.profiles[k]);
            let before =
                earlier.map(|r| Ranges::of_record(r, format!("received at {:.1} s", r.received_s)));
            (
                Ranges::of_record(last, format!("in force from {:.1} s", last.received_s)),
                before,
            )
        }
    };
    let _ = writeln!(s, "Patient `{}`; ranges in degrees.\n", last.patient_id);
    let header = match &before {
        Some(b) => format!(
            "| joint | {} | before: {} |\n|---|---|---|",
            now.origin, b.origin
        ),
        None => format!("| joint | {} |\n|---|---|", now.origin),
    };
    let _ = writeln!(s, "{header}");
    for (name, _, _) in &now.joints {
        let prior = before
            .as_ref()
            .map_or(String::new(), |b| format!(" {} |", b.cell(name)));
        let _ = writeln!(s, "| {name} | {} |{prior}", now.cell(name));
    }
    let prior = before
        .as_ref()
        .map_or(String::new(), |b| format!(" {:.3} |", b.max_hand_speed));
    let _ = writeln!(s, "| V_m (m/s) | {:.3} |{prior}\n", now.max_hand_speed);
    let gaps = sources
        .assessment_profile
        .as_deref()
        .filter(|_| log.assessed.is_some())
        .and_then(|p| ProfileFile::from_yaml(&std::fs::read_to_string(p).ok()?).ok())
        .map(|f| f.assessment_gaps)
        .unwrap_or_default();
    if !gaps.is_empty() {
        let _ = writeln!(s, "Not measured, or not robust:\n");
        for g in gaps {
            let _ = writeln!(s, "- {g}");
        }
        let _ = writeln!(s);
    }
    s
}
