//! Validation tests against independent results. Modules mirror `src/`.
mod allan;
mod along;
mod attitude_schedule;
mod covariance;
mod covariance_fast;
mod ephem;
mod filter;
mod keepout;
mod mission;
mod mission_along;
mod montecarlo;
mod orbit;
mod placement;
mod resources;
mod scenario;
mod sweep;
mod units;
