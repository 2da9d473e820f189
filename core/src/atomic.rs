//! The one way files are replaced: [`write_atomic`].
//!
//! The only I/O in this crate, and here because every crate that writes a file depends on
//! `dynamac-core` (the trainer's model, the workflows' report, the annotator's
//! `annotations.toml`, the recorder's `dataset.toml` and resample cache, the studio's recent
//! list); `recorder` and `trainer` may not depend on each other, so no crate below this one
//! reaches them all.
//!
//! Why each step: a rename alone is atomic to readers but not durable: after a power cut the
//! file system may hold the new name with no data (the data never left the page cache), or
//! the old name, since the rename itself sat in the folder's unsynced metadata. So the
//! temporary file (in the same folder: a rename across file systems is a copy) is synced
//! before the rename, and the folder after it.

use std::io::Write as _;
use std::path::{Path, PathBuf};

use thiserror::Error;

/// Which step of [`write_atomic`] failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WriteStep {
    /// Creating the temporary file beside the target.
    CreateTemp,
    /// Writing the bytes.
    Write,
    /// Syncing the temporary file.
    SyncFile,
    /// Renaming it over the target.
    Rename,
    /// Syncing the folder, so the rename survives.
    SyncFolder,
}

impl WriteStep {
    /// The step, for messages.
    pub fn what(&self) -> &'static str {
        match self {
            WriteStep::CreateTemp => "creating a temporary file beside it",
            WriteStep::Write => "writing",
            WriteStep::SyncFile => "syncing the new contents",
            WriteStep::Rename => "renaming the new file over it",
            WriteStep::SyncFolder => "syncing its folder",
        }
    }
}

/// A failed replace-write: the target is untouched unless `step` is [`WriteStep::SyncFolder`]
/// (then it holds the new contents, which may not survive a power cut).
#[derive(Debug, Error)]
#[error("{}: {}: {source}", .path.display(), .step.what())]
pub struct WriteError {
    /// The file being written.
    pub path: PathBuf,
    /// The step that failed.
    pub step: WriteStep,
    /// What the operating system said.
    #[source]
    pub source: std::io::Error,
}

impl From<WriteError> for std::io::Error {
    fn from(e: WriteError) -> Self {
        std::io::Error::new(e.source.kind(), e.to_string())
    }
}

/// Replaces `path` with `bytes` so that a reader sees the old file or the new one, never a
/// part, and the new one survives a power cut once this returns: a temporary file in the same
/// folder, `sync_all` on it, a rename over `path`, then a sync of the folder.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), WriteError> {
    let fail = |step| {
        move |source| WriteError {
            path: path.to_path_buf(),
            step,
            source,
        }
    };
    let folder = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    let name = path
        .file_name()
        .map_or_else(|| "file".into(), |n| n.to_string_lossy());
    let prefix = format!(".{name}.");
    let mut builder = tempfile::Builder::new();
    builder.prefix(&prefix).suffix(".tmp");
    // A temporary file is private (0600); the file it becomes is read by others (a robot's
    // service user loads the model a person trained), so it gets the mode of the file it
    // replaces, or a new file's usual 0666 less the umask.
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        let mode = std::fs::metadata(path).map_or(0o666, |m| m.permissions().mode() & 0o7777);
        builder.permissions(std::fs::Permissions::from_mode(mode));
    }
    let mut tmp = builder
        .tempfile_in(folder)
        .map_err(fail(WriteStep::CreateTemp))?;
    tmp.write_all(bytes).map_err(fail(WriteStep::Write))?;
    tmp.as_file()
        .sync_all()
        .map_err(fail(WriteStep::SyncFile))?;
    tmp.persist(path)
        .map_err(|e| fail(WriteStep::Rename)(e.error))?;
    sync_folder(folder).map_err(fail(WriteStep::SyncFolder))
}

