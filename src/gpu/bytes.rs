//! How byte counts are printed: MiB with two decimals and whole bytes grouped in
//! thousands, the same everywhere the program names a size.
//!
//! This sits in the GPU layer, the bottom one, because messages below the command line
//! need it: the budget's refusal (`lightwave::budget`) prints sizes, and so does the
//! ledger's own out-of-memory message. Lower layers must not import from `app`, so the
//! formatting lives here and every layer uses it; *parsing* sizes the user typed
//! (`--budget 256MiB`) is input handling and lives in `app::sizes`.
//!
//! "MiB" is a power of 1024 (1 MiB = 1,048,576 B). A "256 MB card" has 256 MiB, and the
//! thesis's "MB" is MiB too: its 31.64 MB per shadow map is 33,177,600 B / 1024².

/// One mebibyte, the unit of every "MiB" the program prints.
pub const MIB: u64 = 1 << 20;

/// `x` bytes as MiB with two decimals (the thesis's precision).
pub fn mib(bytes: u64) -> String {
    format!("{:.2} MiB", bytes as f64 / MIB as f64)
}

/// `1234567` → `1,234,567`, so byte counts can be read and compared at a glance.
pub fn grouped(bytes: u64) -> String {
    let digits = bytes.to_string();
    let mut out = String::new();
    for (i, c) in digits.chars().enumerate() {
        if i > 0 && (digits.len() - i).is_multiple_of(3) {
            out.push(',');
        }
        out.push(c);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bytes_are_grouped_in_thousands() {
        assert_eq!(grouped(0), "0");
        assert_eq!(grouped(999), "999");
        assert_eq!(grouped(33_177_600), "33,177,600");
        assert_eq!(mib(696_729_600), "664.45 MiB");
    }
}
