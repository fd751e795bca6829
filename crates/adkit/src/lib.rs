//! adkit: precision attitude-determination design with gyros and star trackers.
//!
//! The modules follow the data flow: [`scenario`] → [`orbit`] and [`ephem`] →
//! [`attitude`] → [`keepout`] (sensor geometry). Conventions (frames,
//! quaternions, units, signs) are stated once in [`conventions`].
//!
//! The library computes and returns plain records; it never prints or
//! formats. The `adkit-report` crate turns records into tables, files and
//! plots, and `adkit-cli` is the command-line tool.
#![warn(missing_docs)]

pub mod attitude;
pub mod constants;
pub mod conventions;
pub mod covariance;
pub mod ephem;
pub mod filter;
pub mod io;
pub mod keepout;
pub mod mission;
pub mod montecarlo;
pub mod orbit;
pub mod requirements;
pub mod scenario;
pub mod sensors;
pub mod study;
pub mod time;
pub mod units;
