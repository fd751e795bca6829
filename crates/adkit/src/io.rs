//! Reading recorded data: measurement CSV files ([`measurements`]) as
//! streams of typed rows, with errors that name the file and line, and
//! CCSDS attitude ephemeris messages ([`aem`]), read and written.
//!
//! The library never prints; a reader's error is a value
//! ([`measurements::MeasurementError`]) that a front end reports.

pub mod aem;
pub mod input;
pub mod measurements;
