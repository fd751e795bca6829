//! Tests of the AEM reader and writer.

use super::*;
use crate::attitude::{EulerOffsets, LvlhHold};
use crate::orbit::CircularOrbit;
use nalgebra::{Matrix3, Rotation3, Vector3};
use proptest::prelude::*;

const B1_EXAMPLE: &str = include_str!("../../../tests/data/aem/ccsds_504_b1_example.aem");

/// A small valid AEM; `{frame}`, `{dir}`, `{qtype}` and `{data}` are filled in.
fn small(frame: &str, dir: &str, qtype: &str, data: &str) -> String {
    format!(
        "CCSDS_AEM_VERS = 1.0
CREATION_DATE = 2026-01-01T00:00:00
ORIGINATOR = TEST
META_START
OBJECT_NAME = SAT
OBJECT_ID = 2026-001A
REF_FRAME_A = {frame}
REF_FRAME_B = SC_BODY_1
ATTITUDE_DIR = {dir}
TIME_SYSTEM = UTC
START_TIME = 2026-03-20T12:00:00
STOP_TIME = 2026-03-20T13:00:00
ATTITUDE_TYPE = QUATERNION
QUATERNION_TYPE = {qtype}
META_STOP
DATA_START
{data}DATA_STOP
"
    )
}

fn utc(s: &str) -> Epoch {
    crate::time::parse_epoch(s).unwrap()
}

/// The angle between two attitudes, accurate when small (`atan2`, not
/// nalgebra's `acos`).
fn angle(a: &UnitQuaternion<f64>, b: &UnitQuaternion<f64>) -> f64 {
    rotation_vector(&(a.inverse() * b)).norm()
}

fn line_of(e: &AemError) -> usize {
    match e {
        AemError::Line { line, .. } => *line,
        other => panic!("not a line error: {other}"),
    }
}

/// The mapping worked through by hand. The body is turned +90° about the
/// inertial z axis, so body +x points along inertial +y. CCSDS writes the
/// A2B quaternion as [e·sin(φ/2), cos(φ/2)] = [0, 0, sin 45°, cos 45°], the
/// coordinate transformation from A (inertial) to B (body):
/// v_B = A(q)·v_A with A(q) = (QC² − |e_q|²)I + 2 e_q e_qᵀ − 2 QC [e_q×].
#[test]
fn val_quaternion_mapping_worked_example() {
    let h = std::f64::consts::FRAC_1_SQRT_2;
    let (q1, q2, q3, qc) = (0.0, 0.0, h, h);
    // The standard's matrix, by hand from its formula.
    let e_q = Vector3::new(q1, q2, q3);
    let cross = Matrix3::new(0.0, -q3, q2, q3, 0.0, -q1, -q2, q1, 0.0);
    let a_of_q = Matrix3::identity() * (qc * qc - e_q.norm_squared()) + e_q * e_q.transpose() * 2.0
        - cross * (2.0 * qc);
    // Inertial +y, in body coordinates, is body +x.
    assert!((a_of_q * Vector3::y() - Vector3::x()).norm() < 1e-15);
    for (qtype, data) in [
        ("LAST", format!("2026-03-20T12:00:00 {q1} {q2} {q3} {qc}\n")),
        (
            "FIRST",
            format!("2026-03-20T12:00:00 {qc} {q1} {q2} {q3}\n"),
        ),
    ] {
        // MOD: no precession, so this isolates the quaternion mapping.
        let aem = parse_aem(&small("MOD", "A2B", qtype, &data)).unwrap();
        let q = aem.segments[0].records[0].q_frame_a_from_body;
        // adkit: q_eci_from_body = [w, x, y, z] = [QC, Q1, Q2, Q3] ...
        assert!(
            (q.coords - nalgebra::Vector4::new(q1, q2, q3, qc)).norm() < 1e-15,
            "{qtype}"
        );
        // ... which takes body x to inertial y, and is A(q)ᵀ.
        assert!((q * Vector3::x() - Vector3::y()).norm() < 1e-15);
        assert!((q.to_rotation_matrix().matrix() - a_of_q.transpose()).norm() < 1e-15);
    }
    // B2A with the same numbers is the opposite turn.
    let data = format!("2026-03-20T12:00:00 {q1} {q2} {q3} {qc}\n");
    let aem = parse_aem(&small("MOD", "B2A", "LAST", &data)).unwrap();
    let q = aem.segments[0].records[0].q_frame_a_from_body;
    assert!((q * Vector3::x() + Vector3::y()).norm() < 1e-15);
}

