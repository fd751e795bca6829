//! Validation tests against independent results. Modules mirror `src/`.
mod covariance;
mod ephem;
mod filter;
mod keepout;
mod mission;
mod montecarlo;
mod orbit;
mod placement;
mod resources;
mod scenario;
mod units;
