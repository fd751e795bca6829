//! The TLE text format: the checks run on both lines before the sgp4 crate
//! sees them, so that a bad line gives an error naming the line, the
//! columns and the field, never a panic (see the [`super`] module docs for
//! the list). The SGP4 wrapper is in [`super`].

use crate::orbit::OrbitError;

/// The TLE checksum of a line: the sum of the digits of columns 1–68, plus
/// one for each minus sign, modulo 10. Columns past 68 are ignored; a shorter
/// line is summed as it is.
pub fn tle_checksum(line: &str) -> u8 {
    let sum: u32 = line
        .bytes()
        .take(68)
        .map(|b| match b {
            b'0'..=b'9' => u32::from(b - b'0'),
            b'-' => 1,
            _ => 0,
        })
        .sum();
    (sum % 10) as u8
}

/// Checks both lines (ASCII, length, line number, checksum, then every
/// field, then that the catalogue numbers agree). Returns the two 69-column
/// lines, trailing white space removed.
pub(super) fn check_lines<'a>(
    line1: &'a str,
    line2: &'a str,
) -> Result<(&'a str, &'a str), OrbitError> {
    let l1 = check_line(1, line1)?;
    let l2 = check_line(2, line2)?;
    check_fields(1, l1, LINE1_FIELDS)?;
    check_fields(2, l2, LINE2_FIELDS)?;
    if l1[2..7].trim_start() != l2[2..7].trim_start() {
        return Err(field_error(
            2,
            3,
            7,
            "satellite catalogue number",
            l2,
            format!("does not match line 1's \"{}\"", &l1[2..7]),
        ));
    }
    Ok((l1, l2))
}

/// Trims trailing white space and checks ASCII, length, line number and
/// checksum. Returns the 69-column line.
fn check_line(line: u8, raw: &str) -> Result<&str, OrbitError> {
    let text = raw.trim_end();
    if let Some((idx, c)) = text.chars().enumerate().find(|(_, c)| !c.is_ascii()) {
        return Err(OrbitError::TleField {
            line,
            first: idx + 1,
            last: idx + 1,
            field: "character",
            text: c.to_string(),
            reason: "a TLE is ASCII only".into(),
        });
    }
    if text.len() != 69 {
        return Err(OrbitError::TleLineLength {
            line,
            length: text.len(),
        });
    }
    let expected_number = (b'0' + line) as char;
    if !text.starts_with(expected_number) {
        return Err(field_error(
            line,
            1,
            1,
            "line number",
            text,
            format!("expected '{expected_number}'"),
        ));
    }
    let found = text.as_bytes()[68] as char;
    let expected = tle_checksum(text);
    if found.to_digit(10) != Some(u32::from(expected)) {
        return Err(OrbitError::TleChecksum {
            line,
            expected,
            found,
        });
    }
    Ok(text)
}

/// The syntax of a TLE field.
#[derive(Clone, Copy)]
enum Kind {
    /// A blank separator column.
    Space,
    /// NORAD number: 5 digits, or Alpha-5 (a letter other than I and O,
    /// then 4 digits); leading blanks allowed.
    Catalogue,
    /// U, C or S.
    Classification,
    /// Blank, or 2-digit launch year then anything.
    Designator,
    /// Exactly 2 digits.
    Year,
    /// Day of year with fraction, in [1, days in year + 1).
    Day,
    /// Decimal number (optional leading blanks and sign, digits, at most one
    /// point), within [min, max].
    Decimal { min: f64, max: f64 },
    /// "Assumed decimal point" number with exponent: `±NNNNN±N` (the last
    /// two columns are the exponent's sign and digit).
    Exponential,
    /// Unsigned integer, leading blanks allowed, not empty.
    Integer,
    /// Digits only (eccentricity with its assumed leading decimal point).
    Digits,
}

