//! The `streamform` command-line conventions: `--help` and `COMMAND --help` on stdout with exit
//! code 0, describing every argument and the JSON read and printed; `--version`; usage errors as
//! one line on stderr ("streamform: ...") with exit code 2. None of these needs a mesh.

use std::process::{Command, Output};
use std::time::{Duration, Instant};

const COMMANDS: [&str; 9] = [
    "info", "convert", "demo", "bench", "param", "edit", "replay", "fig5", "fig8",
];

fn streamform(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_streamform"))
        .args(args)
        .current_dir(std::env::temp_dir())
        .output()
        .expect("runs")
}

/// Exit code 0, the text on stdout, nothing on stderr; returns stdout.
fn shows(args: &[&str]) -> String {
    let out = streamform(args);
    let (stdout, stderr) = (
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr),
    );
    assert_eq!(out.status.code(), Some(0), "{args:?}: stderr {stderr}");
    assert!(stderr.is_empty(), "{args:?}: stderr {stderr}");
    stdout
}

/// Exit code 2, nothing on stdout, exactly one line on stderr starting "streamform: "; returns it.
fn refused(args: &[&str]) -> String {
    let out = streamform(args);
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert_eq!(out.status.code(), Some(2), "{args:?}: stderr {err}");
    assert!(out.stdout.is_empty(), "{args:?}: stdout on a usage error");
    assert_eq!(err.lines().count(), 1, "{args:?}: one line: {err}");
    assert!(err.ends_with('\n'), "{args:?}: {err}");
    assert!(err.starts_with("streamform: "), "{args:?}: {err}");
    assert!(!err.contains("panicked"), "{args:?}: {err}");
    err
}

fn contains_all(text: &str, want: &[&str], what: &str) {
    for w in want {
        assert!(text.contains(w), "{what} lacks {w:?}:\n{text}");
    }
}

#[test]
fn help_lists_every_command_and_the_conventions() {
    for flag in ["--help", "-h"] {
        let text = shows(&[flag]);
        assert!(text.contains("Usage: streamform <COMMAND>"), "{text}");
        for c in COMMANDS {
            assert!(
                text.lines().any(|l| l.trim_start().starts_with(c)),
                "{flag} lacks the command {c}:\n{text}"
            );
        }
        contains_all(&text, &["--help", "--version"], flag);
    }
    let long = shows(&["--help"]);
    contains_all(
        &long,
        &[
            "one JSON object on stdout",
            "exit code 2",
            "crates/editor/src/session.rs",
            "docs/cli.md",
        ],
        "--help",
    );
    // `help` is the same text.
    assert_eq!(shows(&["help"]), long);
}

#[test]
fn param_help_describes_every_argument_and_the_json() {
    let text = shows(&["param", "--help"]);
    contains_all(
        &text,
        &[
            "Usage: streamform param",
            "<MESH>",
            "--strokes <STROKES.json>",
            "--no-scale",
            "--out <OUT.obj|OUT.glb>",
            // What it reads ...
            "\"region\"",
            "\"strokes\"",
            "\"family\"",
            "\"points\"",
            "crates/editor/src/session.rs",
            // ... and what it prints.
            "\"region_triangles\"",
            "\"stroke_residual\"",
            "\"timings_ms\"",
            "\"angle_error_deg\"",
        ],
        "param --help",
    );
    assert!(!text.contains("--no-refine"), "param has no --no-refine");
    assert_eq!(shows(&["help", "param"]), text);
    // -h: the summary, still every argument.
    let short = shows(&["param", "-h"]);
    contains_all(&short, &["--strokes", "--no-scale", "--out"], "param -h");
}

#[test]
fn edit_and_replay_help_describe_their_arguments() {
    let edit = shows(&["edit", "--help"]);
    contains_all(
        &edit,
        &[
            "--session <SESSION.json>",
            "--no-scale",
            "--no-refine",
            "--out",
            "\"features\"",
            "\"across\"",
            "\"displaced_vertices\"",
            "\"max_displacement\"",
        ],
        "edit --help",
    );
    let replay = shows(&["replay", "--help"]);
    contains_all(
        &replay,
        &[
            "<SESSION.json>",
            "--mesh <MESH>",
            "--out <OUT.glb|OUT.obj|OUT.stl>",
            "\"mesh_hash\"",
            "\"wrote\"",
        ],
        "replay --help",
    );
}

