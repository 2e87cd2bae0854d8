//! `cargo xtask fuzz` and the fuzzing step of `cargo xtask test`: libFuzzer targets in `fuzz/`
//! built with stable rustc and run from their committed corpora.

use super::*;

/// The fuzz targets in `fuzz/` (each a reader of untrusted bytes; see docs/testing.md, "Fuzzing").
const FUZZ_TARGETS: [&str; 10] = [
    "obj", "ply", "stl", "off", "gltf", "glb", "session", "history", "pack", "link",
];
/// An input that takes longer than this (seconds) is a failure (a hang).
const FUZZ_TIMEOUT_S: u64 = 10;
/// A fuzzing process that grows past this (MB) is a failure (a blow-up).
const FUZZ_RSS_MB: u64 = 2048;
/// Seconds per target in `cargo xtask test`.
const FUZZ_CI_SECS: u64 = 15;
/// `--long`: stop a target at this many executions, or after this many seconds.
const FUZZ_LONG_RUNS: u64 = 10_000_000;
const FUZZ_LONG_SECS: u64 = 360;
/// SanitizerCoverage through stable rustc flags (what cargo-fuzz passes, without its `-Z` ones):
/// edge coverage as inline 8-bit counters with their PC table, and compare tracing for libFuzzer's
/// value profile and dictionary.
const FUZZ_RUSTFLAGS: &str = "--cfg fuzzing -Cpasses=sancov-module \
    -Cllvm-args=-sanitizer-coverage-level=4 -Cllvm-args=-sanitizer-coverage-inline-8bit-counters \
    -Cllvm-args=-sanitizer-coverage-pc-table -Cllvm-args=-sanitizer-coverage-trace-compares";

/// What to fuzz and for how long.
#[derive(Debug, Clone)]
pub(crate) struct FuzzOptions {
    /// The command line, for the report.
    command: String,
    secs: u64,
    runs: Option<u64>,
    report: Option<PathBuf>,
    targets: Vec<String>,
}

/// One target's run, read off libFuzzer's output.
#[derive(Debug, Default, Clone)]
struct FuzzStats {
    target: String,
    wall_s: f64,
    execs: u64,
    execs_per_s: u64,
    cov_start: u64,
    cov_end: u64,
    ft_start: u64,
    ft_end: u64,
    corpus: u64,
    peak_rss_mb: u64,
    /// Inputs kept in `fuzz/regressions/<target>/`, replayed first.
    regressions: usize,
    /// The machine's 1-minute load average as the run ended (other work slows the fuzzer).
    load: String,
    /// Why the run failed (a crash, a hang, a blow-up, an exit), with its artifact.
    failure: Option<String>,
}

impl FuzzOptions {
    /// `cargo xtask test`'s run: every target for [`FUZZ_CI_SECS`].
    pub(crate) fn ci() -> Self {
        FuzzOptions {
            command: "cargo xtask test".into(),
            secs: FUZZ_CI_SECS,
            runs: None,
            report: None,
            targets: Vec::new(),
        }
    }
}

/// `cargo xtask fuzz [--secs N] [--runs N] [--long] [--report FILE] [TARGET...]`.
pub(crate) fn fuzz_command(args: &[&str]) -> Result {
    let mut o = FuzzOptions {
        command: format!("cargo xtask fuzz {}", args.join(" "))
            .trim_end()
            .to_string(),
        ..FuzzOptions::ci()
    };
    let number = |v: Option<&&str>, what: &str| -> Result<u64> {
        v.and_then(|s| s.parse().ok())
            .ok_or_else(|| format!("{what} needs a whole number"))
    };
    let mut it = args.iter();
    while let Some(&a) = it.next() {
        match a {
            "--secs" => o.secs = number(it.next(), "--secs")?,
            "--runs" => o.runs = Some(number(it.next(), "--runs")?),
            "--long" => {
                o.secs = FUZZ_LONG_SECS;
                o.runs = Some(FUZZ_LONG_RUNS);
            }
            "--report" => {
                let p = it.next().ok_or("--report needs a file")?;
                o.report = Some(root().join(p));
            }
            t if FUZZ_TARGETS.contains(&t) => o.targets.push(t.to_string()),
            _ => {
                return Err(format!(
                    "usage: cargo xtask fuzz [--secs N] [--runs N] [--long] [--report FILE] \
                     [{}]",
                    FUZZ_TARGETS.join(" | ")
                ))
            }
        }
    }
    fuzz(&o)
}

