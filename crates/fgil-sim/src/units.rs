//! Lengths on the command line carry their unit: `1cm`, `10mm`, `0.01m`.

use crate::error::{SimError, SimResult};

/// Parses a length with unit into metres.
pub fn parse_length(s: &str) -> SimResult<f64> {
    let t = s.trim();
    let (num, scale) = if let Some(n) = t.strip_suffix("mm") {
        (n, 1e-3)
    } else if let Some(n) = t.strip_suffix("cm") {
        (n, 1e-2)
    } else if let Some(n) = t.strip_suffix('m') {
        (n, 1.0)
    } else {
        return Err(SimError::Config(format!(
            "length `{s}` needs a unit: mm, cm or m (e.g. 1cm)"
        )));
    };
    let v: f64 = num
        .trim()
        .parse()
        .map_err(|_| SimError::Config(format!("length `{s}` is not a number with a unit")))?;
    if !v.is_finite() {
        return Err(SimError::Config(format!("length `{s}` is not finite")));
    }
    Ok(v * scale)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn units() {
        assert!((parse_length("1cm").unwrap() - 0.01).abs() < 1e-15);
        assert!((parse_length("10mm").unwrap() - 0.01).abs() < 1e-15);
        assert!((parse_length("0.01m").unwrap() - 0.01).abs() < 1e-15);
        assert!(parse_length("1")
            .unwrap_err()
            .to_string()
            .contains("needs a unit"));
        assert!(parse_length("xcm").is_err());
    }

    /// The command line's default character height is the font's, as a length it parses.
    #[test]
    fn the_default_character_height_is_one_number() {
        let parsed = parse_length(fgil_font::DEFAULT_CHAR_HEIGHT).unwrap();
        assert!((parsed - fgil_font::DEFAULT_CHAR_HEIGHT_M).abs() < 1e-15);
    }
}
