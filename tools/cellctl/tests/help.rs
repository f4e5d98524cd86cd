//! `cellctl --help` and every subcommand's help: a one-line description and an example; and
//! `docs/cli.md`, the whole command-line reference, which is every command's and subcommand's
//! `--help` as the program prints it: a test renders the page again from the program and fails
//! when the page is stale, so the reference never drifts from the flags.
//! `CELLCTL_BLESS=1 cargo test -p cellctl --test help` rewrites it.

use std::path::Path;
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

/// The section of command `path` and, after it, those of its subcommands, depth first.
fn render(path: &mut Vec<String>, out: &mut String) {
    let args: Vec<&str> = path.iter().map(String::as_str).collect();
    let text = help(&args);
    out.push_str(&format!(
        "\n## `cellctl{}`\n\n```text\n{}```\n",
        args.iter().map(|a| format!(" {a}")).collect::<String>(),
        text
    ));
    for sub in commands(&text) {
        path.push(sub);
        render(path, out);
        path.pop();
    }
}

#[test]
fn the_cli_reference_is_the_program_s_help() {
    let mut page = String::from(
        "# `cellctl` command-line reference\n\n\
         Every command's `--help`, as `cellctl` prints it (generated: `CELLCTL_BLESS=1 cargo test -p cellctl --test help` \
         rewrites this page, and the test fails when it is stale). The README's CLI table gives the \
         main flags; paths given as flags are relative to the working directory, paths inside `cell.toml` to the \
         config file's folder. Units: millimetres and degrees; digit 0 is the thumb, fingers 1..n-1 \
         counter-clockwise.\n",
    );
    render(&mut Vec::new(), &mut page);
    // nested commands found under their parents' `Commands:` headings
    for nested in ["## `cellctl journal verify`", "## `cellctl world place`"] {
        assert!(
            page.contains(nested),
            "no section {nested}: the subcommands were not found"
        );
    }
    let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/cli.md");
    if std::env::var("CELLCTL_BLESS").is_ok_and(|v| v == "1") {
        std::fs::write(&file, &page).unwrap();
        return;
    }
    let on_disk = std::fs::read_to_string(&file).unwrap_or_default();
    if on_disk != page {
        let line = on_disk
            .lines()
            .zip(page.lines())
            .position(|(a, b)| a != b)
            .unwrap_or(on_disk.lines().count().min(page.lines().count()));
        panic!(
            "docs/cli.md is stale from line {} on (the program's help differs); rewrite it with \
             CELLCTL_BLESS=1 cargo test -p cellctl --test help",
            line + 1
        );
    }
}
