//! The Allan-variance closed forms, the overlapping estimator and its
//! confidence intervals, and `study::gyro::allan`, against independent
//! results: numeric integration of the Allan-variance definition over the
//! power spectral density, asymptotes, an exact discrete derivation, a
//! direct second estimator, Monte Carlo, published χ² tables.

use adkit::scenario::{load_scenario, DEFAULT_SCENARIO_TOML, EMBEDDED_ORIGIN};
use adkit::sensors::allan::*;
use adkit::study::gyro::{allan, AllanOptions};
use adkit::units::*;
use rand::Rng;
use rand_distr::StandardNormal;

/// `σ²(T) = 4 ∫₀^∞ S(f) sin⁴(πfT)/(πfT)² df` (IEEE Std 952-1997 eq. C.2,
/// `S` the two-sided rate PSD), with `x = πfT`, by Simpson's rule: in `ln x`
/// on `[1e-9, 1]` (so a PSD corner at small `x` is resolved), linear on
/// `[1, x_max]`, plus the tail of a `1/x²`-decaying integrand (mean of sin⁴
/// is 3/8) when `white_tail` is the PSD's limit.
fn avar_from_psd(psd: impl Fn(f64) -> f64, t: f64, x_max: f64, white_tail: f64) -> f64 {
    let g = |x: f64| {
        let s = x.sin();
        psd(x / (std::f64::consts::PI * t)) * s.powi(4) / (x * x)
    };
    let simpson = |f: &dyn Fn(f64) -> f64, a: f64, b: f64, n: usize| {
        let h = (b - a) / n as f64;
        let mut sum = f(a) + f(b);
        for i in 1..n {
            sum += f(a + i as f64 * h) * if i % 2 == 1 { 4.0 } else { 2.0 };
        }
        sum * h / 3.0
    };
    let low = simpson(&|u: f64| g(u.exp()) * u.exp(), (1e-9f64).ln(), 0.0, 40_000);
    let high = simpson(&g, 1.0, x_max, 400_000);
    let integral = low + high + white_tail * 3.0 / (8.0 * x_max);
    4.0 * integral / (std::f64::consts::PI * t)
}

#[test]
fn val_closed_forms_match_the_psd_integral() {
    let (n, k, sigma, tau) = (3.0e-6, 2.0e-8, 1.0e-6, 300.0);
    let two_pi = 2.0 * std::f64::consts::PI;
    for t in [0.5, 10.0, 300.0, 567.0, 5000.0] {
        // ARW: S = N².
        let num = avar_from_psd(|_| n * n, t, 2000.0, n * n);
        let closed = allan_variance_arw(n, t);
        assert!((num / closed - 1.0).abs() < 1e-4, "arw {t}: {num} {closed}");
        // RRW: S = K²/(2πf)².
        let num = avar_from_psd(|f| k * k / (two_pi * f).powi(2), t, 2000.0, 0.0);
        let closed = allan_variance_rrw(k, t);
        assert!((num / closed - 1.0).abs() < 1e-4, "rrw {t}: {num} {closed}");
        // Gauss-Markov: R = σ² e^{−|t|/τ}, S = 2σ²τ/(1 + (2πfτ)²).
        let num = avar_from_psd(
            |f| 2.0 * sigma * sigma * tau / (1.0 + (two_pi * f * tau).powi(2)),
            t,
            2000.0,
            0.0,
        );
        let closed = allan_variance_gauss_markov(sigma, tau, t);
        assert!((num / closed - 1.0).abs() < 1e-4, "gm {t}: {num} {closed}");
    }
    assert_eq!(allan_variance_gauss_markov(0.0, 10.0, 5.0), 0.0);
}

#[test]
fn val_gauss_markov_asymptotes() {
    // T ≪ τ: a rate random walk of K² = 2σ²/τ; T ≫ τ: an angle random walk
    // of N² = 2σ²τ (El-Sheimy, Hou & Niu 2008, section II).
    let (sigma, tau): (f64, f64) = (2.0e-6, 100.0);
    let t = 1e-4 * tau;
    let k = (2.0 * sigma * sigma / tau).sqrt();
    let r = allan_variance_gauss_markov(sigma, tau, t) / allan_variance_rrw(k, t);
    assert!((r - 1.0).abs() < 1e-4, "{r}");
    let t = 1e6 * tau;
    let n = (2.0 * sigma * sigma * tau).sqrt();
    let r = allan_variance_gauss_markov(sigma, tau, t) / allan_variance_arw(n, t);
    assert!((r - 1.0).abs() < 1e-5, "{r}");
}