/// End to end through the precession: a body x axis along Vallado's
/// Example 3-15 GCRF position, given in EME2000 at his epoch, comes out
/// along his MOD position in the sampled profile.
#[test]
fn val_eme2000_record_lands_on_vallados_mod_vector() {
    let r_gcrf = Vector3::new(5102.508958, 6123.011401, 6378.136928);
    let r_mod = Vector3::new(5094.0283745, 6127.8708164, 6380.2485164);
    let q = UnitQuaternion::rotation_between(&Vector3::x(), &r_gcrf).unwrap();
    let data = format!(
        "2004-04-06T07:51:28.386009 {:.15} {:.15} {:.15} {:.15}\n",
        q.i, q.j, q.k, q.w
    );
    let text = small("EME2000", "A2B", "LAST", &data)
        .replace("2026-03-20T12:00:00", "2004-04-06T07:00:00")
        .replace("2026-03-20T13:00:00", "2004-04-06T08:00:00");
    let epoch = utc("2004-04-06T07:51:28.386009 UTC");
    let p = parse_aem(&text).unwrap().to_sampled(epoch).unwrap();
    assert_eq!(p.frame(), InertialFrame::MeanOfDate);
    let x_mod = p.dcm_eci_from_body(0.0) * Vector3::x();
    // Vallado's vectors are printed to 1e-6 km of 9000 km: ~1e-10 rad.
    let off = x_mod.angle(&r_mod);
    assert!(off < 3e-10, "{off} rad");
    // ICRF and GCRF are read as EME2000; TEME and MOD are not precessed.
    for f in ["ICRF", "GCRF"] {
        let p = parse_aem(&text.replace("EME2000", f))
            .unwrap()
            .to_sampled(epoch)
            .unwrap();
        assert!((p.dcm_eci_from_body(0.0) * Vector3::x()).angle(&r_mod) < 3e-10);
    }
    for f in ["MOD", "TEME"] {
        let p = parse_aem(&text.replace("EME2000", f))
            .unwrap()
            .to_sampled(epoch)
            .unwrap();
        assert!((p.dcm_eci_from_body(0.0) * Vector3::x()).angle(&r_gcrf) < 1e-12);
    }
}

#[test]
fn reads_the_standards_own_example() {
    let aem = parse_aem(B1_EXAMPLE).unwrap();
    assert_eq!(aem.header.version, AemVersion::V1);
    assert_eq!(aem.header.originator, "NASA/JPL");
    assert_eq!(aem.header.creation_date, "2002-11-04T17:22:31");
    assert_eq!(aem.header.comments.len(), 4);
    assert_eq!(aem.segments.len(), 2);
    let (a, b) = (&aem.segments[0], &aem.segments[1]);
    assert_eq!(a.metadata.object_name, "MARS GLOBAL SURVEYOR");
    assert_eq!(b.metadata.object_name, "mars global surveyor");
    assert_eq!(a.metadata.comments.len(), 3);
    assert_eq!(
        b.metadata.comments,
        ["This block begins after trajectory correction maneuver TCM-3."]
    );
    assert_eq!(a.metadata.center_name.as_deref(), Some("mars barycenter"));
    assert_eq!(a.metadata.ref_frame_a, AemFrame::Eme2000);
    assert_eq!(a.metadata.ref_frame_b, "SC_BODY_1");
    assert_eq!(a.metadata.time_system, AemTimeSystem::Utc);
    // "hermite" of degree 7 on values only is the degree-7 polynomial.
    assert_eq!(
        a.metadata.interpolation,
        Interpolation::Lagrange { degree: 7 }
    );
    assert_eq!(b.metadata.interpolation, Interpolation::Slerp);
    assert_eq!((a.records.len(), b.records.len()), (4, 4));
    // First record, scalar last: [w, x, y, z] = [0.68427, 0.56748, 0.03146, 0.45689].
    let r = &a.records[0];
    assert_eq!(r.line, 31);
    let raw: nalgebra::Vector4<f64> = nalgebra::Vector4::new(0.56748, 0.03146, 0.45689, 0.68427);
    assert!((r.q_frame_a_from_body.coords - raw / raw.norm()).norm() < 1e-15);
    // Time tags: 22:08:04.5555 is 1 s after 22:08:03.5555.
    assert_eq!((a.records[2].epoch - a.records[1].epoch).to_seconds(), 1.0);
    assert_eq!(
        a.metadata.useable_start_time.unwrap(),
        Epoch::from_gregorian_utc(1996, 11, 28, 22, 8, 2, 555_500_000)
    );
    // As a profile: two segments; the useable spans are covered, the gap
    // between the blocks is not.
    let epoch = a.records[0].epoch;
    let p = aem.to_sampled(epoch).unwrap();
    assert_eq!(p.segments().len(), 2);
    let t = |e: Epoch| (e - epoch).to_seconds();
    let ua = (
        t(a.metadata.useable_start_time.unwrap()),
        t(a.metadata.useable_stop_time.unwrap()),
    );
    assert!(p.check_covers(ua.0, ua.1).is_ok());
    assert!(p
        .check_covers(ua.0, t(b.metadata.useable_start_time.unwrap()))
        .is_err());
    // At a node the profile is the record, precessed from EME2000 to 1996.
    let q_mod =
        AemFrame::Eme2000.q_mod_from_frame(a.records[1].epoch) * a.records[1].q_frame_a_from_body;
    assert!(angle(&p.q_eci_from_body(t(a.records[1].epoch)), &q_mod) < 1e-12);
    // Precession from 2000 back to 1996 (T = −0.031 century) turns by
    // √((ζ + z)² + Θ²) ≈ √(143² + 62²)″ ≈ 7.6e-4 rad: the profile is not EME2000.
    let d = angle(&q_mod, &a.records[1].q_frame_a_from_body);
    assert!((7e-4..8e-4).contains(&d), "{d}");
}