/// Builds the fuzz targets with coverage instrumentation, replays `fuzz/regressions/<target>/`,
/// then fuzzes each target in turn from its committed corpus (`fuzz/corpus/<target>/`; what the
/// run adds goes to `fuzz/target/corpus/<target>/`, crashes to `fuzz/artifacts/<target>/`).
/// Fails when any target crashes, hangs or blows up.
pub(crate) fn fuzz(o: &FuzzOptions) -> Result {
    let bins = fuzz_build()?;
    step("fuzzing (regression inputs, then each target from its corpus)");
    let targets: Vec<&str> = if o.targets.is_empty() {
        FUZZ_TARGETS.to_vec()
    } else {
        o.targets.iter().map(String::as_str).collect()
    };
    let mut all = Vec::new();
    for t in targets {
        let s = fuzz_target(&bins, t, o)?;
        println!(
            "    {t}: {} execs in {:.0} s ({} exec/s), cov {} -> {}, ft {} -> {}, corpus {}, \
             {} regression input(s){}",
            s.execs,
            s.wall_s,
            s.execs_per_s,
            s.cov_start,
            s.cov_end,
            s.ft_start,
            s.ft_end,
            s.corpus,
            s.regressions,
            s.failure
                .as_ref()
                .map(|f| format!(" -- FAILED: {f}"))
                .unwrap_or_default()
        );
        all.push(s);
    }
    if let Some(path) = &o.report {
        fuzz_report(path, &all, o)?;
        println!("    report: {}", path.display());
    }
    let failed: Vec<String> = all
        .iter()
        .filter_map(|s| s.failure.as_ref().map(|f| format!("{}: {f}", s.target)))
        .collect();
    if failed.is_empty() {
        Ok(())
    } else {
        Err(format!("fuzzing failed:\n  {}", failed.join("\n  ")))
    }
}

/// `cargo build` of `fuzz/` for the host with [`FUZZ_RUSTFLAGS`] (an explicit `--target`, so build
/// scripts and proc macros are not instrumented); returns the folder of the binaries.
fn fuzz_build() -> Result<PathBuf> {
    step("building the fuzz targets (libFuzzer, SanitizerCoverage on stable rustc)");
    let host = output("rustc", &["-vV"])
        .and_then(|v| {
            v.lines()
                .find_map(|l| l.strip_prefix("host: ").map(|h| h.trim().to_string()))
        })
        .ok_or("cannot read the host triple from `rustc -vV`")?;
    let args = [
        "build",
        "--release",
        "--manifest-path",
        "fuzz/Cargo.toml",
        "--target",
        &host,
        "--target-dir",
        "fuzz/target",
        "--bins",
    ];
    println!(
        "    $ RUSTFLAGS=\"{FUZZ_RUSTFLAGS}\" cargo {}",
        args.join(" ")
    );
    let status = Command::new("cargo")
        .args(args)
        .env("RUSTFLAGS", FUZZ_RUSTFLAGS)
        .env_remove("CARGO_ENCODED_RUSTFLAGS")
        .env_remove("CARGO_BUILD_RUSTFLAGS")
        .current_dir(root())
        .status()
        .map_err(|e| format!("cannot run cargo: {e}"))?;
    if !status.success() {
        return Err(format!("building the fuzz targets failed ({status})"));
    }
    Ok(root().join("fuzz/target").join(host).join("release"))
}

