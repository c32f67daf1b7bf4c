//! The subcommands as `adcs-mc --help` lists them (the CLI's one definition): each is in
//! the shell completions, in the man page, and in the command tables of docs/usage.md and
//! the README.

use std::process::Command;

fn adcs(args: &[&str]) -> (Option<i32>, String, String) {
    let o = Command::new(env!("CARGO_BIN_EXE_adcs-mc"))
        .args(args)
        .output()
        .expect("spawn adcs-mc");
    (
        o.status.code(),
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

/// The subcommands of `adcs-mc --help` (its "Commands:" list), without clap's `help`.
fn subcommands() -> Vec<String> {
    let (code, help, err) = adcs(&["--help"]);
    assert_eq!(code, Some(0), "{err}");
    let list = help
        .split("Commands:\n")
        .nth(1)
        .expect("a Commands: section");
    let names: Vec<String> = list
        .lines()
        .take_while(|l| !l.trim().is_empty())
        .filter(|l| l.starts_with("  ") && !l.starts_with("    "))
        .filter_map(|l| l.split_whitespace().next().map(str::to_string))
        .filter(|n| n != "help")
        .collect();
    // A parse that found nothing would let every check below pass.
    for known in ["run", "status", "completions", "man"] {
        assert!(names.iter().any(|n| n == known), "{known} in {names:?}");
    }
    names
}

fn doc(path: &str) -> String {
    let p = format!("{}/{path}", env!("CARGO_MANIFEST_DIR"));
    std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{p}: {e}"))
}

#[test]
fn bash_completions_complete_every_subcommand() {
    let (code, bash, err) = adcs(&["completions", "bash"]);
    assert_eq!(code, Some(0), "{err}");
    assert!(bash.contains("complete -F"), "a bash completion script");
    for name in subcommands() {
        // The case that completes after `adcs-mc NAME`.
        assert!(
            bash.contains(&format!("adcs__mc,{name})")),
            "`{name}` missing from the bash completions"
        );
    }
    for shell in ["zsh", "fish", "elvish", "powershell"] {
        let (code, out, err) = adcs(&["completions", shell]);
        assert_eq!(code, Some(0), "{shell}: {err}");
        assert!(out.contains("status"), "{shell}: names the subcommands");
    }
    let (code, _, err) = adcs(&["completions", "tcsh"]);
    assert_eq!(code, Some(2), "an unknown shell is bad input");
    assert!(err.contains("tcsh") && err.contains("bash"), "{err}");
}

#[test]
fn the_man_page_is_roff_naming_every_subcommand() {
    let (code, page, err) = adcs(&["man"]);
    assert_eq!(code, Some(0), "{err}");
    assert!(page.contains(".TH adcs-mc 1"), "a man page title:\n{page}");
    for name in subcommands() {
        // The SUBCOMMANDS section names each as its own page, roff escaping the hyphens.
        assert!(
            page.contains(&format!("adcs\\-mc\\-{name}(1)")),
            "`{name}` missing from the man page"
        );
    }
    let (code, run, err) = adcs(&["man", "run"]);
    assert_eq!(code, Some(0), "{err}");
    assert!(run.contains(".TH adcs-mc-run 1"), "{run}");
    assert!(
        run.contains("progress\\-every"),
        "every option of run: {run}"
    );
    let (code, _, err) = adcs(&["man", "nope"]);
    assert_eq!(code, Some(2));
    assert!(err.contains("nope") && err.contains("status"), "{err}");
}

#[test]
fn the_command_tables_list_every_subcommand() {
    for path in ["docs/usage.md", "README.md"] {
        let text = doc(path);
        for name in subcommands() {
            assert!(
                text.lines()
                    .any(|l| l.starts_with(&format!("| `adcs-mc {name}"))),
                "{path}: no command-table row for `adcs-mc {name}`"
            );
        }
    }
}