/// Renames `from`, a file its writer has written and synced (`sync_all`) itself, to `to`,
/// then syncs the folder of `to` (and of `from`, if another), so the rename survives a power
/// cut. For files written as a stream (an episode's MCAP as it records, a recovered
/// episode), which [`write_atomic`] cannot hold in memory; a failed folder sync is
/// [`WriteStep::SyncFolder`], after which `to` exists but may not survive a power cut.
pub fn rename_durable(from: &Path, to: &Path) -> Result<(), WriteError> {
    let fail = |step| {
        move |source| WriteError {
            path: to.to_path_buf(),
            step,
            source,
        }
    };
    let folder_of = |p: &'_ Path| -> std::path::PathBuf {
        match p.parent() {
            Some(f) if !f.as_os_str().is_empty() => f.to_path_buf(),
            _ => Path::new(".").to_path_buf(),
        }
    };
    std::fs::rename(from, to).map_err(fail(WriteStep::Rename))?;
    let (dst, src) = (folder_of(to), folder_of(from));
    sync_folder(&dst).map_err(fail(WriteStep::SyncFolder))?;
    if src != dst {
        sync_folder(&src).map_err(fail(WriteStep::SyncFolder))?;
    }
    Ok(())
}

/// Makes a rename in `folder` durable (a no-op where folders cannot be opened as files).
fn sync_folder(folder: &Path) -> std::io::Result<()> {
    #[cfg(unix)]
    {
        std::fs::File::open(folder)?.sync_all()
    }
    #[cfg(not(unix))]
    {
        let _ = folder;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[cfg(unix)]
    #[test]
    fn a_new_file_gets_a_new_files_usual_mode_and_a_replaced_one_keeps_its_own() {
        use std::os::unix::fs::PermissionsExt;
        let dir = tempfile::tempdir().expect("tmp");
        let mode_of =
            |p: &std::path::Path| std::fs::metadata(p).expect("meta").permissions().mode() & 0o777;
        // What any program's new file gets here (0666 less this process's umask).
        let plain = dir.path().join("plain");
        std::fs::write(&plain, b"x").expect("plain write");
        let p = dir.path().join("model.json");
        super::write_atomic(&p, b"one").expect("write");
        assert_eq!(mode_of(&p), mode_of(&plain), "not a new file's usual mode");
        std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o640)).expect("chmod");
        super::write_atomic(&p, b"two").expect("replace");
        assert_eq!(mode_of(&p), 0o640);
        assert_eq!(std::fs::read(&p).expect("read"), b"two");
    }

    #[test]
    fn replaces_the_file_and_leaves_no_temporary_behind() {
        let dir = tempfile::tempdir().expect("tmp");
        let path = dir.path().join("a.json");
        write_atomic(&path, b"old").expect("first write");
        write_atomic(&path, b"new").expect("second write");
        assert_eq!(std::fs::read(&path).expect("read"), b"new");
        let names: Vec<_> = std::fs::read_dir(dir.path())
            .expect("list")
            .map(|e| e.expect("entry").file_name())
            .collect();
        assert_eq!(names, vec![std::ffi::OsString::from("a.json")]);
    }

    #[test]
    fn rename_durable_moves_the_file_and_names_the_target_when_it_fails() {
        let dir = tempfile::tempdir().expect("tmp");
        let from = dir.path().join("0000.mcap.partial");
        let to = dir.path().join("0000.mcap");
        std::fs::write(&from, b"episode").expect("write");
        rename_durable(&from, &to).expect("rename");
        assert_eq!(std::fs::read(&to).expect("read"), b"episode");
        assert!(!from.exists());
        let e = rename_durable(&from, &to).expect_err("nothing to rename");
        assert_eq!((e.step, e.path), (WriteStep::Rename, to));
    }

    #[test]
    fn a_missing_folder_fails_at_the_temporary_file_and_names_the_target() {
        let dir = tempfile::tempdir().expect("tmp");
        let path = dir.path().join("missing").join("a.json");
        let e = write_atomic(&path, b"x").expect_err("no folder");
        assert_eq!(e.step, WriteStep::CreateTemp);
        assert_eq!(e.path, path);
    }
}
