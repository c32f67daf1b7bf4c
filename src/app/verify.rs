//! `adcs-mc verify DIR`: the check of a finished campaign folder is the library's
//! ([`crate::campaign::runner::verify`]); this is what the command prints when it holds.

use crate::campaign::runner::Verified;
use std::path::Path;

/// The one line `verify` prints for a sound directory.
pub fn summary(dir: &Path, v: &Verified) -> String {
    format!(
        "{}: verified: {} chunks and {} final files match their SHA-256 and carry the campaign identity {}; runs.parquet holds {} runs ({} passed), the same rows as the chunks and the counts of summary.parquet and manifest.json",
        dir.display(),
        v.chunks,
        v.files,
        &v.identity[..16.min(v.identity.len())],
        v.runs,
        v.passes
    )
}
