//! Keplerian elements (placeholder; being written).
