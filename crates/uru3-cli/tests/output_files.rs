//! Single files are replaced only when they are regular files: `uru3 export mjcf --out` (and
//! every command writing through the one atomic writer) refuses a device, FIFO, socket or
//! folder at the target, or a link to one, with exit status 2 and one line naming it, leaves
//! it as it was and leaves no temporary file; through a link to a regular file it replaces the
//! file the link names.

mod common;

use common::{assert_bad_input, uru3};
use proptest::prelude::*;
use std::os::unix::fs::FileTypeExt;
use std::path::{Path, PathBuf};

fn examples() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples")
}

fn export(out: &Path) -> std::process::Output {
    let design = examples().join("reference.toml");
    uru3(&[
        "export",
        "mjcf",
        "--design",
        design.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ])
}

fn mkfifo(p: &Path) {
    use std::os::unix::ffi::OsStrExt;
    let c = std::ffi::CString::new(p.as_os_str().as_bytes()).unwrap();
    // SAFETY: a valid NUL-terminated path, only read.
    assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o644) }, 0);
}

/// The names in `dir` and what `out` is (its type, its bytes if a regular file: no FIFO is
/// opened), links not followed.
fn state(dir: &Path, out: &Path) -> (Vec<String>, Option<String>, Vec<u8>) {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    let m = std::fs::symlink_metadata(out).ok();
    let bytes = match &m {
        Some(m) if m.is_file() => std::fs::read(out).unwrap(),
        _ => Vec::new(),
    };
    (names, m.map(|m| format!("{:?}", m.file_type())), bytes)
}

#[test]
fn a_device_is_refused_and_stays_a_device() {
    let tmp = tempfile::tempdir().unwrap();
    for minor in [7, 3] {
        let dev = common::device_node(tmp.path(), minor);
        let o = export(&dev);
        assert_bad_input(
            &o,
            &format!(
                "error: {}: is a character device, not a regular file; refusing to replace it",
                dev.display()
            ),
        );
        let m = std::fs::symlink_metadata(&dev).unwrap();
        assert!(
            m.file_type().is_char_device(),
            "{} is no longer a device",
            dev.display()
        );
    }
}

#[test]
fn a_missing_folder_is_bad_input() {
    let tmp = tempfile::tempdir().unwrap();
    let o = export(&tmp.path().join("missing/model.xml"));
    assert_bad_input(&o, "model.xml: cannot create a temporary file beside it");
    assert_eq!(state(tmp.path(), tmp.path()).0, Vec::<String>::new());
}

/// What is at `--out` before the export.
#[derive(Debug, Clone, Copy)]
enum Target {
    Absent,
    Regular,
    Folder,
    Fifo,
    Socket,
    LinkToRegular,
    LinkToFifo,
    LinkToFolder,
    LinkToDevice,
    DanglingLink,
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 30, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn only_a_regular_file_or_a_new_name_takes_the_model(
        target in prop::sample::select(vec![
            Target::Absent, Target::Regular, Target::Folder, Target::Fifo, Target::Socket,
            Target::LinkToRegular, Target::LinkToFifo, Target::LinkToFolder, Target::LinkToDevice,
            Target::DanglingLink,
        ]),
        name in "[a-z]{1,8}(\\.xml)?",
    ) {
        let tmp = tempfile::tempdir().unwrap();
        let d = tmp.path();
        let out = d.join(&name);
        let real = d.join("real.target");
        let link = |to: &Path| std::os::unix::fs::symlink(to, &out).unwrap();
        match target {
            Target::Absent => {}
            Target::Regular => std::fs::write(&out, "old").unwrap(),
            Target::Folder => std::fs::create_dir(&out).unwrap(),
            Target::Fifo => mkfifo(&out),
            Target::Socket => drop(std::os::unix::net::UnixListener::bind(&out).unwrap()),
            Target::LinkToRegular => {
                std::fs::write(&real, "old").unwrap();
                link(&real);
            }
            Target::LinkToFifo => {
                mkfifo(&real);
                link(&real);
            }
            Target::LinkToFolder => {
                std::fs::create_dir(&real).unwrap();
                link(&real);
            }
            Target::LinkToDevice => link(&common::device_node(d, 3)),
            Target::DanglingLink => link(&d.join("nowhere")),
        }
        let before = (state(d, &out), state(d, &real));
        let o = export(&out);
        match target {
            Target::Absent | Target::Regular | Target::LinkToRegular => {
                prop_assert!(o.status.success(), "{}", common::stderr(&o));
                let holder = if matches!(target, Target::LinkToRegular) { &real } else { &out };
                let text = std::fs::read_to_string(holder).unwrap();
                prop_assert!(text.starts_with("<mujoco") || text.contains("<mujoco"), "{text:.80}");
                if matches!(target, Target::LinkToRegular) {
                    prop_assert!(out.is_symlink());
                }
            }
            _ => {
                let e = common::stderr(&o);
                prop_assert_eq!(o.status.code(), Some(2), "{}", e);
                prop_assert_eq!(e.trim_end().lines().count(), 1, "{}", e);
                let want = format!("error: {}: is ", out.display());
                prop_assert!(e.starts_with(&want), "{}", e);
                prop_assert!(e.contains("refusing to replace it"), "{}", e);
                prop_assert_eq!((state(d, &out), state(d, &real)), before);
            }
        }
        let names = state(d, &out).0;
        prop_assert!(names.iter().all(|n| !n.ends_with(".tmp")), "{:?}", names);
    }
}
