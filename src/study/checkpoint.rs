//! Crash-safe sweeps: an append-only journal of completed sweep points, so a
//! killed or interrupted `reproduce` resumes where it stopped.
//!
//! The journal is a JSON-lines file. Its first line names the run key (a
//! stable FNV-1a hash of the settings that determine the results); every
//! further line is one completed point — study label, index, parameters and
//! the full result — written, flushed and synced (`sync_data`) as the point
//! finishes. A torn last line (a process killed mid-write) is ignored and cut
//! off on reopening. Floats are written by serde_json in shortest round-trip
//! form and read back exactly (feature `float_roundtrip`), so a resumed run's
//! results are bit-identical to an uninterrupted one.
//!
//! Each point line ends with `"sum":"<FNV-1a of the line before it>"`; a line
//! that fails its checksum (interleaved or damaged) is ignored, so its point
//! is recomputed, never reused. [`DirLock`] keeps a second run out of the
//! same output directory. Journals of format 1 (before checksums) are refused
//! with a request to rerun with `--fresh`.

use crate::error::{Error, Result};
use crate::study::sweep::par_map;
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::fs::{File, OpenOptions};
use std::io::{Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Mutex;

/// Version of the journal format (in the header line).
pub const JOURNAL_FORMAT: u32 = 2;

/// 64-bit FNV-1a of `bytes`, as 16 hex digits: stable across platforms and releases.
pub fn fnv1a_hex(bytes: &[u8]) -> String {
    const OFFSET: u64 = 0xcbf2_9ce4_8422_2325;
    const PRIME: u64 = 0x0000_0100_0000_01b3;
    let h = bytes
        .iter()
        .fold(OFFSET, |h, &b| (h ^ u64::from(b)).wrapping_mul(PRIME));
    format!("{h:016x}")
}

/// Why a journal could not be used.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum JournalError {
    /// The journal was written by a run with other settings.
    #[error("journal {} {}; rerun with --fresh to discard it", path.display(), settings_changed(.found, .expected))]
    SettingsChanged {
        /// The journal file.
        path: PathBuf,
        /// Run key in the journal.
        found: String,
        /// Run key of this run.
        expected: String,
    },
    /// The journal was written in another format (before per-line checksums).
    #[error("journal {} is in format {found}, this version reads format {JOURNAL_FORMAT}; rerun with --fresh to discard it", path.display())]
    FormatChanged {
        /// The journal file.
        path: PathBuf,
        /// Format in the journal.
        found: u32,
    },
    /// Another run holds the output directory.
    #[error("output directory {} is in use by another hybridsim run (process {}); wait for it to finish or choose another --out", dir.display(), pid.map_or_else(|| "unknown".to_string(), |p| p.to_string()))]
    Locked {
        /// The output directory.
        dir: PathBuf,
        /// The other process's id, as it wrote it in the lock file.
        pid: Option<u32>,
    },
    /// Reading or writing the journal failed.
    #[error("journal {}: {source}", path.display())]
    Io {
        /// The journal file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
}

/// Why a journal's run key does not match: other settings, or a header that
/// is not a run key at all (an edited or damaged file). Keys are quoted, so
/// that an invisible difference (a space, a look-alike character) shows.
fn settings_changed(found: &str, expected: &str) -> String {
    let is_key = found.len() == 16
        && found
            .bytes()
            .all(|b| matches!(b, b'0'..=b'9' | b'a'..=b'f'));
    if is_key {
        format!("belongs to a run with different settings (run key {found}, this run {expected})")
    } else {
        format!(
            "has a damaged header: its run key {found:?} is not 16 hexadecimal digits (this run's is {expected})"
        )
    }
}

#[derive(Serialize, Deserialize)]
struct Header {
    journal: u32,
    run_key: String,
}

#[derive(Serialize)]
struct LineOut<'a, R> {
    study: &'a str,
    index: usize,
    parameters: &'a serde_json::Value,
    result: &'a R,
}

