//! CPU time of this process, for the figures nodes print at exit, and background priority.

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

/// Run the calling thread at `nice` (Linux: a thread's own niceness; 19 is the lowest priority).
/// For long computations beside real-time work: a policy trained while the simulator, the
/// learner and the player run takes their CPU only when they leave it. Raising it back needs
/// privileges, so call it from a thread made for that work. The old niceness on success.
pub fn background_this_thread(nice: i32) -> std::io::Result<i32> {
    // SAFETY: gettid and getpriority/setpriority on the calling thread's own id have no
    // memory preconditions; errors come back as -1 with errno.
    unsafe {
        let tid = libc::gettid() as libc::id_t;
        let old = libc::getpriority(libc::PRIO_PROCESS, tid);
        if libc::setpriority(libc::PRIO_PROCESS, tid, nice) == 0 {
            Ok(old)
        } else {
            Err(std::io::Error::last_os_error())
        }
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
    fn a_thread_lowers_its_own_priority_only() {
        let main = unsafe { libc::getpriority(libc::PRIO_PROCESS, libc::gettid() as libc::id_t) };
        let inside = std::thread::spawn(|| {
            super::background_this_thread(19).unwrap();
            unsafe { libc::getpriority(libc::PRIO_PROCESS, libc::gettid() as libc::id_t) }
        })
        .join()
        .unwrap();
        assert_eq!(inside, 19);
        let after = unsafe { libc::getpriority(libc::PRIO_PROCESS, libc::gettid() as libc::id_t) };
        assert_eq!(after, main);
    }

    #[test]
    fn own_cpu_time_is_readable() {
        assert!(super::process_cpu_seconds().unwrap() >= 0.0);
    }
}
