//! Files written whole or not at all, the one way every writer in the workspace does it.

use std::path::{Path, PathBuf};

/// The hidden temporary name [`write_whole`] writes `path` under: in the same directory
/// (so that the rename stays on one file system), with `path`'s extension kept last, as
/// encoders that choose a format by extension need.
pub fn partial_path(path: &Path) -> PathBuf {
    let file = path.file_name().and_then(|f| f.to_str()).unwrap_or("out");
    let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("tmp");
    path.with_file_name(format!(".{file}.partial.{ext}"))
}

/// Calls `write` with [`partial_path`]`(path)`, flushes what it wrote to the disk, and
/// renames it to `path`; where `write`, the flush or the rename fails, the temporary
/// file is removed and `path` is as it was: a crash, a full disk or an error never
/// leaves a truncated file under the final name. `io_error` turns the flush's or the
/// rename's error into the caller's.
pub fn write_whole<E>(
    path: &Path,
    write: impl FnOnce(&Path) -> Result<(), E>,
    io_error: impl FnOnce(std::io::Error) -> E,
) -> Result<(), E> {
    let tmp = partial_path(path);
    let flushed = |()| {
        // Data first, then the name: after a crash the new name never holds less than
        // the whole file.
        std::fs::File::open(&tmp)
            .and_then(|f| f.sync_all())
            .and_then(|()| std::fs::rename(&tmp, path))
            .map_err(io_error)
    };
    let r = write(&tmp).and_then(flushed);
    if r.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    r
}