#[test]
fn reads_the_b2_form_of_the_example() {
    // 504.0-B-2 figure G-4: version 2.0, MESSAGE_ID, no ATTITUDE_DIR and no
    // QUATERNION_TYPE (A2B, scalar last by definition).
    let text = B1_EXAMPLE
        .replace("CCSDS_AEM_VERS = 1.0", "CCSDS_AEM_VERS = 2.0")
        .replace(
            "ORIGINATOR = NASA/JPL",
            "ORIGINATOR = NASA/JPL\nMESSAGE_ID = A7015Z3",
        )
        .replace("ATTITUDE_DIR = A2B\n", "")
        .replace("QUATERNION_TYPE = LAST\n", "");
    let b2 = parse_aem(&text).unwrap();
    let b1 = parse_aem(B1_EXAMPLE).unwrap();
    assert_eq!(b2.header.version, AemVersion::V2);
    assert_eq!(b2.header.message_id.as_deref(), Some("A7015Z3"));
    for (s2, s1) in b2.segments.iter().zip(&b1.segments) {
        for (r2, r1) in s2.records.iter().zip(&s1.records) {
            assert_eq!(
                (r2.epoch, r2.q_frame_a_from_body),
                (r1.epoch, r1.q_frame_a_from_body)
            );
        }
    }
    // Version 1.0 requires both keywords.
    let no_dir = B1_EXAMPLE.replacen("ATTITUDE_DIR = A2B\n", "", 1);
    let e = parse_aem(&no_dir).unwrap_err();
    assert_eq!(line_of(&e), 27, "{e}");
    assert!(
        e.to_string()
            .contains("missing required keyword ATTITUDE_DIR in the metadata"),
        "{e}"
    );
}

