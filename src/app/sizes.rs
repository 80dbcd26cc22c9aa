//! Sizes the user types: `--budget 256MiB`, `--budget 512MB`, `--budget 268435456`.
//!
//! `KB`, `MB`, `GB`, `TB` are powers of 1000 (1 MB = 1,000,000 B); `KiB`, `MiB`, `GiB`,
//! `TiB` are powers of 1024 (1 MiB = 1,048,576 B). A "256 MB card" has 256 MiB, so both
//! spellings are accepted and mean what they say.
//!
//! Parsing user input belongs to the command line, so it lives here and not in the
//! technique layer. Printing sizes is needed below the command line too (the budget's
//! refusal, the ledger's out-of-memory message), so that half lives in the bottom layer,
//! [`crate::gpu::bytes`], which every layer may import.

const SIZE_FORMS: &str = "use whole bytes (268435456) or a number with KB/MB/GB (powers of 1000) or \
                          KiB/MiB/GiB (powers of 1024), e.g. 256MiB, 512MB, 1GiB, 1.5GiB";

/// Parses a `--budget` size: plain bytes, or a decimal number with a unit (case does
/// not matter). MB = 1,000,000 B and MiB = 1,048,576 B; see the module comment.
pub fn parse_size(text: &str) -> Result<u64, String> {
    let t = text.trim();
    let bad = |why: &str| format!("--budget {text}: {why}; {SIZE_FORMS}");
    if t.starts_with('-') {
        return Err(bad("a size cannot be negative"));
    }
    let split = t.find(|c: char| !(c.is_ascii_digit() || c == '.')).unwrap_or(t.len());
    let (number, unit) = (&t[..split], t[split..].trim());
    let multiplier = unit_bytes(unit).ok_or_else(|| {
        if unit.is_empty() {
            bad("not a number")
        } else {
            bad(&format!("unknown unit '{unit}'"))
        }
    })?;
    let bytes = scaled(number, multiplier).map_err(bad)?;
    if bytes == 0 {
        return Err(bad("the budget must be more than 0 bytes"));
    }
    Ok(bytes)
}

fn unit_bytes(unit: &str) -> Option<u64> {
    let u = unit.to_ascii_lowercase();
    let power = |base: u64, n: u32| base.pow(n);
    Some(match u.as_str() {
        "" | "b" => 1,
        "kb" => power(1000, 1),
        "mb" => power(1000, 2),
        "gb" => power(1000, 3),
        "tb" => power(1000, 4),
        "kib" => power(1024, 1),
        "mib" => power(1024, 2),
        "gib" => power(1024, 3),
        "tib" => power(1024, 4),
        _ => return None,
    })
}

/// `number × multiplier` exactly (integer arithmetic, so 1.5GiB is exact), refusing
/// malformed numbers, fractions of a byte and overflow.
fn scaled(number: &str, multiplier: u64) -> Result<u64, &'static str> {
    let (int, frac) = number.split_once('.').unwrap_or((number, ""));
    if number.is_empty() || (int.is_empty() && frac.is_empty()) || frac.contains('.') {
        return Err("not a number");
    }
    if frac.len() > 18 {
        return Err("too many decimals");
    }
    // Only digits are left here, so a number u128 cannot hold is too large, not malformed.
    let digits: u128 = format!("{int}{frac}").parse().map_err(|e: std::num::ParseIntError| {
        if *e.kind() == std::num::IntErrorKind::PosOverflow {
            "too large"
        } else {
            "not a number"
        }
    })?;
    let denominator = 10u128.pow(frac.len() as u32);
    let product = digits.checked_mul(multiplier as u128).ok_or("too large")?;
    if product % denominator != 0 {
        return Err("not a whole number of bytes");
    }
    u64::try_from(product / denominator).map_err(|_| "too large")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_parse_in_both_unit_systems() {
        assert_eq!(parse_size("256MiB"), Ok(256 << 20));
        assert_eq!(parse_size("512MB"), Ok(512_000_000));
        assert_eq!(parse_size("1GiB"), Ok(1 << 30));
        assert_eq!(parse_size("1gb"), Ok(1_000_000_000));
        assert_eq!(parse_size("1.5GiB"), Ok(3 << 29));
        assert_eq!(parse_size("268435456"), Ok(268_435_456));
        assert_eq!(parse_size("4 KiB"), Ok(4096));
        assert_eq!(parse_size(".5KB"), Ok(500));
    }

    #[test]
    fn bad_sizes_say_why_and_how() {
        for (text, why) in [
            ("12XB", "unknown unit 'XB'"),
            ("-5", "negative"),
            ("0", "more than 0"),
            ("0MiB", "more than 0"),
            ("1.5.3MB", "not a number"),
            ("", "not a number"),
            ("MiB", "not a number"),
            ("1.5B", "whole number"),
            ("99999999999TiB", "too large"),
            ("123456789012345678901234567890123456789012", "too large"),
        ] {
            let e = parse_size(text).unwrap_err();
            assert!(e.starts_with("--budget") && e.contains(why) && e.contains("MiB"), "{text}: {e}");
        }
    }
}
