//! `docs/cli.md` is the whole command-line reference: every `cellctl` command's and
//! subcommand's `--help`, as the program prints it. This test renders the page again from the
//! program and fails when the page is stale, so the reference never drifts from the flags.
//! `CELLCTL_BLESS=1 cargo test -p cellctl --test cli_reference` rewrites it.

use std::path::Path;
use std::process::Command;

/// `cellctl PATH… --help`, its standard output.
fn help(path: &[String]) -> String {
    let o = Command::new(env!("CARGO_BIN_EXE_cellctl"))
        .args(path)
        .arg("--help")
        .env_remove("COLUMNS")
        .output()
        .unwrap();
    assert!(o.status.success(), "cellctl {path:?} --help: {o:?}");
    String::from_utf8(o.stdout).unwrap()
}

/// The subcommands a help text lists under `Commands:` (without `help`).
fn subcommands(text: &str) -> Vec<String> {
    text.lines()
        .skip_while(|l| *l != "Commands:")
        .skip(1)
        .take_while(|l| !l.trim().is_empty())
        .filter_map(|l| l.split_whitespace().next())
        .filter(|name| *name != "help")
        .map(String::from)
        .collect()
}

/// The section of command `path` and, after it, those of its subcommands, depth first.
fn render(path: &mut Vec<String>, out: &mut String) {
    let text = help(path);
    let title = std::iter::once("cellctl")
        .chain(path.iter().map(String::as_str))
        .collect::<Vec<_>>();
    out.push_str(&format!("\n## `{}`\n\n```text\n{}```\n", title.join(" "), text));
    for sub in subcommands(&text) {
        path.push(sub);
        render(path, out);
        path.pop();
    }
}

#[test]
fn the_cli_reference_is_the_program_s_help() {
    let mut page = String::from(
        "# `cellctl` command-line reference\n\n\
         Every command's `--help`, as `cellctl` prints it (generated: `CELLCTL_BLESS=1 cargo test -p cellctl --test \
         cli_reference` rewrites this page, and the test fails when it is stale). The README's CLI table gives the \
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
             CELLCTL_BLESS=1 cargo test -p cellctl --test cli_reference",
            line + 1
        );
    }
}
