//! Atomic file writes, for every file the project writes: the contents go to a temporary file in the
//! target's folder, are flushed and synced, and only then renamed over the target. A write that fails
//! (a full disk, a vanished folder, an encoder error before the first byte) leaves the target as it
//! was — no empty or truncated file — and is reported as an error; nothing can claim to have written
//! a file that is not complete on disk.
//!
//! Several files written together go through a [`Batch`]: each is staged as a complete temporary
//! file beside its target first, and only when every one is staged are they renamed over their
//! targets, so that a command whose outputs cannot all be written changes none of them.
//!
//! The target may be a symbolic link to a regular file (the link is kept and its target replaced);
//! a target that exists but is not a regular file (a folder, a device such as `/dev/full`, a FIFO)
//! is refused rather than replaced.

use std::io::Write;
use std::path::{Path, PathBuf};

/// A file that could not be written; the target is unchanged.
#[derive(Debug, thiserror::Error)]
#[error("writing {}: {source}", path.display())]
pub struct WriteError {
    /// The file that was to be written.
    pub path: PathBuf,
    /// Why it was not.
    pub source: std::io::Error,
}

/// Writes `contents` to `path` atomically, creating its folder.
pub fn write(path: &Path, contents: &[u8]) -> Result<(), WriteError> {
    write_with(path, |w| w.write_all(contents))
}

/// [`write`] for files the program owns (cache entries): a symbolic link at `path` is replaced by
/// the file, never followed — a link planted in the cache cannot make a write land outside it.
pub fn replace(path: &Path, contents: &[u8]) -> Result<(), WriteError> {
    let err = |source| WriteError { path: path.to_owned(), source };
    let is_link = std::fs::symlink_metadata(path).is_ok_and(|m| m.file_type().is_symlink());
    if is_link {
        // Staged beside the link, then renamed over it: rename(2) replaces the link itself.
        let dir = path.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
        let mut tmp = tempfile::Builder::new().prefix(".ambient-").suffix(".tmp").tempfile_in(dir).map_err(err)?;
        tmp.as_file_mut().write_all(contents).map_err(err)?;
        tmp.as_file().sync_all().map_err(err)?;
        tmp.persist(path).map_err(|e| err(e.error))?;
        return Ok(());
    }
    write(path, contents)
}

/// Checks, before any work, that [`write`] can write `path`: an existing folder, device or FIFO
/// (or a link to one) is refused, as is a path whose folder cannot be made because a file stands
/// where one of its folders would be. (Writing can still fail later, for want of space or rights.)
pub fn check_destination(path: &Path) -> Result<(), WriteError> {
    let err = |source| WriteError { path: path.to_owned(), source };
    let target = resolve_target(path).map_err(err)?;
    match target.parent() {
        Some(d) if !d.as_os_str().is_empty() => check_folder(d).map_err(err),
        _ => Ok(()),
    }
}

/// [`check_destination`] for an output folder: it is a folder, or can be made.
pub fn check_folder_destination(dir: &Path) -> Result<(), WriteError> {
    check_folder(dir).map_err(|source| WriteError { path: dir.to_owned(), source })
}

/// The nearest part of `dir` that exists must be a folder.
fn check_folder(dir: &Path) -> std::io::Result<()> {
    for d in dir.ancestors().filter(|d| !d.as_os_str().is_empty()) {
        match std::fs::metadata(d) {
            Ok(m) if m.is_dir() => return Ok(()),
            Ok(_) => {
                return Err(std::io::Error::new(
                    std::io::ErrorKind::NotADirectory,
                    format!("{} is not a folder", d.display()),
                ));
            }
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(e) => return Err(e),
        }
    }
    Ok(())
}

/// Writes what `fill` writes to `path` atomically, creating its folder.
pub fn write_with(path: &Path, fill: impl FnOnce(&mut dyn Write) -> std::io::Result<()>) -> Result<(), WriteError> {
    let (tmp, target) = stage(path, fill)?;
    tmp.persist(&target).map_err(|e| WriteError { path: path.to_owned(), source: e.error })?;
    Ok(())
}