/// Replays a target's regression inputs, then fuzzes it; a crash is a [`FuzzStats::failure`],
/// not being able to run it is an error.
fn fuzz_target(bins: &Path, target: &str, o: &FuzzOptions) -> Result<FuzzStats> {
    step(&format!("fuzzing {target}"));
    let root = root();
    let bin = bins.join(target);
    let logs = root.join("fuzz/target/logs");
    let grown = root.join("fuzz/target/corpus").join(target);
    let artifacts = root.join("fuzz/artifacts").join(target);
    // Each run starts from the committed corpus alone, so runs are comparable.
    let _ = std::fs::remove_dir_all(&grown);
    for d in [&logs, &grown, &artifacts] {
        std::fs::create_dir_all(d).map_err(|e| format!("cannot create {}: {e}", d.display()))?;
    }
    let mut stats = FuzzStats {
        target: target.to_string(),
        ..FuzzStats::default()
    };
    let limits = [
        format!("-rss_limit_mb={FUZZ_RSS_MB}"),
        format!("-timeout={FUZZ_TIMEOUT_S}"),
        format!("-artifact_prefix={}/", artifacts.display()),
    ];
    // Regression inputs: each run once (libFuzzer runs files given as arguments).
    let mut kept: Vec<String> = std::fs::read_dir(root.join("fuzz/regressions").join(target))
        .map(|d| {
            d.flatten()
                .map(|e| e.path())
                .filter(|p| p.is_file())
                .map(|p| p.display().to_string())
                .collect()
        })
        .unwrap_or_default();
    kept.sort();
    stats.regressions = kept.len();
    if !kept.is_empty() {
        let log = logs.join(format!("{target}-regressions.log"));
        let mut args: Vec<String> = limits.to_vec();
        args.extend(kept);
        if let Some(why) = fuzz_exec(&bin, &args, &log, 60 + 2 * FUZZ_TIMEOUT_S)? {
            stats.failure = Some(format!("a regression input fails again: {why}"));
            return Ok(stats);
        }
    }
    let log = logs.join(format!("{target}.log"));
    let mut args: Vec<String> = vec![
        grown.display().to_string(),
        root.join("fuzz/corpus").join(target).display().to_string(),
        format!("-max_total_time={}", o.secs),
        "-print_final_stats=1".into(),
    ];
    args.extend(limits);
    if let Some(n) = o.runs {
        args.push(format!("-runs={n}"));
    }
    let start = std::time::Instant::now();
    stats.failure = fuzz_exec(&bin, &args, &log, o.secs + 60 + 2 * FUZZ_TIMEOUT_S)?;
    stats.wall_s = start.elapsed().as_secs_f64();
    stats.load = std::fs::read_to_string("/proc/loadavg")
        .ok()
        .and_then(|l| l.split_whitespace().next().map(str::to_string))
        .unwrap_or_else(|| "?".into());
    let text = std::fs::read_to_string(&log).unwrap_or_default();
    fuzz_parse(&text, &mut stats);
    Ok(stats)
}

/// Runs a fuzz binary with its output in `log`, killing it after `wall_s`; returns why it failed
/// (with the output's end printed), or `None` when it exited cleanly.
fn fuzz_exec(bin: &Path, args: &[String], log: &Path, wall_s: u64) -> Result<Option<String>> {
    println!(
        "    $ {} {} 2> {}",
        bin.display(),
        args.join(" "),
        log.display()
    );
    let file =
        std::fs::File::create(log).map_err(|e| format!("cannot write {}: {e}", log.display()))?;
    let err = file.try_clone().map_err(|e| e.to_string())?;
    let mut child = Command::new(bin)
        .args(args)
        .env("RUST_BACKTRACE", "1")
        .stdout(file)
        .stderr(err)
        .current_dir(root())
        .spawn()
        .map_err(|e| format!("cannot run {}: {e}", bin.display()))?;
    let start = std::time::Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().map_err(|e| e.to_string())? {
            break Some(s);
        }
        if start.elapsed().as_secs() > wall_s {
            let _ = child.kill();
            let _ = child.wait();
            break None;
        }
        std::thread::sleep(std::time::Duration::from_millis(200));
    };
    if status.is_some_and(|s| s.success()) {
        return Ok(None);
    }
    let text = std::fs::read_to_string(log).unwrap_or_default();
    let lines: Vec<&str> = text.lines().collect();
    // From the panic (its message and backtrace) when there is one, else the end of the log.
    let panic = lines.iter().position(|l| l.contains(" panicked at "));
    let from = panic.unwrap_or(lines.len().saturating_sub(60));
    println!("    --- {} from line {} ---", log.display(), from + 1);
    for l in lines.iter().skip(from).take(150) {
        println!("    {l}");
    }
    let artifact = lines
        .iter()
        .rev()
        .find_map(|l| l.split("Test unit written to ").nth(1))
        .map(|a| format!(" (input: {})", a.trim()))
        .unwrap_or_default();
    let mut kind = lines
        .iter()
        .find_map(|l| l.split("ERROR: libFuzzer: ").nth(1))
        .unwrap_or("crash")
        .trim()
        .to_string();
    if text.contains("libFuzzer: run interrupted") {
        kind = "stopped by a signal from outside (not a find)".into();
    }
    if let Some(i) = panic {
        let at = lines[i].split(" panicked at ").nth(1).unwrap_or("");
        let message = lines.get(i + 1).unwrap_or(&"");
        kind = format!("panic at {} ({message})", at.trim_end_matches(':'));
    }
    Ok(Some(match status {
        None => format!("killed after {wall_s} s of wall time{artifact}"),
        Some(s) => format!("{kind}, {s}{artifact}"),
    }))
}

