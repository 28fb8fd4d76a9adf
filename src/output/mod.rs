//! Output: tables, plots, report. Files are written atomically, devices and
//! FIFOs in place (see [`sink`]).

pub mod bode;
pub mod design;
pub mod figures;
pub mod plot;
pub mod report;
pub mod sink;
pub mod study;
pub mod summary;
pub mod table;

pub use sink::write_atomically;

/// A number for a CSV cell: the fewest digits that parse back to the same
/// `f64` (as Rust's `{}` and `{:e}` both print them), in positional notation
/// for `1e-6 <= |v| < 1e21` and in exponent notation beyond, the rule of
/// ECMAScript's `Number.prototype.toString` (ECMA-262, Number::toString).
/// Rust's `{}` alone never uses an exponent: `1e-50` would print as 52
/// characters, `1e300` as 301; here a cell is at most 25.
pub fn csv_number(v: f64) -> String {
    if v == 0.0 || !v.is_finite() || (1e-6..1e21).contains(&v.abs()) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

#[cfg(test)]
mod tests {
    use super::csv_number;

    #[test]
    fn csv_numbers_round_trip_and_stay_short() {
        let cases = [
            (0.0, "0"),
            (-0.0, "-0"),
            (0.1, "0.1"),
            (1e-6, "0.000001"),
            (1e-50, "1e-50"),
            (-1.2345e-40, "-1.2345e-40"),
            (123456.789, "123456.789"),
            (1e21, "1e21"),
            (f64::MAX, "1.7976931348623157e308"),
            (f64::MIN_POSITIVE / 4.0, "5.562684646268003e-309"),
            (f64::INFINITY, "inf"),
        ];
        for (v, text) in cases {
            assert_eq!(csv_number(v), text);
        }
        // The f64 just below 1e-6 takes the exponent.
        let below = f64::from_bits(1e-6_f64.to_bits() - 1);
        assert_eq!(csv_number(below), format!("{below:e}"));
        assert!(csv_number(below).ends_with("e-7"));
        // Every cell parses back to the same number, in at most 25 characters.
        let mut x = 1e-320_f64;
        while x < 1e300 {
            for v in [x, -x, x * std::f64::consts::PI] {
                let s = csv_number(v);
                assert_eq!(s.parse::<f64>().unwrap(), v, "{s}");
                assert!(s.len() <= 25, "{s}");
            }
            x *= 7.3;
        }
    }
}
