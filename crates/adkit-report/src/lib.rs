//! Tables, files, plots and the HTML report for adkit results.
//!
//! Everything here turns the `adkit` library's plain result records into
//! text, JSON values, CSV and figures, in memory: nothing is printed or
//! written here (the CLI does that).
#![warn(missing_docs)]

pub mod covariance;
pub mod ephem;
pub mod escape;
pub mod filter;
pub mod keepout;
pub mod mission;
pub mod montecarlo;
pub mod output;
pub mod plot;
pub mod report;
pub mod table;

pub use output::OutputFile;