/// Each kind of bad input: the error names the line and what is wrong.
#[test]
fn bad_input_names_the_line() {
    let good_data = "2026-03-20T12:00:00 0 0 0 1\n2026-03-20T12:01:00 0 0 0.7071068 0.7071068\n";
    let good = small("EME2000", "A2B", "LAST", good_data);
    assert!(parse_aem(&good).is_ok());
    let cases: Vec<(String, usize, &str)> = vec![
        (good.replace("ORIGINATOR = TEST\n", ""), 3, "missing required keyword ORIGINATOR in the header"),
        (good.replace("OBJECT_ID = 2026-001A\n", ""), 14, "missing required keyword OBJECT_ID in the metadata"),
        (good.replace("START_TIME = 2026-03-20T12:00:00\n", ""), 14, "missing required keyword START_TIME"),
        (good.replace("QUATERNION_TYPE = LAST", "QUATERNION_TYPE = SECOND"), 14, "QUATERNION_TYPE = SECOND is not allowed; allowed: FIRST, LAST"),
        (good.replace("ATTITUDE_DIR = A2B", "ATTITUDE_DIR = UP"), 9, "ATTITUDE_DIR = UP is not allowed"),
        (good.replace("REF_FRAME_A = EME2000", "REF_FRAME_A = ITRF"), 7, "REF_FRAME_A = ITRF is not supported; supported: EME2000, ICRF, GCRF, MOD, TEME"),
        (good.replace("REF_FRAME_A = EME2000", "REF_FRAME_A = SC_BODY_1"), 7, "is a body frame"),
        (good.replace("REF_FRAME_B = SC_BODY_1", "REF_FRAME_B = EME2000"), 8, "not a spacecraft body frame"),
        (good.replace("TIME_SYSTEM = UTC", "TIME_SYSTEM = MET"), 10, "TIME_SYSTEM = MET is not supported"),
        (good.replace("ATTITUDE_TYPE = QUATERNION", "ATTITUDE_TYPE = QUATERNION/DERIVATIVE"), 13, "ATTITUDE_TYPE = QUATERNION/DERIVATIVE is not supported; supported: QUATERNION"),
        (good.replace("ATTITUDE_TYPE = QUATERNION", "ATTITUDE_TYPE = MATRIX"), 13, "ATTITUDE_TYPE = MATRIX is not allowed"),
        (good.replace("CCSDS_AEM_VERS = 1.0", "CCSDS_AEM_VERS = 3.0"), 1, "CCSDS_AEM_VERS = 3.0 is not allowed"),
        (good.replace("CCSDS_AEM_VERS = 1.0\n", ""), 1, "does not start like a CCSDS AEM: its first non-blank line must be CCSDS_AEM_VERS = 1.0 or 2.0"),
        (good.replace("0 0 0.7071068 0.7071068\n", "0 0 0.7071068 0.7071068\nCOMMENT late\n"), 19, "COMMENT line inside the data: comments are allowed only at the start of a data section"),
        (good.replace("OBJECT_NAME = SAT", "OBJECT_NAME = SAT\nOBJECT_NAME = SAT2"), 6, "OBJECT_NAME given twice"),
        (good.replace("OBJECT_NAME = SAT", "OBJECT_COLOUR = RED"), 5, "unknown keyword OBJECT_COLOUR in the metadata"),
        (good.replace("0 0 0 1\n", "0 0 1\n"), 17, "data line has 4 fields; ATTITUDE_TYPE = QUATERNION needs 5 (epoch, Q1, Q2, Q3, QC)"),
        (good.replace("0 0 0 1\n", "0 0 0 1 0\n"), 17, "data line has 6 fields"),
        (good.replace("0 0 0 1\n", "0 0 0 0.999\n"), 17, "quaternion norm 0.999000000 is not 1 (tolerance 2e-5)"),
        (good.replace("0 0 0 1\n", "0 0 x 1\n"), 17, "Q3 \"x\" is not a finite number"),
        (good.replace("0 0 0 1\n", "0 0 NaN 1\n"), 17, "Q3 \"NaN\" is not a finite number"),
        (good.replace("12:01:00 0 0", "12:00:00 0 0"), 18, "does not come after 2026-03-20T12:00:00.000000000 at line 17"),
        (good.replace("12:01:00 0 0", "11:59:00 0 0"), 18, "time tags must increase"),
        (good.replace("T12:01:00 0 0", "T13:01:00 0 0"), 18, "outside the block's START_TIME"),
        (good.replace("T12:01:00 0 0", "-02-30T12:01:00 0 0").replace("2026-03-20-02-30", "2026-02-30"), 18, "no such day in that month"),
        (good.replace("2026-03-20T12:01:00 0 0", "2026-03-20T25:01:00 0 0"), 18, "hour, minute or second out of range"),
        (good.replace("2026-03-20T12:01:00 0 0", "2026/03/20T12:01:00 0 0"), 18, "bad epoch"),
        (good.replace("STOP_TIME = 2026-03-20T13:00:00", "STOP_TIME = 2026-03-20T11:00:00"), 12, "STOP_TIME is before START_TIME"),
        (good.replace("DATA_STOP\n", ""), 18, "the message ends inside the data; expected DATA_STOP"),
        (good.replace("META_STOP\n", ""), 15, "unexpected \"DATA_START\""),
        (good.replace("DATA_START\n", ""), 16, "expected DATA_START"),
        (good.replace("META_START\n", ""), 4, "unknown keyword OBJECT_NAME in the header"),
        (good.replace(good_data, ""), 17, "a data block holds no data line"),
        (good.replace("QUATERNION_TYPE = LAST", "QUATERNION_TYPE = LAST\nINTERPOLATION_METHOD = LAGRANGE"), 16, "missing required keyword INTERPOLATION_DEGREE"),
        (good.replace("QUATERNION_TYPE = LAST", "QUATERNION_TYPE = LAST\nINTERPOLATION_METHOD = LAGRANGE\nINTERPOLATION_DEGREE = 12"), 16, "INTERPOLATION_DEGREE = 12 is not supported"),
        (good.replace("QUATERNION_TYPE = LAST", "QUATERNION_TYPE = LAST\nINTERPOLATION_METHOD = SPLINE"), 15, "INTERPOLATION_METHOD = SPLINE is not supported"),
        (good.replace("CREATION_DATE = 2026-01-01T00:00:00", "CREATION_DATE = yesterday"), 2, "bad epoch \"yesterday\""),
        (format!("{good}META_START\nOBJECT_NAME = X\n"), 21, "the message ends inside the metadata"),
        (format!("{good}junk\n"), 20, "unexpected \"junk\"; expected META_START"),
    ];
    for (text, line, needle) in cases {
        let e = parse_aem(&text).expect_err(needle);
        let msg = e.to_string();
        assert!(msg.contains(needle), "{needle:?} not in {msg:?}");
        assert_eq!(line_of(&e), line, "{msg}");
        assert!(msg.starts_with(&format!("line {line}: ")), "{msg}");
    }
    // A second block may not start before the first stops, nor change the
    // time system.
    let second = good.split_once("META_START\n").unwrap().1;
    let two = format!("{good}META_START\n{second}");
    let e = parse_aem(&two).unwrap_err();
    assert!(
        e.to_string().contains(
            "START_TIME 2026-03-20T12:00:00.000000000 is before the previous block's STOP_TIME"
        ),
        "{e}"
    );
    let later = second.replace("T12:", "T14:").replace("T13:", "T15:");
    assert!(parse_aem(&format!("{good}META_START\n{later}")).is_ok());
    let tai = later.replace("TIME_SYSTEM = UTC", "TIME_SYSTEM = TAI");
    let e = parse_aem(&format!("{good}META_START\n{tai}")).unwrap_err();
    assert!(e.to_string().contains("TIME_SYSTEM TAI differs"), "{e}");
}

