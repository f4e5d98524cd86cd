//! `cellctl --help` and every subcommand's help: a one-line description and an example.

use std::process::Command;

fn try_help(args: &[&str]) -> Option<String> {
    let o = Command::new(env!("CARGO_BIN_EXE_cellctl"))
        .args(args)
        .arg("--help")
        .output()
        .unwrap();
    o.status.success().then(|| String::from_utf8(o.stdout).unwrap())
}

fn help(args: &[&str]) -> String {
    try_help(args).unwrap_or_else(|| panic!("cellctl {args:?} --help failed"))
}

/// The subcommand names listed under `Commands:` of a help text.
fn commands(text: &str) -> Vec<String> {
    text.lines()
        .skip_while(|l| !l.starts_with("Commands:"))
        .skip(1)
        .take_while(|l| l.starts_with("  "))
        .filter_map(|l| l.split_whitespace().next().map(String::from))
        .filter(|c| c != "help")
        .collect()
}

#[test]
fn every_command_says_what_it_does_with_an_example() {
    let top = help(&[]);
    assert!(top.contains("Examples:\n  cellctl "), "{top}");
    let cmds = commands(&top);
    assert!(cmds.len() >= 14, "{cmds:?}");
    let mut missing = Vec::new();
    for c in &cmds {
        let text = help(&[c.as_str()]);
        let first = text.lines().next().unwrap_or("");
        assert!(
            !first.is_empty() && !first.starts_with("Usage"),
            "{c}: no description line"
        );
        if !text.contains("Example") {
            missing.push(c.clone());
        }
        // Nested subcommands (journal list/show/…, world truth/place/clear).
        for sub in commands(&text) {
            // `cellctl journal DIR ACTION`: the directory comes first.
            let t = try_help(&[c.as_str(), sub.as_str()]).unwrap_or_else(|| help(&[c.as_str(), "DIR", sub.as_str()]));
            if !t.contains("Example") {
                missing.push(format!("{c} {sub}"));
            }
        }
    }
    assert!(missing.is_empty(), "no example in the help of {missing:?}");
}
