//! Durable writes of output files (campaign tables and chunks, time histories), and the
//! test-only hooks that let the interruption tests stop or fail the writer at a chosen moment.
//!
//! Every file of an output directory is written to a temporary name in the same
//! directory (`.NAME.tmp-PID`), synced to disk, renamed over the final name, and the
//! directory is synced so that the rename itself is durable. A reader therefore sees
//! either the previous complete file or the new complete file, never a part of one,
//! whatever moment the process is killed at; temporaries left by a killed writer are
//! removed by the next run ([`remove_stale_temporaries`]).
//!
//! Test hooks (environment variables, read once; compiled only with the cargo feature
//! `test-hooks`, which the tests enable and a release build leaves out):
//!
//! - `ADCS_MC_TEST_PAUSE_WRITE=NAME[#K]@MARKER`: the K-th write (default the first) of a
//!   file named NAME (or, for `PREFIX*`, of any file whose name starts with PREFIX) in
//!   this process stops half-way (half of its bytes in the synced
//!   temporary), creates the file MARKER, and sleeps (at most 120 s) so that a test can
//!   kill the process exactly while the file is being written.
//! - `ADCS_MC_TEST_FAIL_WRITE=NAME[#K]:ERRNO`: that write fails half-way with the given
//!   error (`ENOSPC`, `EROFS`, `EACCES` or `EIO`), as a full or failing disk would.
//! - `ADCS_MC_TEST_RUN_DELAY_MS=N` (read by the runner): each run sleeps N ms before it
//!   starts, so that a test can interrupt a campaign of short runs mid-way.

#[cfg(feature = "test-hooks")]
use std::collections::HashMap;
use std::io::Write;
use std::path::{Path, PathBuf};
#[cfg(feature = "test-hooks")]
use std::sync::{Mutex, OnceLock};

/// The temporary name used while `path` is written.
pub fn temp_path(path: &Path) -> PathBuf {
    let dir = path
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    dir.join(format!(".{name}.tmp-{}", std::process::id()))
}

/// Whether a file name is one of our temporaries.
pub fn is_temporary(name: &str) -> bool {
    name.starts_with('.') && name.contains(".tmp-")
}

/// Syncs a directory so that renames into it survive a crash (best effort: some file
/// systems do not support syncing a directory).
pub fn sync_dir(dir: &Path) {
    if let Ok(f) = std::fs::File::open(dir) {
        let _ = f.sync_all();
    }
}

/// Removes temporary files left in `dir` by an interrupted writer.
pub fn remove_stale_temporaries(dir: &Path) {
    if let Ok(rd) = std::fs::read_dir(dir) {
        for e in rd.flatten() {
            if is_temporary(&e.file_name().to_string_lossy()) {
                let _ = std::fs::remove_file(e.path());
            }
        }
    }
}

/// Renames the finished temporary over `path` and syncs the directory.
pub fn commit(tmp: &Path, path: &Path) -> std::io::Result<()> {
    std::fs::rename(tmp, path)?;
    sync_dir(
        path.parent()
            .filter(|d| !d.as_os_str().is_empty())
            .unwrap_or(Path::new(".")),
    );
    Ok(())
}

/// Writes `bytes` to `path` atomically and durably (see the module documentation). On
/// failure the temporary is removed and the previous file, if any, is left as it was.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let tmp = temp_path(path);
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        let half = bytes.len() / 2;
        f.write_all(&bytes[..half])?;
        mid_write(path, &f)?;
        f.write_all(&bytes[half..])?;
        f.sync_all()
    })();
    if let Err(e) = result {
        let _ = std::fs::remove_file(&tmp);
        return Err(e);
    }
    commit(&tmp, path)
}

#[cfg(feature = "test-hooks")]
struct Hook {
    name: String,
    occurrence: u32,
    action: Action,
}

#[cfg(feature = "test-hooks")]
enum Action {
    Pause(PathBuf),
    Fail(i32),
}

#[cfg(feature = "test-hooks")]
fn parse_target(s: &str) -> (String, u32) {
    match s.rsplit_once('#') {
        Some((n, k)) => (n.to_string(), k.parse().unwrap_or(1)),
        None => (s.to_string(), 1),
    }
}

