//! Writing result files atomically: a temporary name in the same folder, then a rename, so an
//! interrupted run never leaves a half-written file under the final name.

use anyhow::{Context, Result};
use std::io::Write;
use std::path::Path;

/// Write `text` to `path` through `path.tmp` and a rename.
pub fn write_atomically(path: &Path, text: &str) -> Result<()> {
    let tmp = path.with_extension(format!(
        "{}.tmp",
        path.extension().and_then(|e| e.to_str()).unwrap_or("")
    ));
    let mut f =
        std::fs::File::create(&tmp).with_context(|| format!("creating {}", tmp.display()))?;
    f.write_all(text.as_bytes())?;
    f.sync_all()?;
    drop(f);
    std::fs::rename(&tmp, path)
        .with_context(|| format!("renaming {} to {}", tmp.display(), path.display()))?;
    Ok(())
}