/// What precedes a point line's checksum: `…,"sum":"<16 hex digits>"}`.
pub(crate) const SUM_KEY: &str = ",\"sum\":\"";

/// The JSON object a point line was checksummed over (the line without its
/// `"sum"` member), if the line carries a matching checksum.
pub(crate) fn checked_body(line: &[u8]) -> Option<Vec<u8>> {
    let tail = SUM_KEY.len() + 16 + 2;
    let cut = line.len().checked_sub(tail)?;
    let (body, sum) = line.split_at(cut);
    let hex = sum.strip_prefix(SUM_KEY.as_bytes())?.strip_suffix(b"\"}")?;
    let mut body = body.to_vec();
    body.push(b'}');
    (fnv1a_hex(&body).as_bytes() == hex).then_some(body)
}

#[derive(Deserialize)]
struct LineIn {
    study: String,
    index: usize,
    parameters: serde_json::Value,
    result: serde_json::Value,
}

/// An open journal: the completed points read at opening, and the file to append to.
#[derive(Debug)]
pub struct Journal {
    path: PathBuf,
    file: Mutex<File>,
    done: HashMap<(String, usize), (serde_json::Value, serde_json::Value)>,
    reused: AtomicUsize,
    written: AtomicUsize,
}

impl Journal {
    /// Open (or create) the journal at `path` for a run with key `run_key`.
    /// With `fresh`, an existing journal is discarded.
    ///
    /// # Errors
    /// [`JournalError::SettingsChanged`] if the journal's run key differs
    /// (and `fresh` is not set); I/O errors.
    pub fn open(
        path: &Path,
        run_key: &str,
        fresh: bool,
    ) -> std::result::Result<Journal, JournalError> {
        let io = |source| JournalError::Io {
            path: path.to_path_buf(),
            source,
        };
        let mut file = OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(path)
            .map_err(io)?;
        let mut text = Vec::new();
        file.read_to_end(&mut text).map_err(io)?;
        // Complete lines only: a torn last line is cut off before appending.
        let complete = text.iter().rposition(|&b| b == b'\n').map_or(0, |k| k + 1);
        let mut lines = text[..complete]
            .split(|&b| b == b'\n')
            .filter(|l| !l.is_empty());
        let header: Option<Header> = lines.next().and_then(|l| serde_json::from_slice(l).ok());
        let mut done = HashMap::new();
        let keep = match header {
            Some(h) if h.run_key == run_key && h.journal == JOURNAL_FORMAT && !fresh => {
                for l in lines.filter_map(checked_body) {
                    if let Ok(p) = serde_json::from_slice::<LineIn>(&l) {
                        done.insert((p.study, p.index), (p.parameters, p.result));
                    }
                }
                complete
            }
            Some(h) if h.journal != JOURNAL_FORMAT && !fresh => {
                return Err(JournalError::FormatChanged {
                    path: path.to_path_buf(),
                    found: h.journal,
                })
            }
            Some(h) if !fresh => {
                return Err(JournalError::SettingsChanged {
                    path: path.to_path_buf(),
                    found: h.run_key,
                    expected: run_key.to_string(),
                })
            }
            // Fresh, empty, or a header torn before its newline: start over.
            _ => 0,
        };
        file.set_len(keep as u64).map_err(io)?;
        file.seek(SeekFrom::End(0)).map_err(io)?;
        if keep == 0 {
            let mut line = serde_json::to_vec(&Header {
                journal: JOURNAL_FORMAT,
                run_key: run_key.to_string(),
            })
            .map_err(|e| io(e.into()))?;
            line.push(b'\n');
            file.write_all(&line).map_err(io)?;
            file.sync_data().map_err(io)?;
        }
        Ok(Journal {
            path: path.to_path_buf(),
            file: Mutex::new(file),
            done,
            reused: AtomicUsize::new(0),
            written: AtomicUsize::new(0),
        })
    }

    /// Path of the journal file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Completed points read at opening.
    pub fn completed(&self) -> usize {
        self.done.len()
    }

