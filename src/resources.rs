//! The machine's resources, for guards that refuse a run before it allocates more than the
//! machine has: [`available_memory_bytes`] (Linux's `MemAvailable`) and [`format_bytes`] for
//! the messages.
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
