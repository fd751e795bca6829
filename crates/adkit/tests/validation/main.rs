//! Validation tests against independent results. Modules mirror `src/`.
mod keepout;
mod scenario;