#[test]
fn val_gauss_markov_peak() {
    let (ratio, a) = gauss_markov_peak();
    // Published: about 0.618σ at 1.89τ (El-Sheimy, Hou & Niu 2008).
    assert!((ratio - 0.618).abs() < 0.002, "{ratio}");
    assert!((a - 1.89).abs() < 0.01, "{a}");
    // Exactly: 0.6173642831σ at 1.8926178312τ, from a separate golden
    // section (200 iterations, Python floats) of the closed form
    // (2a − 3 + 4e^{−a} − e^{−2a})/a², written out independently.
    assert!((ratio - 0.617_364_283_1).abs() < 1e-9, "{ratio}");
    assert!((a - 1.892_617_831).abs() < 1e-5, "{a}");
    // A maximum: the closed form is lower on both sides.
    let f = |a: f64| allan_variance_gauss_markov(1.0, 1.0, a).sqrt();
    assert!((f(a) - ratio).abs() < 1e-12);
    assert!(f(a * 0.99) < f(a) && f(a * 1.01) < f(a));
    // The scenario's Allan-floor conversion uses the same peak, found by
    // its own numeric search (sensors.rs): the two agree.
    assert!(
        (ratio - adkit::sensors::GM_ALLAN_PEAK_RATIO).abs() < 1e-8,
        "{ratio}"
    );
    assert!(
        (a - adkit::sensors::GM_ALLAN_PEAK_T_OVER_TAU).abs() < 1e-4,
        "{a}"
    );
}

#[test]
fn val_floor_of_arw_and_rrw() {
    // N²/T + K²T/3 is smallest at T = √3 N/K, where it is 2NK/√3.
    let m = AllanModel {
        arw_rad_per_sqrt_s: 3.4e-8,
        rrw_rad_per_sqrt_s3: 1.5e-10,
        gm_sigma_rad_per_s: 0.0,
        gm_correlation_time_s: 0.0,
    };
    let (t, adev) = m.floor(0.25, 1e6);
    let (n, k) = (m.arw_rad_per_sqrt_s, m.rrw_rad_per_sqrt_s3);
    let t_exact = 3f64.sqrt() * n / k;
    assert!((t / t_exact - 1.0).abs() < 1e-4, "{t} {t_exact}");
    assert!((adev / (2.0 * n * k / 3f64.sqrt()).sqrt() - 1.0).abs() < 1e-9);
    // Log-log slopes: −1 far below, +1 far above.
    assert!((m.log_slope(1e-3 * t_exact) + 1.0).abs() < 1e-5);
    assert!((m.log_slope(1e3 * t_exact) - 1.0).abs() < 1e-5);
}

/// A direct estimator: cluster averages, then the overlapping differences.
fn direct_avar(y: &[f64], m: usize) -> f64 {
    let means: Vec<f64> = (0..=y.len() - m)
        .map(|k| y[k..k + m].iter().sum::<f64>() / m as f64)
        .collect();
    let d: Vec<f64> = (0..means.len() - m)
        .map(|k| means[k + m] - means[k])
        .collect();
    d.iter().map(|x| x * x).sum::<f64>() / (2.0 * d.len() as f64)
}

#[test]
fn val_estimator_matches_a_direct_computation() {
    let mut rng = adkit::montecarlo::rng::run_rng(7, 0);
    let y: Vec<f64> = (0..500)
        .map(|i| 1.0 + 1e-3 * i as f64 + rng.sample::<f64, _>(StandardNormal))
        .collect();
    let est = overlapping_adev(&y, 0.5, &[1, 3, 10, 77, 250, 251]);
    assert_eq!(est.len(), 5, "2m > n is skipped");
    for e in &est {
        let d = direct_avar(&y, e.cluster_size);
        assert!((e.avar / d - 1.0).abs() < 1e-10, "{} {d}", e.avar);
        assert_eq!(e.terms, 500 - 2 * e.cluster_size + 1);
        assert_eq!(e.cluster_time_s, 0.5 * e.cluster_size as f64);
    }
}