#[test]
fn a_byte_order_mark_is_accepted_and_foreign_files_are_not_echoed() {
    let good_data = "2026-03-20T12:00:00 0 0 0 1\n";
    let good = small("EME2000", "A2B", "LAST", good_data);
    let with_bom = format!("\u{feff}{good}");
    assert_eq!(parse_aem(&with_bom).unwrap(), parse_aem(&good).unwrap());
    // A file that is not an AEM: said so, nothing of it quoted.
    let e = parse_aem("password = hunter2\nmore\n")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("does not start like a CCSDS AEM") && !e.contains("hunter2"),
        "{e}"
    );
    // A CR-only file is one line: its message stays short.
    let cr = good.replace('\n', "\r");
    let e = parse_aem(&cr.repeat(1000)).unwrap_err().to_string();
    assert!(e.len() < 300 && !e.contains('\r'), "{e}");
    // A 10 MB keyword value is cut.
    let huge = good.replace(
        "ATTITUDE_DIR = A2B",
        &format!("ATTITUDE_DIR = {}", "x".repeat(10_000_000)),
    );
    let e = parse_aem(&huge).unwrap_err().to_string();
    assert!(
        e.contains("ATTITUDE_DIR = xxxx") && e.contains("(10000000 characters)") && e.len() < 300,
        "{e}"
    );
    let huge = good.replace(
        "TIME_SYSTEM = UTC",
        &format!("TIME_SYSTEM = {}", "\u{1}".repeat(100_000)),
    );
    let e = parse_aem(&huge).unwrap_err().to_string();
    assert!(e.contains("TIME_SYSTEM = \\u{1}") && e.len() < 700, "{e}");
}

#[test]
fn size_limits_are_enforced() {
    let data =
        "2026-03-20T12:00:00 0 0 0 1\n2026-03-20T12:01:00 0 0 0 1\n2026-03-20T12:02:00 0 0 0 1\n";
    let text = small("MOD", "A2B", "LAST", data);
    assert!(parse_limited(&text, 10_000, 3).is_ok());
    let e = parse_limited(&text, 10_000, 2).unwrap_err();
    assert_eq!(e.to_string(), "line 19: more than 2 data lines");
    let e = parse_limited(&text, 100, 3).unwrap_err();
    assert!(matches!(e, AemError::TooLarge { max: 100, .. }), "{e}");
    assert_eq!(
        (MAX_AEM_BYTES, MAX_AEM_RECORDS),
        (256 * 1024 * 1024, 2_000_000)
    );
}

#[test]
fn epochs_in_every_form_and_time_system() {
    let u = AemTimeSystem::Utc;
    // Day of year = calendar date (2024 is a leap year: day 061 is 1 March).
    for (doy, cal) in [
        ("2024-061T00:00:00", "2024-03-01T00:00:00"),
        ("2023-060T06:30:00", "2023-03-01T06:30:00"),
        ("2024-366T23:59:59.5", "2024-12-31T23:59:59.5"),
        ("2026-001T00:00:00Z", "2026-01-01T00:00:00"),
    ] {
        assert_eq!(
            parse_epoch(doy, u).unwrap(),
            parse_epoch(cal, u).unwrap(),
            "{doy}"
        );
    }
    assert_eq!(
        parse_epoch("2026-03-20T12:00:00.123456789", u).unwrap(),
        Epoch::from_gregorian_utc(2026, 3, 20, 12, 0, 0, 123_456_789)
    );
    // Beyond the nanosecond the digits are dropped.
    assert_eq!(
        parse_epoch("2026-03-20T12:00:00.1234567891234", u).unwrap(),
        Epoch::from_gregorian_utc(2026, 3, 20, 12, 0, 0, 123_456_789)
    );
    // TT runs 69.184 s ahead of UTC in 2026, TAI 37 s, GPS 18 s.
    let noon = parse_epoch("2026-03-20T12:00:00", u).unwrap();
    for (ts, ahead_s) in [
        (AemTimeSystem::Tt, 69.184),
        (AemTimeSystem::Tai, 37.0),
        (AemTimeSystem::Gps, 18.0),
    ] {
        let e = parse_epoch("2026-03-20T12:00:00", ts).unwrap();
        assert!(((noon - e).to_seconds() - ahead_s).abs() < 1e-9, "{ts:?}");
    }
    // The leap second at the end of 2016 is one second after 23:59:59.
    let a = parse_epoch("2016-12-31T23:59:59", u).unwrap();
    let b = parse_epoch("2016-12-31T23:59:60", u).unwrap();
    let c = parse_epoch("2017-01-01T00:00:00", u).unwrap();
    assert_eq!(((b - a).to_seconds(), (c - b).to_seconds()), (1.0, 1.0));
    for bad in [
        "2026-03-20",
        "2026-03-20T12:00",
        "2026-3-20T12:00:00",
        "2026-02-29T12:00:00",
        "2024-367T00:00:00",
        "2026-13-01T00:00:00",
        "1899-12-31T23:59:59",
        "2200-01-01T00:00:00",
        "2026-03-20T12:00:60",
        "2026-03-20T12:00:00.",
        "2026-03-20T12:00:00.5x",
        "+026-03-20T12:00:00",
        "2026-03-20T12:00:00ZZ",
        "",
    ] {
        assert!(parse_epoch(bad, u).is_err(), "{bad}");
    }
    assert!(parse_epoch("2016-12-31T23:59:60", AemTimeSystem::Tai).is_err());
    // On the mission time axis a UTC file across that leap second counts it.
    let data =
        "2016-12-31T23:59:59 0 0 0 1\n2016-12-31T23:59:60 0 0 0 1\n2017-01-01T00:00:00 0 0 0 1\n";
    let text = small("MOD", "A2B", "LAST", data)
        .replace(
            "START_TIME = 2026-03-20T12:00:00",
            "START_TIME = 2016-12-31T23:00:00",
        )
        .replace(
            "STOP_TIME = 2026-03-20T13:00:00",
            "STOP_TIME = 2017-01-01T01:00:00",
        );
    let p = parse_aem(&text)
        .unwrap()
        .to_sampled(utc("2016-12-31T23:59:59 UTC"))
        .unwrap();
    assert_eq!(p.segments()[0].times_s(), [0.0, 1.0, 2.0]);
}

