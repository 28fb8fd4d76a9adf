use super::*;
use std::os::unix::fs::{symlink, FileTypeExt};
use std::process::Command;

/// Names in `dir`, sorted.
fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

/// A writer that fails with "No space left on device" once `room` bytes are
/// written, as a full disk does.
struct FullAfter<'a> {
    inner: &'a mut OutputFile,
    room: usize,
}

impl Write for FullAfter<'_> {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        if self.room == 0 {
            return Err(io::Error::from_raw_os_error(libc::ENOSPC));
        }
        let n = buf.len().min(self.room);
        self.room -= n;
        self.inner.write(&buf[..n])
    }
    fn flush(&mut self) -> io::Result<()> {
        self.inner.flush()
    }
}

#[test]
fn regular_file_is_replaced_atomically_and_no_temporary_stays() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("a.csv");
    fs::write(&p, "old").unwrap();
    let mut f = OutputFile::create(&p).unwrap();
    f.write_all(b"new").unwrap();
    // Until the commit the old content is what a reader sees.
    assert_eq!(fs::read_to_string(&p).unwrap(), "old");
    assert_eq!(names(dir.path()).len(), 2);
    f.commit().unwrap();
    assert_eq!(fs::read_to_string(&p).unwrap(), "new");
    assert_eq!(names(dir.path()), ["a.csv"]);
}

#[test]
fn temporary_files_left_behind_on_a_failed_write() {
    // Regression: a full disk left `.NAME.tmp-PID` behind on every failed write.
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("results.json");
    fs::write(&p, "old").unwrap();
    let mut f = OutputFile::create(&p).unwrap();
    let e = FullAfter {
        inner: &mut f,
        room: 10,
    }
    .write_all(&[b'x'; 100])
    .unwrap_err();
    assert_eq!(e.raw_os_error(), Some(libc::ENOSPC));
    drop(f);
    assert_eq!(names(dir.path()), ["results.json"]);
    assert_eq!(fs::read_to_string(&p).unwrap(), "old");

    // A failed rename (the target became a directory meanwhile) cleans up too.
    let q = dir.path().join("b.csv");
    let mut f = OutputFile::create(&q).unwrap();
    f.write_all(b"data").unwrap();
    fs::create_dir(&q).unwrap();
    fs::write(q.join("keep"), "x").unwrap();
    assert!(f.commit().is_err());
    assert_eq!(names(dir.path()), ["b.csv", "results.json"]);
}

#[test]
fn out_replaces_a_symlink_instead_of_its_target() {
    // Regression: a symlink was replaced by a regular file; now its target is written.
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    fs::create_dir(d.join("real")).unwrap();
    fs::write(d.join("real/data.csv"), "old").unwrap();
    symlink("real/data.csv", d.join("link")).unwrap();
    symlink("link", d.join("link2")).unwrap();
    write_atomically(&d.join("link2"), b"new").unwrap();
    assert!(fs::symlink_metadata(d.join("link2")).unwrap().is_symlink());
    assert!(fs::symlink_metadata(d.join("link")).unwrap().is_symlink());
    assert_eq!(fs::read_to_string(d.join("real/data.csv")).unwrap(), "new");
    assert_eq!(names(&d.join("real")), ["data.csv"]);

    // Dangling: the target is created, the link kept.
    symlink("real/new.csv", d.join("dangling")).unwrap();
    write_atomically(&d.join("dangling"), b"made").unwrap();
    assert!(fs::symlink_metadata(d.join("dangling"))
        .unwrap()
        .is_symlink());
    assert_eq!(fs::read_to_string(d.join("real/new.csv")).unwrap(), "made");

    // A loop is refused with ELOOP and nothing is written.
    symlink("loop_b", d.join("loop_a")).unwrap();
    symlink("loop_a", d.join("loop_b")).unwrap();
    let e = write_atomically(&d.join("loop_a"), b"x").unwrap_err();
    assert_eq!(e.raw_os_error(), Some(libc::ELOOP), "{e}");
    assert!(fs::symlink_metadata(d.join("loop_a")).unwrap().is_symlink());

    // A directory is refused.
    let e = write_atomically(&d.join("real"), b"x").unwrap_err();
    assert_eq!(e.raw_os_error(), Some(libc::EISDIR), "{e}");
    assert_eq!(names(&d.join("real")), ["data.csv", "new.csv"]);
}

