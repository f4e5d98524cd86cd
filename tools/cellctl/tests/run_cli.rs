//! `cellctl run`'s flags are checked before anything starts: a bad timeout is refused naming
//! the flag and the value, and the state directory is not created.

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