#[cfg(feature = "test-hooks")]
fn hooks() -> &'static [Hook] {
    static HOOKS: OnceLock<Vec<Hook>> = OnceLock::new();
    HOOKS.get_or_init(|| {
        let mut v = Vec::new();
        if let Ok(s) = std::env::var("ADCS_MC_TEST_PAUSE_WRITE")
            && let Some((target, marker)) = s.split_once('@')
        {
            let (name, occurrence) = parse_target(target);
            v.push(Hook {
                name,
                occurrence,
                action: Action::Pause(PathBuf::from(marker)),
            });
        }
        if let Ok(s) = std::env::var("ADCS_MC_TEST_FAIL_WRITE")
            && let Some((target, errno)) = s.rsplit_once(':')
        {
            let (name, occurrence) = parse_target(target);
            let code = match errno {
                "ENOSPC" => 28,
                "EROFS" => 30,
                "EACCES" => 13,
                _ => 5,
            };
            v.push(Hook {
                name,
                occurrence,
                action: Action::Fail(code),
            });
        }
        v
    })
}

/// Called once per write of `path`, half-way through (the temporary `f` holds part of the
/// file). Without the `test-hooks` feature this does nothing.
#[cfg(not(feature = "test-hooks"))]
pub fn mid_write(_path: &Path, _f: &std::fs::File) -> std::io::Result<()> {
    Ok(())
}

/// Called once per write of `path`, half-way through (the temporary `f` holds part of the
/// file): pauses or fails the write as a hook asks.
#[cfg(feature = "test-hooks")]
pub fn mid_write(path: &Path, f: &std::fs::File) -> std::io::Result<()> {
    let hooks = hooks();
    if hooks.is_empty() {
        return Ok(());
    }
    static COUNTS: Mutex<Option<HashMap<usize, u32>>> = Mutex::new(None);
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    for (i, h) in hooks.iter().enumerate() {
        let matches = match h.name.strip_suffix('*') {
            Some(prefix) => name.starts_with(prefix),
            None => h.name == name,
        };
        if !matches {
            continue;
        }
        let n = {
            let mut g = COUNTS.lock().unwrap_or_else(|e| e.into_inner());
            let c = g.get_or_insert_with(HashMap::new).entry(i).or_insert(0);
            *c += 1;
            *c
        };
        if h.occurrence != n {
            continue;
        }
        match &h.action {
            Action::Pause(marker) => {
                f.sync_all()?;
                let _ = std::fs::write(marker, format!("{}", std::process::id()));
                for _ in 0..1200 {
                    std::thread::sleep(std::time::Duration::from_millis(100));
                }
            }
            Action::Fail(code) => return Err(std::io::Error::from_raw_os_error(*code)),
        }
    }
    Ok(())
}

/// The largest campaign or scenario file read (16 MiB): the shipped ones are a few kB,
/// and a bound checked before reading keeps a wrong path (a disk image, a log) from
/// being read into memory whole.
pub const MAX_INPUT_FILE_BYTES: u64 = 16 * 1024 * 1024;

/// Why an input file (a campaign or a scenario) is not read.
#[derive(Debug, thiserror::Error)]
pub enum InputFileError {
    /// Not a regular file: a FIFO would block the reader forever and a device such as
    /// /dev/zero never ends, so neither is opened.
    #[error(
        "not a regular file (it is {kind}); only regular files are read as campaigns and scenarios"
    )]
    NotRegular { kind: &'static str },
    #[error(
        "the file has {size} bytes, more than the {} MiB a campaign or scenario file may have; is this the right file?",
        MAX_INPUT_FILE_BYTES / (1024 * 1024)
    )]
    TooLarge { size: u64 },
    #[error("a symbolic link to {target}, which does not exist (a dangling link)")]
    DanglingLink { target: String },
    #[error("{0}")]
    Io(#[from] std::io::Error),
}

/// What kind of file `t` is, for [`InputFileError::NotRegular`].
fn file_kind(t: std::fs::FileType) -> &'static str {
    use std::os::unix::fs::FileTypeExt;
    if t.is_dir() {
        "a directory"
    } else if t.is_fifo() {
        "a FIFO"
    } else if t.is_char_device() {
        "a character device"
    } else if t.is_block_device() {
        "a block device"
    } else if t.is_socket() {
        "a socket"
    } else {
        "not a regular file"
    }
}