/// Files written together or not at all: [`Batch::add`] stages each as a complete temporary file
/// beside its target (nothing is replaced yet), [`Batch::commit`] renames them all over their
/// targets. Dropped without a commit, or after a failed stage, it leaves every target as it was.
#[derive(Default)]
pub struct Batch {
    staged: Vec<(tempfile::NamedTempFile, PathBuf, PathBuf)>,
}

impl Batch {
    /// Stages `contents` for `path`.
    pub fn add(&mut self, path: &Path, contents: &[u8]) -> Result<(), WriteError> {
        self.add_with(path, |w| w.write_all(contents))
    }

    /// Stages what `fill` writes for `path`.
    pub fn add_with(
        &mut self,
        path: &Path,
        fill: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
    ) -> Result<(), WriteError> {
        let (tmp, target) = stage(path, fill)?;
        self.staged.push((tmp, target, path.to_owned()));
        Ok(())
    }

    /// Renames every staged file over its target, in the order they were added; returns the paths
    /// as given. (Only a rename can fail here — after every file was complete on disk.)
    pub fn commit(self) -> Result<Vec<PathBuf>, WriteError> {
        let mut written = Vec::with_capacity(self.staged.len());
        for (tmp, target, path) in self.staged {
            tmp.persist(&target).map_err(|e| WriteError { path: path.clone(), source: e.error })?;
            written.push(path);
        }
        Ok(written)
    }
}

/// The complete, synced temporary file for `path` and the target it will replace.
fn stage(
    path: &Path,
    fill: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> Result<(tempfile::NamedTempFile, PathBuf), WriteError> {
    let err = |source| WriteError { path: path.to_owned(), source };
    let target = resolve_target(path).map_err(err)?;
    let dir = match target.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_owned(),
        _ => PathBuf::from("."),
    };
    std::fs::create_dir_all(&dir).map_err(err)?;
    let mut builder = tempfile::Builder::new();
    builder.prefix(".ambient-").suffix(".tmp");
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt as _;
        // Replaced files keep their permissions; new ones get the usual 0644 (a temporary file
        // would otherwise leave them private to the user).
        let mode = std::fs::metadata(&target).map_or(0o644, |m| m.permissions().mode() & 0o7777);
        builder.permissions(std::fs::Permissions::from_mode(mode));
    }
    let mut tmp = builder.tempfile_in(&dir).map_err(err)?;
    {
        let mut w = std::io::BufWriter::new(tmp.as_file_mut());
        fill(&mut w).map_err(err)?;
        w.flush().map_err(err)?;
    }
    tmp.as_file().sync_all().map_err(err)?;
    Ok((tmp, target))
}