/// True when `model` is inside the interval `(lo, hi)` around `est` widened
/// by `factor` in the logarithm.
fn within_widened(model: f64, est: f64, lo: f64, hi: f64, factor: f64) -> bool {
    let r = (model / est).ln();
    if r >= 0.0 {
        r <= factor * (hi / est).ln()
    } else {
        -r <= factor * (est / lo).ln()
    }
}

#[test]
fn val_estimator_on_white_noise() {
    // White samples of sigma s: ADEV(m·dt) = s/√m. Each point must lie inside
    // its 95 % interval widened 4× in the logarithm: with ν ≥ 250 degrees of
    // freedom, σ̂² = σ²χ²_ν/ν leaves it with probability below 2e-13 (the
    // χ² lower tail at ν(χ²_{0.025}/ν)⁴; the upper is smaller), below 1e-11
    // over the points by the union bound.
    let (s, dt, n) = (2.0e-5, 0.1, 200_000usize);
    let mut rng = adkit::montecarlo::rng::run_rng(11, 0);
    let y: Vec<f64> = (0..n)
        .map(|_| s * rng.sample::<f64, _>(StandardNormal))
        .collect();
    let sizes = log_cluster_sizes(n / 500, 10);
    let mut inside = 0;
    for e in overlapping_adev(&y, dt, &sizes) {
        let model = s / (e.cluster_size as f64).sqrt();
        let edf = edf_overlapping(PowerLaw::White, n, e.cluster_size);
        let (lo, hi) = adev_interval(e.adev, edf, Z_95);
        assert!(edf > 250.0);
        assert!(
            within_widened(model, e.adev, lo, hi, 4.0),
            "m={}",
            e.cluster_size
        );
        inside += usize::from(lo <= model && model <= hi);
    }
    assert!(inside >= sizes.len() / 2, "{inside} of {}", sizes.len());
}

#[test]
fn val_estimator_on_a_random_walk() {
    // y_k = y_{k−1} + w_k, var(w) = q: the weights of the w_j in the
    // difference of adjacent cluster means are min(j, 2m − j)/m, so
    // AVAR(m) = q(2m² + 1)/(6m) exactly (→ K²T/3 with K² = q/dt).
    let (q, dt, n): (f64, f64, usize) = (1.0e-12, 1.0, 400_000);
    let mut rng = adkit::montecarlo::rng::run_rng(13, 0);
    let mut y = Vec::with_capacity(n);
    let mut acc = 0.0;
    for _ in 0..n {
        acc += q.sqrt() * rng.sample::<f64, _>(StandardNormal);
        y.push(acc);
    }
    let sizes = log_cluster_sizes(n / 20, 10);
    for e in overlapping_adev(&y, dt, &sizes) {
        let m = e.cluster_size as f64;
        let model = (q * (2.0 * m * m + 1.0) / (6.0 * m)).sqrt();
        let edf = edf_overlapping(PowerLaw::RandomWalk, n, e.cluster_size);
        let (lo, hi) = adev_interval(e.adev, edf, Z_95);
        assert!(edf > 15.0, "{edf}");
        assert!(within_widened(model, e.adev, lo, hi, 4.0), "m={m}");
    }
}

#[test]
fn val_edf_formulas_by_monte_carlo() {
    // ν = 2 E[σ̂²]² / Var[σ̂²] over 2000 independent records of 400 samples.
    // With ν ≥ 10 the sample variance of σ̂² has a relative standard
    // deviation of about √((2 + 12/ν)/2000) ≈ 4 %, so 20 % is 5 of them.
    let (n, reps) = (400usize, 2000usize);
    let mut rng = adkit::montecarlo::rng::run_rng(17, 0);
    for (law, m) in [
        (PowerLaw::White, 1usize),
        (PowerLaw::White, 8),
        (PowerLaw::White, 25),
        (PowerLaw::RandomWalk, 4),
        (PowerLaw::RandomWalk, 20),
    ] {
        let mut vals = Vec::with_capacity(reps);
        let mut y = vec![0.0; n];
        for _ in 0..reps {
            let mut acc = 0.0;
            for v in y.iter_mut() {
                let w: f64 = rng.sample(StandardNormal);
                *v = match law {
                    PowerLaw::RandomWalk => {
                        acc += w;
                        acc
                    }
                    _ => w,
                };
            }
            vals.push(overlapping_adev(&y, 1.0, &[m])[0].avar);
        }
        let mean = vals.iter().sum::<f64>() / reps as f64;
        let var = vals.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (reps - 1) as f64;
        let edf_mc = 2.0 * mean * mean / var;
        let edf = edf_overlapping(law, n, m);
        assert!(edf >= 10.0);
        assert!(
            (edf_mc / edf - 1.0).abs() < 0.2,
            "{law:?} m={m}: {edf_mc} vs {edf}"
        );
    }
}

