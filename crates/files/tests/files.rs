//! The file rules, on real files in a temporary folder: what is refused on reading, and
//! what an atomic write keeps of the file it replaces.

use std::path::Path;

use warpgraph_files::{FileError, FileRole, read_bytes, read_text, write_atomic};

#[test]
fn a_folder_is_refused_as_a_file() {
    let dir = tempfile::tempdir().unwrap();
    let err = read_bytes(dir.path(), FileRole::Graph).unwrap_err();
    assert!(
        matches!(
            err,
            FileError::NotRegular {
                found: "a folder",
                ..
            }
        ),
        "{err}"
    );
}

#[test]
fn a_missing_file_names_its_role() {
    let dir = tempfile::tempdir().unwrap();
    let err = read_bytes(&dir.path().join("g.ron"), FileRole::Graph).unwrap_err();
    assert!(
        err.to_string().contains("the graph file does not exist"),
        "{err}"
    );
}

#[cfg(unix)]
#[test]
fn a_fifo_is_refused_without_waiting_for_a_writer() {
    let dir = tempfile::tempdir().unwrap();
    let fifo = dir.path().join("pipe.ron");
    let c = std::ffi::CString::new(fifo.to_str().unwrap()).unwrap();
    // SAFETY: a valid NUL-terminated path.
    assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o644) }, 0);
    // Nobody ever writes to the FIFO: a blocking open would never return.
    let err = read_bytes(&fifo, FileRole::Graph).unwrap_err();
    assert!(err.to_string().contains("named pipe"), "{err}");
}

#[cfg(unix)]
#[test]
fn an_endless_device_is_refused() {
    let err = read_bytes(Path::new("/dev/zero"), FileRole::Graph).unwrap_err();
    assert!(err.to_string().contains("character device"), "{err}");
}

#[test]
fn a_file_over_its_cap_is_refused_before_reading() {
    let dir = tempfile::tempdir().unwrap();
    let big = dir.path().join("big.ron");
    let file = std::fs::File::create(&big).unwrap();
    file.set_len(FileRole::Manifest.cap() + 1).unwrap();
    let err = read_bytes(&big, FileRole::Manifest).unwrap_err();
    assert!(matches!(err, FileError::TooLarge { .. }), "{err}");
    // Exactly at the cap is fine.
    file.set_len(FileRole::Manifest.cap()).unwrap();
    assert_eq!(
        read_bytes(&big, FileRole::Manifest).unwrap().len() as u64,
        FileRole::Manifest.cap()
    );
}

#[test]
fn text_loses_its_byte_order_mark_and_bad_utf8_is_located() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("g.ron");
    std::fs::write(&path, b"\xEF\xBB\xBF(version: 1)").unwrap();
    assert_eq!(read_text(&path, FileRole::Graph).unwrap(), "(version: 1)");
    std::fs::write(&path, b"(version: 1,\n  nodes: [\xFF])").unwrap();
    match read_text(&path, FileRole::Graph).unwrap_err() {
        FileError::NotUtf8 { line, column, .. } => assert_eq!((line, column), (2, 11)),
        other => panic!("{other}"),
    }
}

#[test]
fn a_write_replaces_the_whole_file_and_leaves_no_temporary() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("out.png");
    std::fs::write(&path, b"old old old").unwrap();
    write_atomic(&path, b"new").unwrap();
    assert_eq!(std::fs::read(&path).unwrap(), b"new");
    let names: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names, vec![std::ffi::OsString::from("out.png")]);
    // Other tests write in parallel: only this folder's temporaries are this write's.
    assert!(
        !warpgraph_files::cleanup::live_temporaries()
            .iter()
            .any(|t| t.starts_with(dir.path()))
    );
}

#[test]
fn a_name_of_255_bytes_can_be_written() {
    // The temporary's name does not grow with the target's.
    let dir = tempfile::tempdir().unwrap();
    let name = format!("{}.png", "a".repeat(251));
    assert_eq!(name.len(), 255);
    write_atomic(&dir.path().join(&name), b"x").unwrap();
    assert_eq!(std::fs::read(dir.path().join(&name)).unwrap(), b"x");
}

#[cfg(unix)]
mod unix {
    use std::os::unix::fs::{MetadataExt, PermissionsExt, symlink};

    use super::*;

    #[test]
    fn a_symbolic_link_is_written_through_and_stays_a_link() {
        let dir = tempfile::tempdir().unwrap();
        let real = dir.path().join("real.ron");
        let link = dir.path().join("link.ron");
        std::fs::write(&real, b"old").unwrap();
        symlink(&real, &link).unwrap();
        write_atomic(&link, b"new").unwrap();
        assert!(
            std::fs::symlink_metadata(&link)
                .unwrap()
                .file_type()
                .is_symlink()
        );
        assert_eq!(std::fs::read(&real).unwrap(), b"new");
    }