/// Where the bytes go: `path` itself, or the regular file a symbolic link at `path` points to. An
/// existing non-regular file is refused.
fn resolve_target(path: &Path) -> std::io::Result<PathBuf> {
    let not_regular = || {
        std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            "it exists and is not a regular file (a folder, device or FIFO is not replaced)",
        )
    };
    match std::fs::symlink_metadata(path) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(path.to_owned()),
        Err(e) => Err(e),
        Ok(m) if m.file_type().is_symlink() => match std::fs::metadata(path) {
            Ok(t) if t.is_file() => path.canonicalize(),
            Ok(_) => Err(not_regular()),
            // A dangling link: write the file where it points.
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                let dest = std::fs::read_link(path)?;
                Ok(path.parent().map_or(dest.clone(), |d| d.join(&dest)))
            }
            Err(e) => Err(e),
        },
        Ok(m) if m.is_file() => Ok(path.to_owned()),
        Ok(_) => Err(not_regular()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writes_creates_folders_and_replaces() {
        let dir = tempfile::tempdir().expect("tempdir");
        let p = dir.path().join("a/b/c.txt");
        write(&p, b"one").expect("write");
        write(&p, b"two").expect("rewrite");
        assert_eq!(std::fs::read(&p).expect("read"), b"two");
        let leftovers: Vec<_> = std::fs::read_dir(p.parent().expect("dir")).expect("ls").collect();
        assert_eq!(leftovers.len(), 1, "temporary files left behind");
    }

    /// A failing writer leaves the old contents (or no file) and no temporary file.
    /// A batch whose second file cannot be staged (its target is a folder) changes neither file;
    /// committed, it writes both.
    #[test]
    fn a_batch_is_written_whole_or_not_at_all() {
        let dir = tempfile::tempdir().expect("dir");
        let (a, folder) = (dir.path().join("a.txt"), dir.path().join("b.txt"));
        std::fs::write(&a, b"old").expect("a");
        std::fs::create_dir(&folder).expect("folder");
        let mut batch = Batch::default();
        batch.add(&a, b"new").expect("a stages");
        assert!(batch.add(&folder, b"new").is_err(), "a folder is not replaced");
        drop(batch);
        assert_eq!(std::fs::read(&a).expect("a"), b"old");
        let names = || std::fs::read_dir(dir.path()).expect("list").count();
        assert_eq!(names(), 2, "a temporary file was left behind");
        let b = dir.path().join("c.txt");
        let mut batch = Batch::default();
        batch.add(&a, b"new").expect("a");
        batch.add(&b, b"also").expect("c");
        assert_eq!(batch.commit().expect("commit"), vec![a.clone(), b.clone()]);
        assert_eq!((std::fs::read(&a).expect("a"), std::fs::read(&b).expect("c")), (b"new".to_vec(), b"also".to_vec()));
    }

    /// A cache entry that is a link is replaced by the file; the link's target is untouched.
    #[cfg(unix)]
    #[test]
    fn replace_replaces_a_link_instead_of_following_it() {
        let dir = tempfile::tempdir().expect("dir");
        let (outside, entry) = (dir.path().join("outside.txt"), dir.path().join("entry"));
        std::fs::write(&outside, b"outside").expect("outside");
        std::os::unix::fs::symlink(&outside, &entry).expect("link");
        replace(&entry, b"entry").expect("replace");
        assert_eq!(std::fs::read(&outside).expect("outside"), b"outside");
        assert!(std::fs::symlink_metadata(&entry).expect("entry").is_file());
        assert_eq!(std::fs::read(&entry).expect("entry"), b"entry");
    }

    #[test]
    fn a_failed_write_changes_nothing() {
        let dir = tempfile::tempdir().expect("tempdir");
        let p = dir.path().join("x.bin");
        let fail = |w: &mut dyn Write| {
            w.write_all(b"partial")?;
            Err(std::io::Error::other("encoder failed"))
        };
        assert!(write_with(&p, fail).is_err());
        assert!(!p.exists(), "a failed first write left a file");
        write(&p, b"old").expect("write");
        assert!(write_with(&p, fail).is_err());
        assert_eq!(std::fs::read(&p).expect("read"), b"old");
        assert_eq!(std::fs::read_dir(dir.path()).expect("ls").count(), 1);
    }

    #[cfg(unix)]
    #[test]
    fn devices_and_folders_are_refused_links_are_followed() {
        let dir = tempfile::tempdir().expect("tempdir");
        let full = dir.path().join("full.png");
        std::os::unix::fs::symlink("/dev/full", &full).expect("symlink");
        let e = write(&full, b"x").expect_err("a link to /dev/full");
        assert!(e.to_string().contains("not a regular file"), "{e}");
        assert!(write(dir.path(), b"x").is_err(), "a folder as the target");
        let real = dir.path().join("real.txt");
        std::fs::write(&real, b"old").expect("write");
        let link = dir.path().join("link.txt");
        std::os::unix::fs::symlink(&real, &link).expect("symlink");
        write(&link, b"new").expect("through the link");
        assert_eq!(std::fs::read(&real).expect("read"), b"new");
        assert!(std::fs::symlink_metadata(&link).expect("link").file_type().is_symlink(), "the link was replaced");
    }
}
