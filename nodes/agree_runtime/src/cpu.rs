//! CPU time of this process, for the figures nodes print at exit.

/// User + system CPU seconds used by this process so far (Linux `/proc/self/stat`).
pub fn process_cpu_seconds() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    parse_stat_cpu(&stat, clock_ticks_per_second())
}

/// utime and stime are fields 14 and 15; the command name (field 2) may contain spaces, so count
/// from the closing parenthesis.
fn parse_stat_cpu(stat: &str, ticks: f64) -> Option<f64> {
    let rest = &stat[stat.rfind(')')? + 1..];
    let fields: Vec<&str> = rest.split_whitespace().collect();
    let utime: f64 = fields.get(11)?.parse().ok()?;
    let stime: f64 = fields.get(12)?.parse().ok()?;
    Some((utime + stime) / ticks)
}

fn clock_ticks_per_second() -> f64 {
    // SAFETY: sysconf has no preconditions; it returns -1 on error.
    let t = unsafe { libc::sysconf(libc::_SC_CLK_TCK) };
    if t > 0 {
        t as f64
    } else {
        100.0
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn parses_proc_stat_with_spaces_in_the_name() {
        let stat = "1234 (my node) S 1 2 3 4 5 6 7 8 9 10 250 50 0 0 20 0";
        assert_eq!(super::parse_stat_cpu(stat, 100.0), Some(3.0));
    }

    #[test]
    fn own_cpu_time_is_readable() {
        assert!(super::process_cpu_seconds().unwrap() >= 0.0);
    }
}