#[test]
fn every_command_has_help_saying_what_it_prints() {
    for c in COMMANDS {
        let text = shows(&[c, "--help"]);
        assert!(
            text.contains(&format!("Usage: streamform {c}")),
            "{c}:\n{text}"
        );
        assert!(
            text.contains("Prints"),
            "{c} --help says what it prints:\n{text}"
        );
        shows(&[c, "-h"]);
    }
}

#[test]
fn bench_help_does_not_run_the_bench_or_open_a_file() {
    let t0 = Instant::now();
    let out = streamform(&["bench", "--help"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{err}");
    assert!(!err.contains("cannot read"), "{err}");
    assert!(err.is_empty(), "{err}");
    let text = String::from_utf8_lossy(&out.stdout);
    contains_all(
        &text,
        &[
            "Usage: streamform bench [OPTIONS] [MESH]",
            "--patches",
            "\"bench\": \"load\"",
            "\"bench\": \"design\"",
        ],
        "bench --help",
    );
    // The benchmarks take minutes; the help comes at once.
    assert!(t0.elapsed() < Duration::from_secs(10), "{:?}", t0.elapsed());
}

#[test]
fn version_prints_the_version() {
    let want = format!("streamform {}\n", env!("CARGO_PKG_VERSION"));
    assert_eq!(shows(&["--version"]), want);
    assert_eq!(shows(&["-V"]), want);
}

#[test]
fn unknown_flags_are_one_line_with_exit_code_2() {
    let err = refused(&["--frobnicate"]);
    assert!(err.contains("'--frobnicate'"), "{err}");
    let err = refused(&["param", "m.obj", "--strokes", "s.json", "--frobnicate"]);
    assert!(err.contains("'--frobnicate'"), "{err}");
    assert!(err.contains("streamform param --help"), "{err}");
    // A near miss names the right flag.
    let err = refused(&["param", "m.obj", "--strokez", "s.json"]);
    assert!(err.contains("--strokes"), "{err}");
    // --no-refine belongs to edit only.
    let err = refused(&["param", "m.obj", "--strokes", "s.json", "--no-refine"]);
    assert!(err.contains("--no-refine"), "{err}");
    refused(&["info", "--bogus", "m.obj"]);
    refused(&["bench", "-x"]);
}

#[test]
fn missing_or_extra_arguments_are_one_line_with_exit_code_2() {
    let err = refused(&[]);
    assert!(err.contains("missing command"), "{err}");
    let err = refused(&["frobnicate"]);
    assert!(err.contains("'frobnicate'"), "{err}");
    let err = refused(&["param", "m.obj"]);
    assert!(err.contains("--strokes"), "{err}");
    let err = refused(&["param"]);
    contains_all(&err, &["--strokes", "<MESH>"], "param");
    let err = refused(&["edit", "m.obj"]);
    assert!(err.contains("--session"), "{err}");
    let err = refused(&["edit", "m.obj", "--session"]);
    assert!(err.contains("--session"), "{err}");
    let err = refused(&["replay", "s.json"]);
    assert!(err.contains("--out"), "{err}");
    let err = refused(&["info"]);
    assert!(err.contains("<MESH>"), "{err}");
    refused(&["convert", "in.obj"]);
    refused(&["demo"]);
    refused(&["fig5"]);
    refused(&["fig8", "a.png", "b.png"]);
    refused(&["bench", "a.ply", "b.ply"]);
    refused(&["help", "frobnicate"]);
}

#[test]
fn repeated_options_keep_the_last_as_before() {
    // The hand-written parser took the last of a repeated option; clap does too here, so the
    // run gets as far as reading the (missing) mesh.
    let err = refused(&[
        "param",
        "/no/such/mesh.obj",
        "--strokes",
        "a.json",
        "--strokes",
        "b.json",
        "--no-scale",
        "--no-scale",
    ]);
    assert!(err.contains("cannot read /no/such/mesh.obj"), "{err}");
}

#[cfg(unix)]
#[test]
fn arguments_that_are_not_utf8_are_a_usage_error() {
    use std::os::unix::ffi::OsStrExt;
    let out = Command::new(env!("CARGO_BIN_EXE_streamform"))
        .arg("info")
        .arg(std::ffi::OsStr::from_bytes(b"m\xff.obj"))
        .output()
        .expect("runs");
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(
        err.starts_with("streamform: ") && !err.contains("panicked"),
        "{err}"
    );
}