/// A slew relative to an LVLH hold, to write and read back.
struct SlewInLvlh {
    hold: LvlhHold,
    axis: nalgebra::Unit<Vector3<f64>>,
}

impl SlewInLvlh {
    fn theta(&self, t: f64) -> f64 {
        // 40° in 300 s, smooth at both ends.
        0.5 * 40f64.to_radians() * (1.0 - (std::f64::consts::PI * t / 300.0).cos())
    }
}

impl AttitudeProfile for SlewInLvlh {
    fn dcm_eci_from_body(&self, t: f64) -> Rotation3<f64> {
        self.q_eci_from_body(t).to_rotation_matrix()
    }
    fn body_rate_body(&self, _t: f64) -> Vector3<f64> {
        Vector3::zeros()
    }
    fn q_eci_from_body(&self, t: f64) -> UnitQuaternion<f64> {
        self.hold.q_eci_from_body(t) * UnitQuaternion::from_axis_angle(&self.axis, self.theta(t))
    }
}

/// `log` of a unit quaternion as a rotation vector, accurate when small.
fn rotation_vector(q: &UnitQuaternion<f64>) -> Vector3<f64> {
    let (w, v) = if q.w < 0.0 {
        (-q.w, -q.imag())
    } else {
        (q.w, q.imag())
    };
    let s = v.norm();
    if s == 0.0 {
        return Vector3::zeros();
    }
    v * (2.0 * s.atan2(w) / s)
}