#[test]
fn val_chi_square_quantiles_against_tables() {
    // Published χ² table values (e.g. Abramowitz & Stegun table 26.8).
    for (nu, z, table) in [
        (10.0, Z_95, 20.483),
        (10.0, -Z_95, 3.247),
        (30.0, Z_95, 46.979),
        (30.0, -Z_95, 16.791),
        (100.0, Z_95, 129.561),
        (100.0, -Z_95, 74.222),
    ] {
        let q = chi_square_quantile(nu, z);
        assert!((q / table - 1.0).abs() < 0.01, "{nu} {z}: {q} vs {table}");
    }
    let (lo, hi) = adev_interval(1.0, 100.0, Z_95);
    assert!(lo < 1.0 && 1.0 < hi);
}

#[test]
fn val_truth_gyro_allan_deviation_within_its_intervals() {
    // The default gyro simulated for 2 h (28 800 samples per axis): the
    // model must lie inside every point's 95 % interval widened 4× in the
    // logarithm. σ̂² = σ²χ²_ν/ν leaves it when χ²_ν < ν(χ²_{0.025}/ν)⁴ or
    // χ²_ν > ν(χ²_{0.975}/ν)⁴: probability 5.3e-9 (and 6e-34) at the
    // smallest pooled ν here, 9, less at larger ν, so below 1e-6 over the
    // points by the union bound. The period-averaged samples make the model
    // exact from T = dt.
    let sc = load_scenario(EMBEDDED_ORIGIN, DEFAULT_SCENARIO_TOML, &[])
        .unwrap()
        .scenario;
    let st = allan(
        &sc,
        &AllanOptions {
            sim_duration_s: 2.0 * S_PER_HOUR,
        },
    )
    .unwrap();
    let sim = &st.sim;
    assert_eq!((sim.block, sim.gyro_samples), (1, 28_800));
    assert_eq!(sim.seed, sc.montecarlo.seed);
    assert!(!sim.points.is_empty());
    for p in &sim.points {
        assert!(p.edf > 8.0, "{}", p.edf);
        assert!(
            within_widened(
                p.model_adev_rad_per_s,
                p.adev_rad_per_s,
                p.lower_rad_per_s,
                p.upper_rad_per_s,
                4.0
            ),
            "T={}",
            p.cluster_time_s
        );
    }
    // At T = dt the ARW dominates and the estimate is tight.
    let p0 = sim.points[0];
    assert_eq!(p0.cluster_time_s, sc.covariance.gyro.sample_period_s);
    assert!((p0.adev_rad_per_s / p0.model_adev_rad_per_s - 1.0).abs() < 0.02);
    // The same seed gives the same record.
    let again = allan(
        &sc,
        &AllanOptions {
            sim_duration_s: 2.0 * S_PER_HOUR,
        },
    )
    .unwrap();
    assert_eq!(again.sim, st.sim);
}

