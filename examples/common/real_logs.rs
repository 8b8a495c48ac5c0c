//! The sixteen real flights of the shared data, for the examples that
//! read them all by default.

use std::path::PathBuf;

/// Every log of `../shared/data/real-flight-logs/` beside the checkout,
/// sorted (its README left out).
pub fn real_logs() -> anyhow::Result<Vec<PathBuf>> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/data/real-flight-logs");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .map_err(|e| anyhow::anyhow!("{}: {e}", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x != "md"))
        .collect();
    files.sort();
    Ok(files)
}
