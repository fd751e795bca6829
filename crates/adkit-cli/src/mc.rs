//! Monte Carlo glue for the CLI (filled in when the Monte Carlo engine lands).

use anyhow::Result;

/// The report's Monte Carlo section and an optional warning.
pub fn report_section(
    _sc: &adkit::scenario::Scenario,
    _runs: Option<u32>,
    _quiet: bool,
) -> Result<Option<(adkit_report::report::McSection, Option<String>)>> {
    Ok(None)
}