#[test]
fn round_trip_keeps_the_nodes_and_stays_within_the_interpolation_bound() {
    let epoch = utc("2026-06-21T10:00:00 UTC");
    let truth = SlewInLvlh {
        hold: LvlhHold::new(
            CircularOrbit::from_ltan(685.0, 98.13f64.to_radians(), 10.5),
            EulerOffsets::from_deg(5.0, -20.0, 0.0),
        ),
        axis: nalgebra::Unit::new_normalize(Vector3::new(1.0, -0.5, 0.2)),
    };
    let h = 5.0;
    let nodes: Vec<f64> = (0..=60).map(|i| i as f64 * h).collect();
    for (frame, version, qtype, ts) in [
        (
            AemFrame::Eme2000,
            AemVersion::V1,
            QuaternionType::Last,
            AemTimeSystem::Utc,
        ),
        (
            AemFrame::Gcrf,
            AemVersion::V1,
            QuaternionType::First,
            AemTimeSystem::Tt,
        ),
        (
            AemFrame::Mod,
            AemVersion::V2,
            QuaternionType::Last,
            AemTimeSystem::Tai,
        ),
        (
            AemFrame::Icrf,
            AemVersion::V1,
            QuaternionType::Last,
            AemTimeSystem::Gps,
        ),
        (
            AemFrame::Teme,
            AemVersion::V2,
            QuaternionType::Last,
            AemTimeSystem::Tdb,
        ),
    ] {
        let mut opts = AemWriteOptions::new("IMAGER-1", "2026-042A", "ADKIT", epoch);
        opts.ref_frame_a = frame;
        opts.version = version;
        opts.quaternion_type = qtype;
        opts.time_system = ts;
        opts.comments = vec!["round-trip test".into()];
        let text = write_aem(&truth, InertialFrame::MeanOfDate, epoch, &nodes, &opts).unwrap();
        let aem = parse_aem(&text).unwrap();
        let m = &aem.segments[0].metadata;
        assert_eq!(
            (m.ref_frame_a, m.time_system, m.quaternion_type),
            (frame, ts, qtype)
        );
        assert_eq!(m.interpolation, Interpolation::Slerp);
        let p = aem.to_sampled(epoch).unwrap();
        assert!(p.check_covers(0.0, 300.0).is_ok());
        // The nodes come back on the same time axis, to 1e-12 rad.
        let seg = &p.segments()[0];
        for (t, q) in seg.times_s().iter().zip(seg.q_eci_from_body()) {
            assert!((t - nodes[(t / h).round() as usize]).abs() < 1e-9);
            let e = angle(q, &truth.q_eci_from_body(*t));
            assert!(e < 1e-12, "{frame:?} t = {t}: {e} rad");
        }
        // Between them, within h²/8·max|r̈| (r = log(q_k* q(t)), from the
        // generating profile by central differences, +2 %).
        for w in nodes.windows(2) {
            let q_k = truth.q_eci_from_body(w[0]);
            let r = |t: f64| rotation_vector(&(q_k.inverse() * truth.q_eci_from_body(t)));
            let d = 0.05;
            let mut r_ddot_max: f64 = 0.0;
            let mut t = w[0];
            while t <= w[1] + 1e-9 {
                r_ddot_max = r_ddot_max.max(((r(t + d) - 2.0 * r(t) + r(t - d)) / (d * d)).norm());
                t += 0.1;
            }
            let bound = h * h / 8.0 * r_ddot_max * 1.02 + 1e-12;
            for j in 1..5 {
                let t = w[0] + h * j as f64 / 5.0;
                let e = angle(&p.q_eci_from_body(t), &truth.q_eci_from_body(t));
                assert!(e <= bound, "{frame:?} t = {t}: {e} > {bound}");
            }
        }
    }
}

#[test]
fn writer_refuses_bad_input_and_writes_the_standard_layout() {
    let epoch = utc("2026-06-21T10:00:00 UTC");
    let hold = LvlhHold::new(
        CircularOrbit::from_ltan(685.0, 1.7, 10.5),
        EulerOffsets::default(),
    );
    let opts = AemWriteOptions::new("SAT", "2026-001A", "ADKIT", epoch);
    let w = |times: &[f64], o: &AemWriteOptions| {
        write_aem(&hold, InertialFrame::MeanOfDate, epoch, times, o)
    };
    assert!(w(&[], &opts).is_err());
    assert!(w(&[0.0, 0.0], &opts).is_err());
    assert!(w(&[0.0, f64::NAN], &opts).is_err());
    assert!(w(&[f64::INFINITY], &opts).is_err());
    assert!(write_aem(&hold, InertialFrame::PaperSunFixed, epoch, &[0.0], &opts).is_err());
    let mut bad = opts.clone();
    bad.object_name = "TWO\nLINES".into();
    assert!(w(&[0.0], &bad)
        .unwrap_err()
        .to_string()
        .contains("OBJECT_NAME"));
    let mut bad = opts.clone();
    bad.ref_frame_b = "ICRF".into();
    assert!(w(&[0.0], &bad).is_err());
    let mut bad = opts.clone();
    bad.comments = vec!["bell\u{7}".into()];
    assert!(w(&[0.0], &bad).is_err());
    // Year range.
    assert!(w(&[0.0, 200.0 * 365.25 * crate::constants::S_PER_DAY], &opts).is_err());
    // The layout: header, one metadata block, data; version 1.0 keywords.
    let text = w(&[0.0, 0.5, 61.0], &opts).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines[0], "CCSDS_AEM_VERS = 1.0");
    assert_eq!(lines[1], "CREATION_DATE = 2026-06-21T10:00:00.000000000");
    for key in [
        "META_START",
        "REF_FRAME_A = EME2000",
        "REF_FRAME_B = SC_BODY_1",
        "ATTITUDE_DIR = A2B",
        "TIME_SYSTEM = UTC",
        "START_TIME = 2026-06-21T10:00:00.000000000",
        "STOP_TIME = 2026-06-21T10:01:01.000000000",
        "ATTITUDE_TYPE = QUATERNION",
        "QUATERNION_TYPE = LAST",
        "INTERPOLATION_METHOD = LINEAR",
        "META_STOP",
        "DATA_START",
        "DATA_STOP",
    ] {
        assert!(lines.contains(&key), "{key} missing from\n{text}");
    }
    assert!(lines
        .iter()
        .any(|l| l.starts_with("2026-06-21T10:00:00.500000000 ")));
    // Version 2.0 drops ATTITUDE_DIR and QUATERNION_TYPE.
    let mut v2 = opts.clone();
    v2.version = AemVersion::V2;
    let text = w(&[0.0], &v2).unwrap();
    assert!(!text.contains("ATTITUDE_DIR") && !text.contains("QUATERNION_TYPE"));
    assert!(parse_aem(&text).is_ok());
}

