//! Numbers as people write them, for tables, plot notes and reports.

/// A number to 4 significant digits (scientific below 10⁻³); "—" where
/// not finite.
pub(crate) fn num(v: f64) -> String {
    if !v.is_finite() {
        return "—".into();
    }
    if v == 0.0 {
        return "0".into();
    }
    if v.abs() < 1e-3 {
        return format!("{v:.3e}");
    }
    let digits = v.abs().log10().floor() as i32;
    let decimals = (3 - digits).clamp(0, 8) as usize;
    format!("{v:.decimals$}").replace('-', "−")
}

/// A change in %, signed, one decimal.
pub(crate) fn pct(v: f64) -> String {
    if v.is_finite() {
        format!("{v:+.1} %").replace('-', "−")
    } else {
        "—".into()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_keep_four_significant_digits() {
        assert_eq!(num(0.39664), "0.3966");
        assert_eq!(num(1.0921), "1.092");
        assert_eq!(num(1.2184), "1.218");
        assert_eq!(num(0.012215), "0.01222");
        assert_eq!(num(-24.66), "−24.66");
        assert_eq!(num(0.00032), "3.200e-4");
        assert_eq!(num(f64::NAN), "—");
        assert_eq!(num(-0.0), "0");
        assert_eq!(pct(-24.66), "−24.7 %");
        assert_eq!(pct(3.0), "+3.0 %");
    }
}