/// Reads coverage, executions and memory off libFuzzer's log (`INITED`/`DONE` lines and
/// `-print_final_stats`).
fn fuzz_parse(text: &str, s: &mut FuzzStats) {
    let field = |line: &str, key: &str| -> Option<u64> {
        let rest = line.split(key).nth(1)?;
        let num: String = rest
            .trim_start()
            .chars()
            .take_while(char::is_ascii_digit)
            .collect();
        num.parse().ok()
    };
    for line in text.lines() {
        if line.contains("INITED") {
            s.cov_start = field(line, "cov:").unwrap_or(0);
            s.ft_start = field(line, "ft:").unwrap_or(0);
        }
        // The latest status line: DONE at the end, or the last one before a crash.
        if line.starts_with('#') && line.contains("cov:") {
            s.cov_end = field(line, "cov:").unwrap_or(s.cov_end);
            s.ft_end = field(line, "ft:").unwrap_or(s.ft_end);
            s.corpus = field(line, "corp:").unwrap_or(s.corpus);
        }
        let stat = |k: &str| line.strip_prefix(k).and_then(|v| v.trim().parse().ok());
        if let Some(v) = stat("stat::number_of_executed_units:") {
            s.execs = v;
        }
        if let Some(v) = stat("stat::average_exec_per_sec:") {
            s.execs_per_s = v;
        }
        if let Some(v) = stat("stat::peak_rss_mb:") {
            s.peak_rss_mb = v;
        }
    }
    if s.execs == 0 {
        // No final stats (a crash): the last status line's count.
        s.execs = text
            .lines()
            .rev()
            .filter(|l| l.contains("cov:"))
            .find_map(|l| l.strip_prefix('#')?.split_whitespace().next()?.parse().ok())
            .unwrap_or(0);
        if s.wall_s > 0.0 {
            s.execs_per_s = (s.execs as f64 / s.wall_s) as u64;
        }
    }
}

