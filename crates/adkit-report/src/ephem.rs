//! `adkit ephem` output: Sun and Moon unit vectors at epochs.

use adkit::ephem::almanac::{moon_position_mod_km, sun_direction_mod};
use adkit::time::julian_centuries_tt;
use hifitime::{Epoch, TimeScale};
use serde_json::{json, Value};

/// The frame name printed with every vector.
pub const FRAME: &str = "geocentric, mean equator and mean equinox of date (MOD); Vallado Alg. 29/31 low-precision series";

fn sample(epoch: Epoch) -> Value {
    let t = julian_centuries_tt(epoch);
    let s = sun_direction_mod(t);
    let m = moon_position_mod_km(t);
    let d = m.norm();
    json!({
        "epoch": epoch.to_gregorian_str(TimeScale::UTC),
        "sun_eci": [s.x, s.y, s.z],
        "moon_eci": [m.x / d, m.y / d, m.z / d],
        "moon_distance_km": d,
        "frame": FRAME,
    })
}

/// One JSON object per epoch.
pub fn ephem_samples(epochs: &[Epoch]) -> Vec<Value> {
    epochs.iter().map(|e| sample(*e)).collect()
}

/// JSON: an object for one epoch, an array for several.
pub fn ephem_json(epochs: &[Epoch]) -> Value {
    let mut v = ephem_samples(epochs);
    if v.len() == 1 {
        v.remove(0)
    } else {
        Value::Array(v)
    }
}

/// Aligned text.
pub fn ephem_text(epochs: &[Epoch]) -> String {
    let mut s = format!("# frame: {FRAME}\n");
    s.push_str(&format!(
        "{:<32} {:>10} {:>10} {:>10}   {:>10} {:>10} {:>10}\n",
        "epoch (UTC)", "sun_x", "sun_y", "sun_z", "moon_x", "moon_y", "moon_z"
    ));
    for v in ephem_samples(epochs) {
        let f = |k: &str, i: usize| v[k][i].as_f64().unwrap_or(f64::NAN);
        s.push_str(&format!(
            "{:<32} {:>10.6} {:>10.6} {:>10.6}   {:>10.6} {:>10.6} {:>10.6}\n",
            v["epoch"].as_str().unwrap_or(""),
            f("sun_eci", 0),
            f("sun_eci", 1),
            f("sun_eci", 2),
            f("moon_eci", 0),
            f("moon_eci", 1),
            f("moon_eci", 2)
        ));
    }
    s
}