#[test]
fn out_replaces_a_fifo_or_device_with_a_regular_file() {
    // Regression: devices and FIFOs were replaced by the renamed temporary.
    let dir = tempfile::tempdir().unwrap();
    let fifo = dir.path().join("pipe");
    assert!(Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .unwrap()
        .success());
    let reader = {
        let fifo = fifo.clone();
        std::thread::spawn(move || fs::read(&fifo).unwrap())
    };
    write_atomically(&fifo, b"through the pipe\n").unwrap();
    assert_eq!(reader.join().unwrap(), b"through the pipe\n");
    assert!(fs::symlink_metadata(&fifo).unwrap().file_type().is_fifo());
    assert_eq!(names(dir.path()), ["pipe"]);

    let null = Path::new("/dev/null");
    assert_eq!(
        resolve(null).unwrap(),
        Destination::Direct(null.to_path_buf())
    );
    write_atomically(null, b"nothing").unwrap();
    assert!(fs::metadata(null).unwrap().file_type().is_char_device());
    // A full device fails like a full disk, in place.
    let e = write_atomically(Path::new("/dev/full"), &[0; 1 << 17]).unwrap_err();
    assert_eq!(e.raw_os_error(), Some(libc::ENOSPC));
    assert!(fs::metadata("/dev/full")
        .unwrap()
        .file_type()
        .is_char_device());
}

#[test]
fn stale_temporaries_of_dead_processes_are_removed() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // A process that has exited: its id is free (until reused, which this
    // test cannot rule out, but the next few ids are unlikely to be taken).
    let mut child = Command::new("true").spawn().unwrap();
    let dead = child.id();
    child.wait().unwrap();
    let live = std::process::id();
    for name in [
        format!(".fig06.csv.tmp-{dead}"),
        format!(".results.json.tmp-{dead}"),
        format!(".fig06.csv.tmp-{live}"),
        "fig06.csv".to_string(),
        format!("fig06.csv.tmp-{dead}"),
        format!(".fig06.csv.tmp-{dead}x"),
    ] {
        fs::write(d.join(name), "x").unwrap();
    }
    let removed = remove_stale_temporaries(d, Some(OsStr::new("fig06.csv"))).unwrap();
    assert_eq!(removed, [d.join(format!(".fig06.csv.tmp-{dead}"))]);
    let removed = remove_stale_temporaries(d, None).unwrap();
    assert_eq!(removed, [d.join(format!(".results.json.tmp-{dead}"))]);
    let mut expected = vec![
        format!(".fig06.csv.tmp-{dead}x"),
        format!(".fig06.csv.tmp-{live}"),
        "fig06.csv".to_string(),
        format!("fig06.csv.tmp-{dead}"),
    ];
    expected.sort();
    assert_eq!(names(d), expected);
}

#[test]
fn temporary_names_are_parsed_strictly() {
    let pid = |s: &str, n: Option<&str>| temporary_pid(OsStr::new(s), n.map(OsStr::new));
    assert_eq!(pid(".a.csv.tmp-42", None), Some(42));
    assert_eq!(pid(".a.csv.tmp-42", Some("a.csv")), Some(42));
    assert_eq!(pid(".a.csv.tmp-42", Some("b.csv")), None);
    assert_eq!(pid(".a.tmp-1.tmp-7", Some("a.tmp-1")), Some(7));
    for bad in [
        ".a.csv.tmp-",
        ".a.csv.tmp-0",
        "a.csv.tmp-4",
        "..tmp-4",
        ".a.tmp-4 ",
    ] {
        assert_eq!(pid(bad, None), None, "{bad}");
    }
}

#[test]
fn descriptor_links_are_written_in_place_appending() {
    use std::os::fd::AsRawFd;
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("log");
    fs::write(&p, "a\n").unwrap();
    // As a shell's `>> log` leaves it, reached as /dev/fd/N or /proc/self/fd/N.
    let f = OpenOptions::new().append(true).open(&p).unwrap();
    for link in [
        format!("/proc/self/fd/{}", f.as_raw_fd()),
        format!("/dev/fd/{}", f.as_raw_fd()),
    ] {
        let link = PathBuf::from(link);
        assert_eq!(resolve(&link).unwrap(), Destination::Direct(link.clone()));
        write_atomically(&link, b"b\n").unwrap();
    }
    assert_eq!(fs::read_to_string(&p).unwrap(), "a\nb\nb\n");
    assert_eq!(names(dir.path()), ["log"]);
}