    /// Points reused (looked up successfully) so far.
    pub fn reused(&self) -> usize {
        self.reused.load(Ordering::Relaxed)
    }

    /// Points appended so far.
    pub fn written(&self) -> usize {
        self.written.load(Ordering::Relaxed)
    }

    /// The journaled result of point `index` of `study`, if present with the
    /// same parameters and readable as `R`.
    pub fn lookup<R: DeserializeOwned>(
        &self,
        study: &str,
        index: usize,
        parameters: &serde_json::Value,
    ) -> Option<R> {
        let (p, r) = self.done.get(&(study.to_string(), index))?;
        if p != parameters {
            return None;
        }
        let r = R::deserialize(r).ok()?;
        self.reused.fetch_add(1, Ordering::Relaxed);
        Some(r)
    }

    /// Hold the journal so that no line is being written while the guard
    /// lives (for a process that exits without waiting for its workers).
    pub fn hold(&self) -> std::sync::MutexGuard<'_, File> {
        self.file.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Append a completed point: one line, flushed and synced before returning.
    ///
    /// # Errors
    /// I/O errors.
    pub fn record<R: Serialize>(
        &self,
        study: &str,
        index: usize,
        parameters: &serde_json::Value,
        result: &R,
    ) -> std::result::Result<(), JournalError> {
        let io = |source| JournalError::Io {
            path: self.path.clone(),
            source,
        };
        let mut line = serde_json::to_vec(&LineOut {
            study,
            index,
            parameters,
            result,
        })
        .map_err(|e| io(e.into()))?;
        let sum = fnv1a_hex(&line);
        line.pop();
        line.extend_from_slice(format!("{SUM_KEY}{sum}\"}}\n").as_bytes());
        let mut f = self.file.lock().unwrap_or_else(|e| e.into_inner());
        f.write_all(&line).map_err(io)?;
        f.flush().map_err(io)?;
        f.sync_data().map_err(io)?;
        self.written.fetch_add(1, Ordering::Relaxed);
        Ok(())
    }
}

/// An advisory lock on an output directory (`flock(2)` on `DIR/.hybridsim.lock`,
/// which holds the owner's process id), held until dropped or the process ends.
#[derive(Debug)]
pub struct DirLock {
    _file: File,
}

/// Name of the lock file inside the output directory.
pub const LOCK_FILE: &str = ".hybridsim.lock";

impl DirLock {
    /// Lock `dir` for this process.
    ///
    /// # Errors
    /// [`JournalError::Locked`] with the holder's process id if another
    /// process holds it; I/O errors.
    pub fn acquire(dir: &Path) -> std::result::Result<DirLock, JournalError> {
        let path = dir.join(LOCK_FILE);
        let io = |source| JournalError::Io {
            path: path.clone(),
            source,
        };
        let mut file = OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(&path)
            .map_err(io)?;
        if !try_lock(&file).map_err(io)? {
            let mut text = String::new();
            let _ = file.read_to_string(&mut text);
            return Err(JournalError::Locked {
                dir: dir.to_path_buf(),
                pid: text.trim().parse().ok(),
            });
        }
        file.set_len(0).map_err(io)?;
        file.seek(SeekFrom::Start(0)).map_err(io)?;
        writeln!(file, "{}", std::process::id()).map_err(io)?;
        file.sync_data().map_err(io)?;
        Ok(DirLock { _file: file })
    }
}

/// Take an exclusive `flock` without waiting: `Ok(false)` if another holds it.
#[cfg(unix)]
fn try_lock(file: &File) -> std::io::Result<bool> {
    use std::os::unix::io::AsRawFd;
    // SAFETY: flock only reads the descriptor, which `file` keeps open.
    let r = unsafe { libc::flock(file.as_raw_fd(), libc::LOCK_EX | libc::LOCK_NB) };
    if r == 0 {
        return Ok(true);
    }
    let e = std::io::Error::last_os_error();
    if e.raw_os_error() == Some(libc::EWOULDBLOCK) {
        Ok(false)
    } else {
        Err(e)
    }
}