    #[test]
    fn the_mode_of_the_replaced_file_is_kept() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("g.ron");
        std::fs::write(&path, b"old").unwrap();
        std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o640)).unwrap();
        write_atomic(&path, b"new").unwrap();
        let mode = std::fs::metadata(&path).unwrap().permissions().mode() & 0o777;
        assert_eq!(mode, 0o640);
    }

    #[test]
    fn hard_links_all_see_the_new_content() {
        let dir = tempfile::tempdir().unwrap();
        let a = dir.path().join("a.ron");
        let b = dir.path().join("b.ron");
        std::fs::write(&a, b"old").unwrap();
        std::fs::hard_link(&a, &b).unwrap();
        write_atomic(&a, b"new").unwrap();
        assert_eq!(std::fs::read(&b).unwrap(), b"new");
        assert_eq!(std::fs::metadata(&a).unwrap().nlink(), 2);
    }

    #[test]
    fn a_link_planted_where_an_old_temporary_name_went_is_not_followed() {
        // Names were once `.NAME.PID.tmp`; now they are random and created exclusively.
        let dir = tempfile::tempdir().unwrap();
        let victim = dir.path().join("victim.png");
        std::fs::write(&victim, b"precious").unwrap();
        let path = dir.path().join("out.png");
        let old_style = dir
            .path()
            .join(format!(".out.png.{}.tmp", std::process::id()));
        symlink(&victim, &old_style).unwrap();
        write_atomic(&path, b"result").unwrap();
        assert_eq!(std::fs::read(&victim).unwrap(), b"precious");
        assert_eq!(std::fs::read(&path).unwrap(), b"result");
    }

    #[test]
    fn writing_over_a_device_or_folder_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let err = write_atomic(dir.path(), b"x").unwrap_err();
        assert!(matches!(err, FileError::NotRegular { .. }), "{err}");
        let err = write_atomic(Path::new("/dev/null"), b"x").unwrap_err();
        assert!(err.to_string().contains("character device"), "{err}");
    }

    #[test]
    fn a_new_file_gets_the_umask_mode_not_the_temporary_one() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("new.png");
        write_atomic(&path, b"x").unwrap();
        // SAFETY: umask only reads and sets the process mask; set back at once.
        let umask = unsafe {
            let m = libc::umask(0o022);
            libc::umask(m);
            m
        };
        let mode = std::fs::metadata(&path).unwrap().permissions().mode() & 0o777;
        assert_eq!(mode, 0o666 & !(umask as u32));
    }
}

/// A temporary named as an atomic write names it, with the writer's process number `pid`
/// and host tag `host`.
fn temporary_of(dir: &Path, pid: u32, host: &str) -> std::path::PathBuf {
    let path = dir.join(format!(".wg-{pid}-{host}-AbCdEfGh.tmp"));
    std::fs::write(&path, b"half written").unwrap();
    path
}

#[cfg(unix)]
#[test]
fn only_temporaries_of_processes_gone_from_this_host_are_removed() {
    use warpgraph_files::{StagedFile, remove_orphaned_temporaries};
    let dir = tempfile::tempdir().unwrap();
    // This process's own temporary, as a write in progress names it: `.wg-PID-HOST-...`.
    let staged = StagedFile::new(&dir.path().join("result.png")).unwrap();
    let own = staged
        .path()
        .file_name()
        .unwrap()
        .to_str()
        .unwrap()
        .to_string();
    let mut fields = own.trim_start_matches(".wg-").splitn(3, '-');
    let (pid, host) = (fields.next().unwrap(), fields.next().unwrap());
    assert_eq!(pid, std::process::id().to_string(), "{own}");
    // A process that has ended: its number names no process any more.
    let mut child = std::process::Command::new("true").spawn().unwrap();
    let gone = child.id();
    child.wait().unwrap();
    let orphan = temporary_of(dir.path(), gone, host);
    let elsewhere = temporary_of(dir.path(), gone, "0badc0de");
    let live = temporary_of(dir.path(), std::process::id(), host);
    let folder = dir.path().join(format!(".wg-{gone}-{host}-folder.tmp"));
    std::fs::create_dir(&folder).unwrap();
    let user_file = dir.path().join(".wg-notes.txt");
    std::fs::write(&user_file, b"mine").unwrap();

    assert_eq!(remove_orphaned_temporaries(dir.path()), 1);
    assert!(!orphan.exists(), "the ended process's temporary goes");
    for kept in [
        &elsewhere,
        &live,
        &folder,
        &user_file,
        &staged.path().to_path_buf(),
    ] {
        assert!(kept.exists(), "{} is kept", kept.display());
    }
    // The write in progress still completes.
    std::fs::write(staged.path(), b"whole").unwrap();
    staged.commit().unwrap();
    assert_eq!(
        std::fs::read(dir.path().join("result.png")).unwrap(),
        b"whole"
    );
}