/// Replaces the "## Fuzzing" section of `path` (up to the next `## ` heading; appended when
/// missing, the file made when missing) with this run's setup and numbers.
fn fuzz_report(path: &Path, all: &[FuzzStats], o: &FuzzOptions) -> Result {
    let date = output("date", &["-u", "+%Y-%m-%d %H:%M UTC"]).unwrap_or_default();
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|c| {
            c.lines().find_map(|l| {
                l.strip_prefix("model name")
                    .map(|m| m.trim_start_matches([' ', '\t', ':']).to_string())
            })
        })
        .unwrap_or_else(|| "unknown CPU".into());
    let cores = std::thread::available_parallelism().map_or(0, |n| n.get());
    let os = output("uname", &["-srm"]).unwrap_or_default();
    let rustc = output("rustc", &["--version"]).unwrap_or_default();
    let mut t = String::new();
    t.push_str("## Fuzzing\n\n");
    t.push_str(&fuzz_wrap(
        "Coverage-guided fuzzing with libFuzzer (the `libfuzzer-sys` crate) on the stable toolchain. \
         `fuzz/` is a package of its own (excluded from the workspace). `cargo xtask fuzz` builds it \
         with LLVM's SanitizerCoverage pass through stable `-C` flags: the instrumentation \
         cargo-fuzz adds, without a sanitizer, so no `-Z` flag, no nightly and no cargo-fuzz is \
         needed:",
    ));
    t.push_str(&format!(
        "```text\nRUSTFLAGS=\"{}\" \\\n  cargo build --release --manifest-path fuzz/Cargo.toml \
         --target <host> --target-dir fuzz/target\n```\n\n",
        FUZZ_RUSTFLAGS
    ));
    t.push_str(&fuzz_wrap(
        "The explicit `--target` keeps build scripts and proc macros uninstrumented. The \
         project's crates are built with overflow checks and debug assertions, third-party crates \
         as they ship (release).",
    ));
    t.push_str(
        "| target | reads |\n|---|---|\n\
         | `obj`, `ply`, `stl`, `off`, `gltf`, `glb` | `streamform_solver::io::import_as(Format::…, bytes)`, then `TriMesh::validate` (what opening a file does) |\n\
         | `session` | `Session::parse` on any UTF-8 text; a parsed session must write JSON that parses back equal |\n\
         | `history` | JSON text -> `History::from_value` (the autosave's undo stacks); must read back equal after `to_value` |\n\
         | `pack` | `pack::Reader` on the worker's job and reply layouts and on single packed types; what decodes must re-encode to the same bytes |\n\n",
    );
    t.push_str(&fuzz_wrap(
        "Share links (`#s=` base64url(raw deflate(session JSON))) are inflated and decoded as strict \
         UTF-8 (`TextDecoder(..., {fatal: true})`) in TypeScript before `Handle::load_session` calls \
         `Session::parse`, so the Rust side of a link is exactly the `session` target's input; it has \
         no target of its own.",
    ));
    t.push_str(&fuzz_wrap(&format!(
        "`cargo xtask test` runs every target for {FUZZ_CI_SECS} s (after the native tests) from \
         its committed seeds in `fuzz/corpus/<target>/`, after replaying `fuzz/regressions/<target>/`; \
         an input slower than {FUZZ_TIMEOUT_S} s, a process above {FUZZ_RSS_MB} MB or any panic \
         fails the test. Inputs the run adds go to `fuzz/target/corpus/`, crashes to \
         `fuzz/artifacts/` (both ignored by git). Reproduce a crash with \
         `fuzz/target/<host>/release/<target> <file>`; `fuzz/regressions/README.md` says what \
         each kept input is."
    )));
    let limit = match o.runs {
        Some(n) => format!("up to {n} executions or {} s per target", o.secs),
        None => format!("{} s per target", o.secs),
    };
    t.push_str("### Latest run\n\n");
    t.push_str(&fuzz_wrap(&format!(
        "Written by `{}` on {}: {} ({cores} cores), {}, {}; \
         {limit}, one target after another, each from the committed seeds alone. `cov` counts \
         covered edges (inline 8-bit counters), `ft` libFuzzer's features, at the start (seeds \
         read) and at the end; `load` is the machine's 1-minute load average as the target's run \
         ended (the machine is shared: with a load above its {cores} cores, exec/s drops).",
        o.command,
        date.trim(),
        cpu,
        os.trim(),
        rustc.trim(),
    )));
    t.push_str(
        "| target | executions | exec/s | wall s | cov start -> end | ft start -> end | corpus | peak RSS MB | load | crashes |\n\
         |---|---:|---:|---:|---:|---:|---:|---:|---:|---|\n",
    );
    for s in all {
        t.push_str(&format!(
            "| `{}` | {} | {} | {:.0} | {} -> {} | {} -> {} | {} | {} | {} | {} |\n",
            s.target,
            s.execs,
            s.execs_per_s,
            s.wall_s,
            s.cov_start,
            s.cov_end,
            s.ft_start,
            s.ft_end,
            s.corpus,
            s.peak_rss_mb,
            s.load,
            s.failure.as_deref().unwrap_or("0"),
        ));
    }
    let old = std::fs::read_to_string(path).unwrap_or_else(|_| "# Testing\n".into());
    let mut lines = old.lines();
    let mut before = String::new();
    let mut after = String::new();
    let mut found = false;
    for l in lines.by_ref() {
        if l.trim_end() == "## Fuzzing" {
            found = true;
            break;
        }
        before.push_str(l);
        before.push('\n');
    }
    if found {
        let mut tail = false;
        for l in lines {
            tail |= l.starts_with("## ");
            if tail {
                after.push_str(l);
                after.push('\n');
            }
        }
    }
    let mut out = before.trim_end().to_string();
    out.push_str("\n\n");
    out.push_str(&t);
    if !after.is_empty() {
        out.push('\n');
        out.push_str(&after);
    }
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).map_err(|e| e.to_string())?;
    }
    std::fs::write(path, out).map_err(|e| format!("cannot write {}: {e}", path.display()))
}

/// A paragraph wrapped at 100 columns, with the blank line after it.
fn fuzz_wrap(text: &str) -> String {
    let mut out = String::new();
    let mut line = String::new();
    for word in text.split_whitespace() {
        if !line.is_empty() && line.len() + 1 + word.len() > 100 {
            out.push_str(&line);
            out.push('\n');
            line.clear();
        }
        if !line.is_empty() {
            line.push(' ');
        }
        line.push_str(word);
    }
    out.push_str(&line);
    out.push_str("\n\n");
    out
}