/// Without `flock`, no lock is taken.
#[cfg(not(unix))]
fn try_lock(_file: &File) -> std::io::Result<bool> {
    Ok(true)
}

/// How a long run is checkpointed and stopped: an optional journal of
/// completed points, and an optional interrupt flag (e.g. set on Ctrl-C).
/// When the flag is set, no new point starts; points in flight finish and
/// are journaled, and the run returns [`crate::Error::Interrupted`].
#[derive(Debug, Clone, Copy, Default)]
pub struct RunControl<'a> {
    /// Journal of completed points (lookups before, records after each point).
    pub journal: Option<&'a Journal>,
    /// Set to stop the run cleanly.
    pub interrupt: Option<&'a AtomicBool>,
}

impl RunControl<'_> {
    /// Whether the run was asked to stop.
    pub fn interrupted(&self) -> bool {
        self.interrupt.is_some_and(|f| f.load(Ordering::SeqCst))
    }
}

/// [`par_map`] with a journal: each item's result is looked up first (study
/// label `study`, index, and `parameters(item)`, which must match), computed
/// only if missing, and journaled as soon as it is done. The output equals
/// `par_map(items, f, ..)` whether results were computed or read back.
///
/// # Errors
/// [`Error::Interrupted`] if `control`'s flag was set before every item was
/// done (items in flight finish and are journaled first); [`Error::Output`]
/// if the journal cannot be written.
pub fn journaled_map<T: Sync, R: Send + Serialize + DeserializeOwned>(
    items: &[T],
    study: &str,
    parameters: impl Fn(&T) -> serde_json::Value + Sync,
    f: impl Fn(&T) -> R + Sync,
    control: RunControl<'_>,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<Vec<R>> {
    let indexed: Vec<(usize, &T)> = items.iter().enumerate().collect();
    let out = par_map(
        &indexed,
        |&(index, item)| -> Option<std::result::Result<R, String>> {
            let p = control.journal.map(|_| parameters(item));
            if let (Some(j), Some(p)) = (control.journal, &p) {
                if let Some(r) = j.lookup(study, index, p) {
                    return Some(Ok(r));
                }
            }
            if control.interrupted() {
                return None;
            }
            let r = f(item);
            if let (Some(j), Some(p)) = (control.journal, &p) {
                if let Err(e) = j.record(study, index, p, &r) {
                    return Some(Err(e.to_string()));
                }
            }
            Some(Ok(r))
        },
        progress,
    );
    let mut results = Vec::with_capacity(out.len());
    for r in out {
        match r {
            None => return Err(Error::Interrupted),
            Some(Err(reason)) => {
                return Err(Error::Output {
                    path: control
                        .journal
                        .map_or_else(PathBuf::new, |j| j.path().to_path_buf()),
                    reason,
                })
            }
            Some(Ok(r)) => results.push(r),
        }
    }
    Ok(results)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fnv1a_matches_the_reference_vectors() {
        assert_eq!(fnv1a_hex(b""), "cbf29ce484222325");
        assert_eq!(fnv1a_hex(b"a"), "af63dc4c8601ec8c");
    }

    #[test]
    fn journal_reuses_points_ignores_a_torn_line_and_refuses_other_settings() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("journal.jsonl");
        let p = serde_json::json!({"mu_bar": 0.1});
        {
            let j = Journal::open(&path, "k1", false).unwrap();
            j.record("s", 0, &p, &vec![0.1f64, 1.0 / 3.0]).unwrap();
        }
        // A torn line, as if killed mid-write.
        let mut f = OpenOptions::new().append(true).open(&path).unwrap();
        f.write_all(b"{\"study\":\"s\",\"ind").unwrap();
        drop(f);
        let j = Journal::open(&path, "k1", false).unwrap();
        assert_eq!(j.completed(), 1);
        let v: Vec<f64> = j.lookup("s", 0, &p).unwrap();
        assert_eq!(v, vec![0.1, 1.0 / 3.0]);
        assert!(j.lookup::<Vec<f64>>("s", 1, &p).is_none());
        j.record("s", 1, &p, &vec![2.0f64]).unwrap();
        drop(j);
        let text = std::fs::read_to_string(&path).unwrap();
        assert_eq!(text.lines().count(), 3, "{text}");
        assert!(matches!(
            Journal::open(&path, "k2", false),
            Err(JournalError::SettingsChanged { .. })
        ));
        let j = Journal::open(&path, "k2", true).unwrap();
        assert_eq!(j.completed(), 0);
    }

    /// Regression: an edited header was reported as "different settings
    /// (run key X, this run X)", the same key twice. A key that is not one is
    /// called a damaged header, quoted so that the difference shows.
    #[test]
    fn edited_journal_header_is_not_reported_as_the_same_key_twice() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("journal.jsonl");
        let key = "31e2c0a5634de5b4";
        std::fs::write(&path, format!("{{\"journal\":2,\"run_key\":\"{key} \"}}\n")).unwrap();
        let e = Journal::open(&path, key, false).unwrap_err().to_string();
        assert!(
            e.contains("damaged header") && e.contains(&format!("\"{key} \"")),
            "{e}"
        );
        std::fs::write(&path, "{\"journal\":2,\"run_key\":\"0123456789abcdef\"}\n").unwrap();
        let e = Journal::open(&path, key, false).unwrap_err().to_string();
        assert!(
            e.contains("run key 0123456789abcdef, this run 31e2c0a5634de5b4"),
            "{e}"
        );
    }

    /// Regression: interleaved lines from two runs were read back. A
    /// line failing its checksum is dropped (recomputed), the rest kept.
    #[test]
    fn journal_lines_failing_their_checksum_are_not_reused() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("journal.jsonl");
        let p = serde_json::json!({"mu_bar": 0.1});
        {
            let j = Journal::open(&path, "k", false).unwrap();
            for i in 0..3 {
                j.record("s", i, &p, &(i as f64)).unwrap();
            }
        }
        let text = std::fs::read_to_string(&path).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert!(lines[1].contains("\"sum\":\""), "{}", lines[1]);
        // Damage line 2 (index 1) without breaking its JSON: change the result.
        let damaged = lines[2].replace("\"result\":1.0", "\"result\":7.0");
        assert_ne!(damaged, lines[2]);
        let text = [lines[0], lines[1], &damaged, lines[3]].join("\n") + "\n";
        std::fs::write(&path, text).unwrap();
        let j = Journal::open(&path, "k", false).unwrap();
        assert_eq!(j.completed(), 2);
        assert_eq!(j.lookup::<f64>("s", 0, &p), Some(0.0));
        assert_eq!(j.lookup::<f64>("s", 1, &p), None);
        assert_eq!(j.lookup::<f64>("s", 2, &p), Some(2.0));
        drop(j);
        // A journal of format 1 is refused with a request for --fresh.
        std::fs::write(&path, "{\"journal\":1,\"run_key\":\"k\"}\n").unwrap();
        let e = Journal::open(&path, "k", false).unwrap_err();
        assert!(
            matches!(e, JournalError::FormatChanged { found: 1, .. }),
            "{e}"
        );
        assert!(e.to_string().contains("--fresh"));
    }

    #[test]
    fn a_locked_directory_names_its_holder() {
        let dir = tempfile::tempdir().unwrap();
        let held = DirLock::acquire(dir.path()).unwrap();
        // flock locks belong to the open file description: a second open in
        // the same process conflicts as another process's would.
        match DirLock::acquire(dir.path()) {
            Err(JournalError::Locked { pid, .. }) => assert_eq!(pid, Some(std::process::id())),
            other => panic!("expected Locked, got {other:?}"),
        }
        drop(held);
        DirLock::acquire(dir.path()).unwrap();
    }
}
