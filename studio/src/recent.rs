//! The list of recently opened datasets, one path per line in a plain file.

use std::path::{Path, PathBuf};

/// The paths in `file`, newest first; an absent or unreadable file is an empty list.
pub fn load(file: &Path) -> Vec<PathBuf> {
    std::fs::read_to_string(file)
        .map(|t| {
            t.lines()
                .filter(|l| !l.trim().is_empty())
                .map(PathBuf::from)
                .collect()
        })
        .unwrap_or_default()
}

/// Writes the list through [`dynamac_core::write_atomic`].
pub fn save(file: &Path, recent: &[PathBuf]) -> Result<(), String> {
    if let Some(dir) = file.parent() {
        std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    }
    let text: String = recent
        .iter()
        .map(|p| format!("{}\n", p.display()))
        .collect();
    dynamac_core::write_atomic(file, text.as_bytes()).map_err(|e| e.to_string())
}

/// The default place of the list: `$XDG_CONFIG_HOME/dynamac/recent` or
/// `~/.config/dynamac/recent`.
pub fn default_file() -> Option<PathBuf> {
    std::env::var_os("XDG_CONFIG_HOME")
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".config")))
        .map(|d| d.join("dynamac").join("recent"))
}