/// Reads a campaign or scenario file as text: only a regular file (after following
/// symbolic links) of at most [`MAX_INPUT_FILE_BYTES`], both checked on its metadata
/// before it is opened, and the read itself bounded in case the file grows meanwhile.
pub fn read_input_file(path: &Path) -> Result<String, InputFileError> {
    use std::io::Read;
    let meta = std::fs::metadata(path).map_err(|e| match std::fs::read_link(path) {
        Ok(target) if e.kind() == std::io::ErrorKind::NotFound => InputFileError::DanglingLink {
            target: target.display().to_string(),
        },
        _ => InputFileError::Io(e),
    })?;
    if !meta.is_file() {
        return Err(InputFileError::NotRegular {
            kind: file_kind(meta.file_type()),
        });
    }
    if meta.len() > MAX_INPUT_FILE_BYTES {
        return Err(InputFileError::TooLarge { size: meta.len() });
    }
    let f = std::fs::File::open(path)?;
    let mut text = String::new();
    f.take(MAX_INPUT_FILE_BYTES + 1).read_to_string(&mut text)?;
    if text.len() as u64 > MAX_INPUT_FILE_BYTES {
        return Err(InputFileError::TooLarge {
            size: text.len() as u64,
        });
    }
    Ok(text)
}

#[cfg(test)]
mod read_tests {
    use super::*;

    #[test]
    fn a_directory_and_a_device_are_refused_before_reading() {
        let e = read_input_file(Path::new("/")).unwrap_err();
        assert!(e.to_string().contains("a directory"), "{e}");
        let e = read_input_file(Path::new("/dev/zero")).unwrap_err();
        assert!(e.to_string().contains("a character device"), "{e}");
    }

    #[test]
    fn a_regular_file_is_read_whole() {
        let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("campaigns/ci_gate.json");
        assert_eq!(
            read_input_file(&p).unwrap(),
            std::fs::read_to_string(&p).unwrap()
        );
    }
}

/// Why a path given on the command line for an output cannot be written (exit code 2).
#[derive(Debug, thiserror::Error)]
pub enum OutPathError {
    #[error("{path}: {ancestor} is not a directory, so nothing can be created inside it")]
    NotADirectory { path: String, ancestor: String },
    #[error("{path}: {link} is a symbolic link to {target}, which does not exist")]
    DanglingLink {
        path: String,
        link: String,
        target: String,
    },
    #[error("{path}: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
}

/// Checks, before any work, that an output path can be created: the nearest existing
/// ancestor is a directory (`--out afile/sub` is refused) and neither the path nor an
/// ancestor is a dangling symbolic link. Reads metadata only.
pub fn check_output_path(path: &Path) -> Result<(), OutPathError> {
    let p = path.display().to_string();
    for a in path.ancestors() {
        let a = if a.as_os_str().is_empty() {
            Path::new(".")
        } else {
            a
        };
        match std::fs::metadata(a) {
            Ok(m) if m.is_dir() => return Ok(()),
            Ok(_) if a == path => {} // the output file itself; its owner checks it
            Ok(_) => {
                return Err(OutPathError::NotADirectory {
                    path: p,
                    ancestor: a.display().to_string(),
                });
            }
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                if let Ok(target) = std::fs::read_link(a) {
                    return Err(OutPathError::DanglingLink {
                        path: p,
                        link: a.display().to_string(),
                        target: target.display().to_string(),
                    });
                }
            }
            Err(e) if e.raw_os_error() == Some(20) => {} // ENOTDIR: an ancestor says it
            Err(source) => return Err(OutPathError::Io { path: p, source }),
        }
    }
    Ok(())
}

#[cfg(test)]
mod out_path_tests {
    use super::*;

    #[test]
    fn a_path_below_a_file_and_a_dangling_link_are_refused() {
        let dir = std::env::temp_dir().join(format!("adcs-mc-outpath-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join("afile");
        std::fs::write(&file, "x").unwrap();
        let e = check_output_path(&file.join("sub/h.parquet")).unwrap_err();
        assert!(matches!(e, OutPathError::NotADirectory { .. }), "{e}");
        let link = dir.join("dangling");
        let _ = std::fs::remove_file(&link);
        std::os::unix::fs::symlink(dir.join("nowhere"), &link).unwrap();
        let e = check_output_path(&link).unwrap_err();
        assert!(matches!(e, OutPathError::DanglingLink { .. }), "{e}");
        check_output_path(&dir.join("new/h.parquet")).unwrap();
        check_output_path(&file).unwrap();
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