#[test]
fn lagrange_interpolation_is_written_and_read_back() {
    let epoch = utc("2026-06-21T10:00:00 UTC");
    let hold = LvlhHold::new(
        CircularOrbit::from_ltan(685.0, 1.7, 10.5),
        EulerOffsets::from_deg(10.0, 0.0, 0.0),
    );
    let mut opts = AemWriteOptions::new("SAT", "2026-001A", "ADKIT", epoch);
    opts.interpolation = Interpolation::Lagrange { degree: 5 };
    let times: Vec<f64> = (0..20).map(|i| i as f64 * 30.0).collect();
    let text = write_aem(&hold, InertialFrame::MeanOfDate, epoch, &times, &opts).unwrap();
    assert!(text.contains("INTERPOLATION_METHOD = LAGRANGE\nINTERPOLATION_DEGREE = 5\n"));
    let aem = parse_aem(&text).unwrap();
    assert_eq!(
        aem.segments[0].metadata.interpolation,
        Interpolation::Lagrange { degree: 5 }
    );
    let p = aem.to_sampled(epoch).unwrap();
    // Degree 5 over 30 s steps of a 1.1e-3 rad/s turn: far below 1e-12.
    for t in [15.0, 100.0, 401.0] {
        assert!(angle(&p.q_eci_from_body(t), &hold.q_eci_from_body(t)) < 1e-12);
    }
}

#[test]
fn read_aem_reads_a_file_and_names_a_missing_one() {
    let dir = std::env::temp_dir().join(format!("adkit-aem-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("example.aem");
    std::fs::write(&path, B1_EXAMPLE).unwrap();
    assert_eq!(read_aem(&path).unwrap(), parse_aem(B1_EXAMPLE).unwrap());
    std::fs::write(&path, [0xffu8, 0xfe, 0x00]).unwrap();
    assert!(read_aem(&path)
        .unwrap_err()
        .to_string()
        .contains("not UTF-8"));
    let missing = dir.join("missing.aem");
    let e = read_aem(&missing).unwrap_err().to_string();
    assert!(
        e.starts_with("cannot read AEM file") && e.contains("missing.aem"),
        "{e}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Mutations of a valid message: delete, duplicate or garble one line, or
/// cut the text anywhere.
fn mutate(text: &str, kind: u8, at: usize, junk: &str) -> String {
    let lines: Vec<&str> = text.lines().collect();
    let i = at % lines.len();
    let mut out: Vec<String> = lines.iter().map(|s| s.to_string()).collect();
    match kind % 5 {
        0 => {
            out.remove(i);
        }
        1 => out.insert(i, lines[i].to_string()),
        2 => out[i] = junk.to_string(),
        3 => out[i] = format!("{}{junk}", lines[i]),
        _ => {
            let mut cut = at % (text.len() + 1);
            while !text.is_char_boundary(cut) {
                cut -= 1;
            }
            return text[..cut].to_string();
        }
    }
    out.join("\n")
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 512, .. ProptestConfig::default() })]

    /// Random text never panics the reader.
    #[test]
    fn prop_random_text_never_panics(text in "\\PC{0,400}") {
        let _ = parse_aem(&text);
    }

    /// Random KVN-looking lines never panic the reader.
    #[test]
    fn prop_kvn_like_text_never_panics(
        lines in proptest::collection::vec(
            prop_oneof![
                Just("CCSDS_AEM_VERS = 1.0".to_string()),
                Just("META_START".to_string()),
                Just("META_STOP".to_string()),
                Just("DATA_START".to_string()),
                Just("DATA_STOP".to_string()),
                "[A-Z_]{1,20} = [ -~]{0,30}",
                "[0-9]{4}-[0-9]{2,3}(-[0-9]{2})?T[0-9]{2}:[0-9]{2}:[0-9]{2}(\\.[0-9]{0,12})?( [-+]?[0-9.e]{1,8}){0,6}",
            ],
            0..40,
        )
    ) {
        let _ = parse_aem(&lines.join("\n"));
    }

    /// Mutations of the standard's example never panic the reader or the
    /// conversion to a profile.
    #[test]
    fn prop_mutated_example_never_panics(kind in 0u8..5, at in 0usize..10_000, junk in "[ -~]{0,60}") {
        let text = mutate(B1_EXAMPLE, kind, at, &junk);
        if let Ok(aem) = parse_aem(&text) {
            let epoch = aem.segments[0].records[0].epoch;
            if let Ok(p) = aem.to_sampled(epoch) {
                let (a, b) = p.span_s();
                for t in [a - 1.0, a, 0.5 * (a + b), b, b + 1.0] {
                    let q = p.q_eci_from_body(t);
                    prop_assert!((q.norm() - 1.0).abs() < 1e-9);
                }
            }
        }
    }
}
