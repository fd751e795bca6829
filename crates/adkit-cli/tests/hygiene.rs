//! Output hygiene: what a user's outputs say, beyond the numbers.

mod common;
use common::adkit;

const QUICK: [&str; 4] = ["--set", "covariance.orbits=2", "--set", "keepout.step_s=20"];

fn json(args: &[&str]) -> (String, serde_json::Value) {
    let o = adkit(args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8(o.stdout).unwrap();
    let v = serde_json::from_str(&text).unwrap();
    (text, v)
}

/// No `-0.0` in the JSON (an `f64` sum of no intervals is `-0.0`): the
/// k-of-n availability's `time_with_fewer_s` of a case that never has
/// fewer trackers is `0.0`.
#[test]
fn json_outputs_hold_no_negative_zero() {
    let mut a = vec!["keepout", "--json"];
    a.extend(QUICK);
    let (text, v) = json(&a);
    assert!(!text.contains("-0.0"), "keepout --json holds -0.0");
    let zero = v["availability"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|s| s["k_of_n"]["time_with_fewer_s"].as_f64() == Some(0.0))
        .count();
    assert!(zero > 0, "{}", v["availability"]);
    let mut a = vec!["covariance", "--json"];
    a.extend(QUICK);
    let (text, _) = json(&a);
    assert!(!text.contains("-0.0"), "covariance --json holds -0.0");
}

/// `adkit covariance` states the knowledge verdicts of `[requirements]`,
/// in text and JSON: per axis, the worst peak over the cases against the
/// limit, checked here against the cases' own peaks in the same JSON.
#[test]
fn covariance_prints_the_knowledge_verdicts() {
    let sets = [
        "--set",
        "covariance.orbits=2",
        "--set",
        "requirements.attitude_knowledge_arcsec_3sigma=[10.0,12.0,200.0]",
    ];
    let mut a = vec!["covariance", "--json"];
    a.extend(sets);
    let (_, v) = json(&a);
    let verdicts = v["verdicts"].as_array().unwrap();
    let cases = v["cases"].as_array().unwrap();
    let att: Vec<&serde_json::Value> = verdicts
        .iter()
        .filter(|x| x.get("achieved_arcsec_3sigma").is_some())
        .collect();
    assert_eq!(att.len(), 3, "{verdicts:?}");
    for (axis, (x, limit)) in att.iter().zip([10.0, 12.0, 200.0]).enumerate() {
        let (worst, case) = cases
            .iter()
            .map(|c| {
                (
                    c["peak_attitude_3sigma_arcsec"][axis].as_f64().unwrap(),
                    c["name"].as_str().unwrap(),
                )
            })
            .fold((f64::MIN, ""), |a, b| if b.0 > a.0 { b } else { a });
        let got = x["achieved_arcsec_3sigma"].as_f64().unwrap();
        assert!((got - worst).abs() <= 1e-9 * worst, "{x}: {got} vs {worst}");
        assert_eq!(x["required_arcsec_3sigma"].as_f64(), Some(limit));
        assert_eq!(x["pass"].as_bool(), Some(worst <= limit), "{x}");
        let margin = x["margin_arcsec_3sigma"].as_f64().unwrap();
        assert!((margin - (limit - worst)).abs() <= 1e-9 * limit, "{x}");
        assert!(x["worst_case"].as_str().unwrap().contains(case), "{x}");
    }
    // The text: one line per verdict, PASS or FAIL as in the JSON.
    let mut a = vec!["covariance"];
    a.extend(sets);
    let o = adkit(&a);
    assert!(o.status.success());
    let text = String::from_utf8(o.stdout).unwrap();
    let lines: Vec<&str> = text
        .lines()
        .filter(|l| l.contains(": PASS (worst") || l.contains(": FAIL (worst"))
        .collect();
    assert_eq!(lines.len(), verdicts.len(), "{text}");
    for (l, x) in lines.iter().zip(verdicts) {
        let pass = x["pass"].as_bool().unwrap();
        assert!(
            l.contains(if pass { ": PASS" } else { ": FAIL" }),
            "{l} vs {x}"
        );
    }
}
