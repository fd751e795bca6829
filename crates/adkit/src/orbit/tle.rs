//! TLE/SGP4 (placeholder; being written).
