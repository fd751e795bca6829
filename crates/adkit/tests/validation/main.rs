//! Validation tests against independent results. Modules mirror `src/`.
mod covariance;
mod ephem;
mod keepout;
mod mission;
mod orbit;
mod scenario;
