//! `cellctl run`'s flags are checked before anything starts: a bad timeout is refused naming
//! the flag and the value, and the state directory is not created. The operator's commands
//! to a state directory that holds no journal are refused, creating nothing.

use std::process::Command;

#[test]
fn a_bad_timeout_is_refused_before_the_journal_is_opened() {
    let dir = tempfile::tempdir().unwrap();
    let state = dir.path().join("state");
    for (flag, value) in [
        ("--ready-timeout-s", "-1"),
        ("--answer-timeout-s", "0"),
        ("--answer-timeout-s", "nan"),
        // Longer than the config allows its own timeouts (a day).
        ("--ready-timeout-s", "100000"),
    ] {
        let out = Command::new(env!("CARGO_BIN_EXE_cellctl"))
            .current_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
            .args(["run", "--state", state.to_str().unwrap(), flag, value])
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{flag} {value} accepted");
        assert!(
            err.contains(flag)
                && err.contains(&format!("{value}: must be a positive number of seconds, at most 86400")),
            "{flag} {value}: {err}"
        );
        assert!(!state.exists(), "{flag} {value}: the state directory was created");
    }
}

#[test]
fn an_estop_or_resume_to_a_directory_with_no_journal_fails_and_creates_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("mistyped");
    let empty = dir.path().join("empty");
    std::fs::create_dir(&empty).unwrap();
    for state in [&missing, &empty] {
        for command in ["estop", "resume"] {
            let out = Command::new(env!("CARGO_BIN_EXE_cellctl"))
                .args([command, "--state", state.to_str().unwrap()])
                .output()
                .unwrap();
            let err = String::from_utf8_lossy(&out.stderr);
            assert!(!out.status.success(), "{command} to {state:?} succeeded");
            assert!(
                err.contains("holds no journal") && err.contains("not carried out"),
                "{err}"
            );
        }
    }
    assert!(!missing.exists(), "the mistyped directory was created");
    assert_eq!(
        std::fs::read_dir(&empty).unwrap().count(),
        0,
        "files appeared in the empty directory"
    );
}
