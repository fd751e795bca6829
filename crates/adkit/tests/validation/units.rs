//! Conversion factors are written only in `units.rs` and `constants.rs`.

use std::path::{Path, PathBuf};

/// Literals that are unit conversions wherever they appear (minutes, hours,
/// days, Julian centuries, hour angle), compared without an `f64` suffix.
const CONVERSION_LITERALS: [&str; 9] = [
    "60.0", "3600.0", "3_600.0", "86400.0", "86_400.0", "1440.0", "1_440.0", "36525.0", "36_525.0",
];
/// Literal tokens that are conversions only with their suffix (`15f64`:
/// degrees of hour angle per hour).
const CONVERSION_TOKENS: [&str; 1] = ["15f64"];
/// Text that is a conversion (radians and arcseconds).
const CONVERSION_TEXT: [&str; 6] = [
    "206264",
    "206_264",
    "180.0 / PI",
    "PI / 180.0",
    "180.0 / std::f64::consts::PI",
    "57.2957",
];

/// Lines where one of those literals is not a unit conversion, matched by
/// their text (so that moving code between files keeps them allowed).
const ALLOWED: [(&str, &str); 5] = [
    (
        "t.powi(5) * (1.0 / 60.0 - x2",
        "a Taylor-series coefficient (1/60), not minutes",
    ),
    (
        "3600.0,",
        "the upper bound of filter.max_rate_deg_per_s, deg/s (validate/covariance.rs)",
    ),
    (
        "[58.0, 60.0,",
        "the paper's published Table 1 Sun angles, deg",
    ),
    (
        "[45.0, 60.0,",
        "the paper's published Table 1 Sun angles, deg",
    ),
    (
        "deg(60.0), deg(30.0)",
        "an argument of latitude of 60 deg in a test",
    ),
];

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let p = entry.unwrap().path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|e| e == "rs") {
            out.push(p);
        }
    }
}

/// The numeric literal tokens of a line of code.
fn literal_tokens(line: &str) -> Vec<&str> {
    let b = line.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    while i < b.len() {
        let starts = b[i].is_ascii_digit()
            && (i == 0
                || !(b[i - 1].is_ascii_alphanumeric() || b[i - 1] == b'_' || b[i - 1] == b'.'));
        if starts {
            // Digits, `_`, a suffix (`f64`), and a `.` only before a digit
            // (so `15f64.to_radians()` gives `15f64`).
            let mut j = i;
            while j < b.len()
                && (b[j].is_ascii_alphanumeric()
                    || b[j] == b'_'
                    || (b[j] == b'.' && b.get(j + 1).is_some_and(u8::is_ascii_digit)))
            {
                j += 1;
            }
            out.push(&line[i..j]);
            i = j;
        } else {
            i += 1;
        }
    }
    out
}

#[test]
fn conversion_factors_are_only_in_units_and_constants() {
    let crates = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let mut files = Vec::new();
    for c in std::fs::read_dir(&crates).unwrap() {
        let src = c.unwrap().path().join("src");
        if src.is_dir() {
            rust_files(&src, &mut files);
        }
    }
    assert!(files.len() > 20, "found the sources: {files:?}");
    let mut found = Vec::new();
    for f in &files {
        let name = f.file_name().unwrap().to_str().unwrap();
        let parent = f.parent().unwrap().file_name().unwrap().to_str().unwrap();
        if parent == "src" && (name == "units.rs" || name == "constants.rs") {
            continue;
        }
        let text = std::fs::read_to_string(f).unwrap();
        for (n, line) in text.lines().enumerate() {
            let code = line.trim_start();
            if code.starts_with("//") || ALLOWED.iter().any(|(a, _)| line.contains(a)) {
                continue;
            }
            let bad = literal_tokens(line).into_iter().any(|t| {
                CONVERSION_TOKENS.contains(&t)
                    || CONVERSION_LITERALS.contains(&t.trim_end_matches("f64"))
            }) || CONVERSION_TEXT.iter().any(|c| line.contains(c));
            if bad {
                found.push(format!("{}:{}: {}", f.display(), n + 1, code));
            }
        }
    }
    assert!(
        found.is_empty(),
        "conversion factors outside units.rs/constants.rs (use the named constant \
         in the same operation, or allow the line with a reason):\n{}",
        found.join("\n")
    );
}

#[test]
fn the_literal_scan_finds_what_it_should() {
    assert_eq!(literal_tokens("x / 60.0 + y"), ["60.0"]);
    assert_eq!(literal_tokens("a * 86_400.0;"), ["86_400.0"]);
    assert_eq!(
        literal_tokens("(t - 12.0) * 15f64.to_radians()"),
        ["12.0", "15f64"]
    );
    assert_eq!(literal_tokens("160.0 + 60.05 + v60.0"), ["160.0", "60.05"]);
}