/// (first column, last column, name, kind), columns 1-based inclusive.
type Field = (usize, usize, &'static str, Kind);

const LINE1_FIELDS: &[Field] = &[
    (2, 2, "separator", Kind::Space),
    (3, 7, "satellite catalogue number", Kind::Catalogue),
    (8, 8, "classification", Kind::Classification),
    (9, 9, "separator", Kind::Space),
    (10, 17, "international designator", Kind::Designator),
    (18, 18, "separator", Kind::Space),
    (19, 20, "epoch year", Kind::Year),
    (21, 32, "epoch day of year", Kind::Day),
    (33, 33, "separator", Kind::Space),
    (
        34,
        43,
        "first derivative of mean motion",
        Kind::Decimal {
            min: -1.0,
            max: 1.0,
        },
    ),
    (44, 44, "separator", Kind::Space),
    (
        45,
        52,
        "second derivative of mean motion",
        Kind::Exponential,
    ),
    (53, 53, "separator", Kind::Space),
    (54, 61, "B* drag term", Kind::Exponential),
    (62, 62, "separator", Kind::Space),
    (63, 63, "ephemeris type", Kind::Integer),
    (64, 64, "separator", Kind::Space),
    (65, 68, "element set number", Kind::Integer),
];

const LINE2_FIELDS: &[Field] = &[
    (2, 2, "separator", Kind::Space),
    (3, 7, "satellite catalogue number", Kind::Catalogue),
    (8, 8, "separator", Kind::Space),
    (
        9,
        16,
        "inclination (deg)",
        Kind::Decimal {
            min: 0.0,
            max: 180.0,
        },
    ),
    (17, 17, "separator", Kind::Space),
    (
        18,
        25,
        "right ascension of the ascending node (deg)",
        Kind::Decimal {
            min: 0.0,
            max: 360.0,
        },
    ),
    (26, 26, "separator", Kind::Space),
    (
        27,
        33,
        "eccentricity (leading decimal point assumed)",
        Kind::Digits,
    ),
    (34, 34, "separator", Kind::Space),
    (
        35,
        42,
        "argument of perigee (deg)",
        Kind::Decimal {
            min: 0.0,
            max: 360.0,
        },
    ),
    (43, 43, "separator", Kind::Space),
    (
        44,
        51,
        "mean anomaly (deg)",
        Kind::Decimal {
            min: 0.0,
            max: 360.0,
        },
    ),
    (52, 52, "separator", Kind::Space),
    (
        53,
        63,
        "mean motion (rev/day)",
        Kind::Decimal {
            min: f64::MIN_POSITIVE,
            max: 100.0,
        },
    ),
    (64, 68, "revolution number at epoch", Kind::Integer),
];

fn field_error(
    line: u8,
    first: usize,
    last: usize,
    field: &'static str,
    text: &str,
    reason: String,
) -> OrbitError {
    OrbitError::TleField {
        line,
        first,
        last,
        field,
        text: text[first - 1..last].to_string(),
        reason,
    }
}

fn check_fields(line: u8, text: &str, fields: &[Field]) -> Result<(), OrbitError> {
    for &(first, last, name, kind) in fields {
        let s = &text[first - 1..last];
        if let Err(reason) = check_field(s, kind, text) {
            return Err(field_error(line, first, last, name, text, reason));
        }
    }
    Ok(())
}

fn all_digits(s: &str) -> bool {
    !s.is_empty() && s.bytes().all(|b| b.is_ascii_digit())
}

/// A decimal numeral: optional sign, digits with at most one point, at
/// least one digit (no exponent, no "inf"/"NaN").
fn parse_decimal(s: &str) -> Option<f64> {
    let body = s.strip_prefix(['+', '-']).unwrap_or(s);
    let digits = body.bytes().filter(u8::is_ascii_digit).count();
    let points = body.bytes().filter(|&b| b == b'.').count();
    if digits == 0 || points > 1 || digits + points != body.len() {
        return None;
    }
    s.parse().ok()
}

fn check_field(s: &str, kind: Kind, line: &str) -> Result<(), String> {
    let t = s.trim_start();
    match kind {
        Kind::Space => {
            if s != " " {
                return Err("expected a blank column".into());
            }
        }
        Kind::Catalogue => {
            let b = t.as_bytes();
            let ok = match b.len() {
                5 => {
                    (b[0].is_ascii_digit()
                        || (b[0].is_ascii_uppercase() && b[0] != b'I' && b[0] != b'O'))
                        && all_digits(&t[1..])
                }
                _ => all_digits(t),
            };
            if !ok {
                return Err(
                    "expected 5 digits, or Alpha-5 (a letter other than I or O, then 4 digits)"
                        .into(),
                );
            }
        }
        Kind::Classification => {
            if !matches!(s, "U" | "C" | "S") {
                return Err("expected U, C or S".into());
            }
        }
        Kind::Designator => {
            if !s.trim().is_empty() && !all_digits(&s[..2]) {
                return Err("expected blank, or a 2-digit launch year first".into());
            }
        }
        Kind::Year => {
            if !all_digits(s) {
                return Err("expected 2 digits".into());
            }
        }
        Kind::Day => {
            let day = parse_decimal(t)
                .filter(|_| !t.starts_with(['+', '-']))
                .ok_or("expected a day of year such as 179.78495062")?;
            // The year field was checked before (columns 19-20).
            let yy: i32 = line[18..20].parse().map_err(|_| "unreadable epoch year")?;
            let year = if yy < 57 { 2000 + yy } else { 1900 + yy };
            let leap = (year % 4 == 0 && year % 100 != 0) || year % 400 == 0;
            let days = if leap { 366.0 } else { 365.0 };
            if !(1.0..days + 1.0).contains(&day) {
                return Err(format!(
                    "day of year must be in [1, {}) for {year}",
                    days + 1.0
                ));
            }
        }
        Kind::Decimal { min, max } => {
            if t.len() != t.trim_end().len() {
                return Err("trailing blank inside a right-aligned field".into());
            }
            let x = parse_decimal(t).ok_or("expected a decimal number")?;
            if !(min..=max).contains(&x) {
                return Err(format!("{x} is outside [{min}, {max}]"));
            }
        }
        Kind::Exponential => {
            // Mantissa (all but the last two columns), exponent (last two).
            let (mantissa, exponent) = s.split_at(s.len() - 2);
            let m = mantissa.trim_start();
            let m = m.strip_prefix(['+', '-']).unwrap_or(m);
            let e = exponent.as_bytes();
            let exponent_ok = matches!(e[0], b'+' | b'-') && e[1].is_ascii_digit();
            if !all_digits(m) || !exponent_ok {
                return Err(
                    "expected an assumed-decimal-point number such as \" 28098-4\" \
                            (mantissa digits, then exponent sign and digit)"
                        .into(),
                );
            }
        }
        Kind::Integer => {
            if !all_digits(t) {
                return Err("expected an unsigned integer".into());
            }
        }
        Kind::Digits => {
            if !all_digits(s) {
                return Err("expected digits only".into());
            }
        }
    }
    Ok(())
}

#[cfg(test)]
pub(super) mod tests {
    use super::*;
    use crate::orbit::tle::TleOrbit;
    use crate::orbit::OrbitError;

    // Vallado et al. (2006), SGP4-VER.TLE: the "TEME example" satellite.
    pub(in crate::orbit::tle) const L1: &str =
        "1 00005U 58002B   00179.78495062  .00000023  00000-0  28098-4 0  4753";
    pub(in crate::orbit::tle) const L2: &str =
        "2 00005  34.2682 348.7242 1859667 331.7664  19.3264 10.82419157413667";

    /// Replaces columns `first..=last` (1-based) and fixes the checksum.
    pub(in crate::orbit::tle) fn edit(line: &str, first: usize, text: &str) -> String {
        let mut s = line.to_string();
        s.replace_range(first - 1..first - 1 + text.len(), text);
        let c = tle_checksum(&s);
        s.replace_range(68..69, &c.to_string());
        s
    }

    #[test]
    fn checksum_of_known_lines() {
        assert_eq!(tle_checksum(L1), 3);
        assert_eq!(tle_checksum(L2), 7);
        // ISS, as printed in the sgp4 crate's docs.
        assert_eq!(
            tle_checksum("1 25544U 98067A   20194.88612269 -.00002218  00000-0 -31515-4 0  9992"),
            2
        );
    }

    #[test]
    fn bad_checksum_names_line_and_digits() {
        let bad = format!("{}5", &L1[..68]);
        let err = TleOrbit::from_lines(&bad, L2).unwrap_err();
        assert_eq!(
            err,
            OrbitError::TleChecksum {
                line: 1,
                expected: 3,
                found: '5'
            }
        );
        let msg = err.to_string();
        assert!(
            msg.contains("line 1") && msg.contains("'5'") && msg.contains("is 3"),
            "{msg}"
        );
        // A changed element with the old checksum.
        let bad2 = L2.replacen("34.2682", "34.2683", 1);
        assert!(matches!(
            TleOrbit::from_lines(L1, &bad2),
            Err(OrbitError::TleChecksum {
                line: 2,
                expected: 8,
                found: '7'
            })
        ));
        // A blank checksum column: an error, not a panic (the sgp4 crate
        // would underflow on it).
        let blank = format!("{} ", &L1[..68]);
        assert!(matches!(
            TleOrbit::from_lines(&blank, L2),
            Err(OrbitError::TleLineLength {
                line: 1,
                length: 68
            })
        ));
        let letter = format!("{}X", &L1[..68]);
        assert!(matches!(
            TleOrbit::from_lines(&letter, L2),
            Err(OrbitError::TleChecksum { found: 'X', .. })
        ));
    }

    #[test]
    fn short_long_and_non_ascii_lines() {
        let err = TleOrbit::from_lines(&L1[..60], L2).unwrap_err();
        assert_eq!(
            err,
            OrbitError::TleLineLength {
                line: 1,
                length: 60
            }
        );
        assert!(err.to_string().contains("exactly 69"), "{err}");
        // Vallado's SGP4-VER.TLE appends start/stop/step to line 2.
        let long = format!("{L2}     0.00      4320.0        360.00");
        assert!(matches!(
            TleOrbit::from_lines(L1, &long),
            Err(OrbitError::TleLineLength { line: 2, .. })
        ));
        assert!(matches!(
            TleOrbit::from_lines("", L2),
            Err(OrbitError::TleLineLength { line: 1, length: 0 })
        ));
        let accented = L1.replacen("U", "É", 1);
        assert!(matches!(
            TleOrbit::from_lines(&accented, L2),
            Err(OrbitError::TleField {
                line: 1,
                first: 8,
                ..
            })
        ));
        // Lines swapped.
        assert!(matches!(
            TleOrbit::from_lines(L2, L1),
            Err(OrbitError::TleField {
                line: 1,
                first: 1,
                ..
            })
        ));
    }

    #[test]
    fn unparsable_fields_name_their_columns() {
        let cases: &[(u8, usize, &str, &str)] = &[
            (1, 34, " .0000X023", "first derivative of mean motion"),
            (1, 21, "179.7849506X", "epoch day of year"),
            (1, 21, "367.00000000", "epoch day of year"),
            (1, 19, "0A", "epoch year"),
            (1, 54, "28098*4", "B* drag term"),
            (1, 8, "X", "classification"),
            (1, 33, "x", "separator"),
            (2, 9, " 34.2.82", "inclination (deg)"),
            (2, 9, "190.0000", "inclination (deg)"),
            (
                2,
                27,
                "18596 7",
                "eccentricity (leading decimal point assumed)",
            ),
            (2, 53, " 0.00000000", "mean motion (rev/day)"),
            (2, 53, "       inf ", "mean motion (rev/day)"),
            (2, 44, " 1e1    ", "mean anomaly (deg)"),
        ];
        for &(line, col, text, field) in cases {
            let (l1, l2) = if line == 1 {
                (edit(L1, col, text), L2.to_string())
            } else {
                (L1.to_string(), edit(L2, col, text))
            };
            match TleOrbit::from_lines(&l1, &l2) {
                Err(OrbitError::TleField {
                    line: l,
                    first,
                    field: f,
                    ref reason,
                    ..
                }) => {
                    assert_eq!((l, f), (line, field), "{text}: {reason}");
                    assert!(first <= col + text.len(), "{text}");
                }
                other => panic!("{text}: {other:?}"),
            }
        }
        // 2000 is a leap year: day 366.5 is valid, but not in 2001.
        assert!(TleOrbit::from_lines(&edit(L1, 21, "366.50000000"), L2).is_ok());
        let l1 = edit(&edit(L1, 19, "01"), 21, "366.50000000");
        let err = TleOrbit::from_lines(&l1, L2).unwrap_err();
        assert!(err.to_string().contains("[1, 366) for 2001"), "{err}");
        // Mismatched catalogue numbers.
        let err = TleOrbit::from_lines(L1, &edit(L2, 3, "00006")).unwrap_err();
        assert!(err.to_string().contains("does not match line 1"), "{err}");
        // Full message form.
        let err = TleOrbit::from_lines(&edit(L1, 34, " .0000X023"), L2).unwrap_err();
        assert_eq!(
            err.to_string(),
            "TLE line 1, columns 34-43 (first derivative of mean motion): expected a \
             decimal number; found \" .0000X023\""
        );
    }
}
