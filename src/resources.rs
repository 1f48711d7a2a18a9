//! The machine's resources, for guards that refuse a run before it allocates more than the
//! machine has: [`available_memory_bytes`] (Linux's `MemAvailable`) and [`format_bytes`] for
//! the messages.
//!
//! [`cpu_times`] reads the machine's CPU time counters (Linux's `/proc/stat`), so that a run can
//! report how much of the machine a hypervisor took while it ran ([`steal_fraction`]): on a
//! shared virtual machine, timings made under a few percent of steal or more are the host's as
//! much as the code's.
//!
//! `MemAvailable` is the kernel's estimate of the memory a new process can allocate without
//! swapping (free memory plus the reclaimable page cache and slabs), the figure a guard should
//! compare with. Where `/proc/meminfo` cannot be read (other systems, sandboxes), the guards
//! are skipped: [`available_memory_bytes`] returns `None`, never an error.

/// The memory a new allocation can use without swapping, in bytes: `MemAvailable` from
/// `/proc/meminfo`; `None` when the file cannot be read or has no such line.
pub fn available_memory_bytes() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    parse_mem_available(&text)
}

/// The `MemAvailable` line of a `/proc/meminfo` text, in bytes (the file gives kibibytes,
/// `MemAvailable:   23456789 kB`); `None` without a well-formed line.
pub fn parse_mem_available(meminfo: &str) -> Option<u64> {
    let line = meminfo
        .lines()
        .find_map(|l| l.strip_prefix("MemAvailable:"))?;
    let mut words = line.split_whitespace();
    let value: u64 = words.next()?.parse().ok()?;
    let factor = match words.next() {
        Some("kB") => 1024,
        None => 1,
        Some(_) => return None,
    };
    value.checked_mul(factor)
}

/// The machine's CPU time counters (all CPUs together, in the kernel's clock ticks) from the
/// `cpu` line of `/proc/stat`: the total over all states, and the part stolen by the
/// hypervisor (time a virtual CPU was ready to run but the host ran something else).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct CpuTimes {
    /// Ticks in every state (user, nice, system, idle, iowait, irq, softirq, steal).
    pub total: u64,
    /// Ticks stolen by the hypervisor.
    pub steal: u64,
}

/// The machine's CPU time counters now ([`parse_cpu_times`] of `/proc/stat`); `None` where the
/// file cannot be read.
pub fn cpu_times() -> Option<CpuTimes> {
    let text = std::fs::read_to_string("/proc/stat").ok()?;
    parse_cpu_times(&text)
}

/// The counters of the aggregate `cpu` line of a `/proc/stat` text
/// (`cpu  user nice system idle iowait irq softirq steal guest guest_nice`). `guest` and
/// `guest_nice` are already counted in `user` and `nice`, so they are left out of the total. A
/// kernel too old to report steal (fewer than 8 fields) gives `steal = 0`. `None` without a
/// well-formed line.
pub fn parse_cpu_times(stat: &str) -> Option<CpuTimes> {
    let line = stat.lines().find_map(|l| l.strip_prefix("cpu "))?;
    let fields: Vec<u64> = line
        .split_whitespace()
        .map(|w| w.parse().ok())
        .collect::<Option<_>>()?;
    if fields.len() < 4 {
        return None;
    }
    let states = &fields[..fields.len().min(8)];
    Some(CpuTimes {
        total: states.iter().sum(),
        steal: states.get(7).copied().unwrap_or(0),
    })
}

/// The fraction of the machine's CPU time stolen by the hypervisor between two readings
/// (`Δsteal / Δtotal`); `None` when no time passed between them or the counters went back.
pub fn steal_fraction(before: CpuTimes, after: CpuTimes) -> Option<f64> {
    let total = after.total.checked_sub(before.total)?;
    let steal = after.steal.checked_sub(before.steal)?;
    (total > 0).then(|| steal as f64 / total as f64)
}

/// A byte count for a message, in binary units with three significant digits: `812 B`,
/// `1.50 KiB`, `23.4 GiB`, `14.2 TiB` (and so on up to EiB).
pub fn format_bytes(bytes: f64) -> String {
    if !bytes.is_finite() {
        return "an unbounded amount".into();
    }
    const UNITS: [&str; 7] = ["B", "KiB", "MiB", "GiB", "TiB", "PiB", "EiB"];
    let mut v = bytes.max(0.0);
    let mut u = 0;
    while v >= 1024.0 && u + 1 < UNITS.len() {
        v /= 1024.0;
        u += 1;
    }
    if u == 0 {
        format!("{v:.0} B")
    } else if v >= 100.0 {
        format!("{v:.0} {}", UNITS[u])
    } else if v >= 10.0 {
        format!("{v:.1} {}", UNITS[u])
    } else {
        format!("{v:.2} {}", UNITS[u])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cpu_times_read_the_aggregate_line() {
        let stat = "cpu  4764684 0 263828 1166628 5541 0 2653 314581 7 9\n\
                    cpu0 2382342 0 131914 583314 2770 0 1326 157290 0 0\n\
                    intr 1 2 3\n";
        let t = parse_cpu_times(stat).expect("a cpu line");
        // user + nice + system + idle + iowait + irq + softirq + steal; guest excluded.
        assert_eq!(t.total, 4764684 + 263828 + 1166628 + 5541 + 2653 + 314581);
        assert_eq!(t.steal, 314581);
        // An old kernel without the steal field.
        let old = parse_cpu_times("cpu  10 0 5 85\n").expect("four fields");
        assert_eq!((old.total, old.steal), (100, 0));
        assert_eq!(parse_cpu_times("cpu0 1 2 3 4\n"), None);
        assert_eq!(parse_cpu_times("cpu  1 x 3 4\n"), None);
        assert_eq!(parse_cpu_times("cpu  1 2\n"), None);
    }

    #[test]
    fn steal_fraction_is_the_share_of_the_interval() {
        let a = CpuTimes {
            total: 1000,
            steal: 10,
        };
        let b = CpuTimes {
            total: 3000,
            steal: 110,
        };
        assert_eq!(steal_fraction(a, b), Some(0.05));
        assert_eq!(steal_fraction(a, a), None);
        assert_eq!(steal_fraction(b, a), None);
    }

    #[test]
    fn parses_mem_available() {
        let text = "MemTotal:       24576000 kB\nMemFree:         1000 kB\n\
                    MemAvailable:   22000000 kB\nBuffers:  10 kB\n";
        assert_eq!(parse_mem_available(text), Some(22_000_000 * 1024));
        assert_eq!(parse_mem_available("MemTotal: 5 kB\n"), None);
        assert_eq!(parse_mem_available("MemAvailable: lots kB\n"), None);
        assert_eq!(parse_mem_available("MemAvailable: 5 MB\n"), None);
        assert_eq!(
            parse_mem_available("MemAvailable: 18446744073709551615 kB\n"),
            None
        );
    }

    #[test]
    fn reads_this_machine_when_it_can() {
        // On Linux the figure exists and is positive; elsewhere it is None, not an error.
        if std::path::Path::new("/proc/meminfo").exists() {
            assert!(available_memory_bytes().is_some_and(|b| b > 0));
        }
    }

    #[test]
    fn formats_bytes() {
        assert_eq!(format_bytes(812.0), "812 B");
        assert_eq!(format_bytes(1536.0), "1.50 KiB");
        assert_eq!(format_bytes(23.4 * 1024f64.powi(3)), "23.4 GiB");
        assert_eq!(format_bytes(140.0 * 1024f64.powi(4)), "140 TiB");
        assert_eq!(format_bytes(f64::INFINITY), "an unbounded amount");
    }
}