#[test]
fn val_datasheet_points_in_datasheet_units() {
    // The ARW line at 1 h in deg/h is N in deg/√h, and the RRW line at 3 h
    // in deg/h is K in deg/h/√h (the units module's forward conversions).
    let sc = load_scenario(
        EMBEDDED_ORIGIN,
        DEFAULT_SCENARIO_TOML,
        &["montecarlo.seed=5".to_string()],
    )
    .unwrap()
    .scenario;
    let st = allan(
        &sc,
        &AllanOptions {
            sim_duration_s: 600.0,
        },
    )
    .unwrap();
    let arw = st.datasheet.arw.unwrap();
    let n_deg_per_sqrt_hr = st.model.arw_rad_per_sqrt_s / deg_per_sqrt_hr_to_rad_per_sqrt_s(1.0);
    assert_eq!(arw.cluster_time_s, S_PER_HOUR);
    assert!((rad_per_s_to_deg_per_hr(arw.adev_rad_per_s) / n_deg_per_sqrt_hr - 1.0).abs() < 1e-12);
    let rrw = st.datasheet.rrw.unwrap();
    let k = st.model.rrw_rad_per_sqrt_s3 / deg_per_hr_per_sqrt_hr_to_rad_per_sqrt_s3(1.0);
    assert!((rad_per_s_to_deg_per_hr(rrw.adev_rad_per_s) / k - 1.0).abs() < 1e-12);
    // The default is the paper's 5.8903e-6 deg/√s (3σ): 1.1781e-4 deg/√h 1σ.
    assert!((n_deg_per_sqrt_hr - 5.8903e-6 * S_PER_HOUR.sqrt() / 3.0).abs() < 1e-12);
    // Curve: multiples of dt, shares summing to one, no GM in the default.
    let dt = st.sample_period_s;
    for p in &st.curve {
        let m = p.cluster_time_s / dt;
        assert!((m - m.round()).abs() < 1e-9);
        assert!((p.shares().iter().sum::<f64>() - 1.0).abs() < 1e-12);
        assert_eq!(p.terms.gauss_markov, 0.0);
    }
    assert!(st.datasheet.gauss_markov_peak.is_none());
    assert!(st.curve.last().unwrap().cluster_time_s >= 30.0 * S_PER_HOUR);
}

#[test]
fn bad_sim_duration_is_refused() {
    let sc = load_scenario(EMBEDDED_ORIGIN, DEFAULT_SCENARIO_TOML, &[])
        .unwrap()
        .scenario;
    for d in [0.0, -1.0, f64::NAN, 1e12] {
        let e = allan(&sc, &AllanOptions { sim_duration_s: d }).unwrap_err();
        assert!(e.to_string().contains("simulated duration"), "{e}");
    }
}

#[test]
fn val_truth_gyro_with_a_bias_instability_follows_the_gauss_markov_curve() {
    // The truth gyro with a Gauss-Markov bias instability (Allan floor
    // 0.01 deg/h, τ = 60 s: it dominates the default gyro's curve from
    // tens of seconds to an hour) simulated for 2 h: the model with the
    // Gauss-Markov term lies inside every widened interval (the bound of
    // the test above), and the model without it lies outside at some
    // cluster times (the simulation carries the term).
    let sets = [
        "gyro.bias_instability_deg_per_hr_1sigma=0.01".to_string(),
        "gyro.bias_instability_correlation_time_s=60".to_string(),
    ];
    let sc = load_scenario(EMBEDDED_ORIGIN, DEFAULT_SCENARIO_TOML, &sets)
        .unwrap()
        .scenario;
    let g = &sc.covariance.gyro;
    assert!(g.bias_gm_sigma_rad_per_s > 0.0);
    let st = allan(
        &sc,
        &AllanOptions {
            sim_duration_s: 2.0 * S_PER_HOUR,
        },
    )
    .unwrap();
    let without = AllanModel {
        gm_sigma_rad_per_s: 0.0,
        gm_correlation_time_s: 0.0,
        ..AllanModel::from_gyro(g)
    };
    let mut outside_without = 0;
    for p in &st.sim.points {
        let model = AllanModel::from_gyro(g).avar(p.cluster_time_s).sqrt();
        assert!((model - p.model_adev_rad_per_s).abs() <= 1e-12 * model);
        assert!(
            within_widened(
                model,
                p.adev_rad_per_s,
                p.lower_rad_per_s,
                p.upper_rad_per_s,
                4.0
            ),
            "T={}",
            p.cluster_time_s
        );
        let w = without.avar(p.cluster_time_s).sqrt();
        if !within_widened(
            w,
            p.adev_rad_per_s,
            p.lower_rad_per_s,
            p.upper_rad_per_s,
            1.0,
        ) {
            outside_without += 1;
        }
    }
    assert!(
        outside_without >= 3,
        "only {outside_without} points reject the model without the Gauss-Markov term"
    );
}
