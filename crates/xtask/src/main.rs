//! Build, serve, test and bench automation for Streamform.
//!
//! ```text
//! cargo xtask serve [--port N]   build everything and serve the modeler at http://127.0.0.1:8080
//! cargo xtask test               install what is missing, then run every check and test
//! cargo xtask build              build the static site into target/site
//! cargo xtask bench              native and in-browser (wasm) benchmarks, printed as JSON lines
//!                                and written to docs/benchmarks.md (outputs kept in target/bench)
//! cargo xtask bench --report     docs/benchmarks.md again from the outputs kept by the last run
//! cargo xtask screenshots        draw the README's pictures (docs/img) anew
//! cargo xtask setup              only install what is missing
//! cargo xtask fuzz [--secs N]    build the fuzz targets (stable rustc) and fuzz each N s (15)
//!                  [--long] [--report FILE] [TARGET...]   (--long: 10^7 runs or 6 min each)
//! ```
//! Every install step checks first and skips what is already there at the right version.

use std::io::{BufRead, BufReader, Read, Write};
use std::net::{TcpListener, TcpStream};
use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode};

mod fuzz;
mod report;

/// Must match the `wasm-bindgen` pin in the workspace Cargo.toml.
const WASM_BINDGEN_VERSION: &str = "0.2.130";
const WASM_PACK_VERSION: &str = "0.15.1";
const WASM: &str = "wasm32-unknown-unknown";

type Result<T = ()> = std::result::Result<T, String>;

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let a: Vec<&str> = args.iter().map(String::as_str).collect();
    let result = match a.as_slice() {
        ["setup"] => setup(),
        ["build"] => setup().and_then(|_| build_site()),
        ["serve"] => setup().and_then(|_| build_site()).and_then(|_| serve(8080)),
        ["serve", "--port", p] => match p.parse() {
            Ok(port) => setup().and_then(|_| build_site()).and_then(|_| serve(port)),
            Err(_) => Err(format!("bad port '{p}'")),
        },
        ["test"] => setup().and_then(|_| test()),
        ["bench"] => setup().and_then(|_| bench(false)),
        ["bench", "--report"] => bench(true),
        ["screenshots"] => setup().and_then(|_| screenshots()),
        ["fuzz", rest @ ..] => fuzz::fuzz_command(rest),
        _ => {
            Err("usage: cargo xtask setup | build | serve [--port N] | test | bench [--report] | screenshots | fuzz".into())
        }
    };
    step_times();
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("xtask: {e}");
            ExitCode::FAILURE
        }
    }
}

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .canonicalize()
        .unwrap_or_else(|_| PathBuf::from("."))
}

/// The steps of this run and when each began, for [`step_times`].
static STEPS: std::sync::Mutex<Vec<(String, std::time::Instant)>> =
    std::sync::Mutex::new(Vec::new());

fn step(what: &str) {
    if let Ok(mut s) = STEPS.lock() {
        s.push((what.to_string(), std::time::Instant::now()));
    }
    println!("\n==> {what}");
    let _ = std::io::stdout().flush();
}

/// Prints how long each step of this run took (until the next began, the last until now).
fn step_times() {
    let Ok(steps) = STEPS.lock() else { return };
    if steps.len() < 2 {
        return;
    }
    let end = std::time::Instant::now();
    println!("\n==> time per step");
    for (k, (what, start)) in steps.iter().enumerate() {
        let until = steps.get(k + 1).map_or(end, |s| s.1);
        println!("    {:>7.1} s  {what}", (until - *start).as_secs_f64());
    }
    let total = end - steps[0].1;
    println!("    {:>7.1} s  in all", total.as_secs_f64());
}

/// Runs a command in the repository root, failing on a non-zero exit.
fn run(cmd: &str, args: &[&str]) -> Result {
    run_env(cmd, args, &[])
}

fn run_env(cmd: &str, args: &[&str], env: &[(&str, &str)]) -> Result {
    println!("    $ {cmd} {}", args.join(" "));
    let status = Command::new(cmd)
        .args(args)
        .envs(env.iter().copied())
        .current_dir(root())
        .status()
        .map_err(|e| format!("cannot run {cmd}: {e}"))?;
    if status.success() {
        Ok(())
    } else {
        Err(format!("`{cmd} {}` failed ({status})", args.join(" ")))
    }
}

fn output(cmd: &str, args: &[&str]) -> Option<String> {
    let out = Command::new(cmd)
        .args(args)
        .current_dir(root())
        .output()
        .ok()?;
    out.status
        .success()
        .then(|| String::from_utf8_lossy(&out.stdout).into_owned())
}

fn is_root() -> bool {
    output("id", &["-u"]).is_some_and(|s| s.trim() == "0")
}

/// Installs what a fresh machine lacks; skips what is present.
fn setup() -> Result {
    step("checking tools (installing only what is missing)");
    let targets = output("rustup", &["target", "list", "--installed"]).unwrap_or_default();
    if targets.lines().any(|l| l.trim() == WASM) {
        println!("    wasm32 target: present");
    } else {
        run("rustup", &["target", "add", WASM])?;
    }
    let components = output("rustup", &["component", "list", "--installed"]).unwrap_or_default();
    for c in ["rustfmt", "clippy"] {
        if components.lines().any(|l| l.starts_with(c)) {
            println!("    {c}: present");
        } else {
            run("rustup", &["component", "add", c])?;
        }
    }
    // wasm-bindgen-cli without --locked: a locked dependency version is missing from the mirror.
    ensure_cargo_tool(
        "wasm-bindgen",
        "wasm-bindgen-cli",
        WASM_BINDGEN_VERSION,
        false,
    )?;
    ensure_cargo_tool("wasm-pack", "wasm-pack", WASM_PACK_VERSION, true)?;
    if Path::new("/usr/bin/chromium").exists() && Path::new("/usr/bin/chromedriver").exists() {
        println!("    chromium + chromedriver: present");
    } else {
        let sudo = if is_root() { vec![] } else { vec!["sudo"] };
        let apt = |args: &[&str]| {
            let mut full: Vec<&str> = sudo.clone();
            full.push("apt-get");
            full.extend_from_slice(args);
            run_env(
                full[0],
                &full[1..],
                &[("DEBIAN_FRONTEND", "noninteractive")],
            )
        };
        apt(&["update", "-qq"])?;
        apt(&["install", "-y", "-qq", "chromium", "chromium-driver"])?;
    }
    let root = root();
    let stamp = root.join("node_modules/.package-lock.json");
    let lock = root.join("package-lock.json");
    let fresh = match (std::fs::metadata(&stamp), std::fs::metadata(&lock)) {
        (Ok(s), Ok(l)) => s.modified().ok() >= l.modified().ok(),
        _ => false,
    };
    if fresh {
        println!("    npm packages: present");
    } else {
        run("npm", &["ci", "--no-audit", "--no-fund"])?;
    }
    Ok(())
}

/// Installs `krate` at `version` with cargo unless `bin --version` already reports it.
fn ensure_cargo_tool(bin: &str, krate: &str, version: &str, locked: bool) -> Result {
    if output(bin, &["--version"])
        .unwrap_or_default()
        .contains(version)
    {
        println!("    {krate} {version}: present");
        return Ok(());
    }
    let mut args = vec!["install", krate, "--version", version];
    if locked {
        args.push("--locked");
    }
    run("cargo", &args)
}

/// Release wasm build -> wasm-bindgen -> optimize when npm binaryen is there -> vite build.
fn build_site() -> Result {
    step("building the page (wasm + TypeScript shell) into target/site");
    run(
        "cargo",
        &[
            "build",
            "--release",
            "-p",
            "streamform-web",
            "--target",
            WASM,
        ],
    )?;
    run(
        "wasm-bindgen",
        &[
            "--target",
            "web",
            "--out-dir",
            "web/src/pkg",
            "target/wasm32-unknown-unknown/release/streamform_web.wasm",
        ],
    )?;
    run("npm", &["run", "--silent", "build"])?;
    println!("    site: {}", root().join("target/site").display());
    Ok(())
}

fn test() -> Result {
    step("format");
    run("cargo", &["fmt", "--all", "--", "--check"])?;
    step("clippy (native, all targets)");
    run(
        "cargo",
        &[
            "clippy",
            "--workspace",
            "--exclude",
            "streamform-web",
            "--all-targets",
            "--",
            "-D",
            "warnings",
        ],
    )?;
    step("clippy (wasm32)");
    run(
        "cargo",
        &[
            "clippy",
            "--target",
            WASM,
            "-p",
            "streamform-solver",
            "-p",
            "streamform-editor",
            "-p",
            "streamform-web",
            "--all-targets",
            "--",
            "-D",
            "warnings",
        ],
    )?;
    step("solver and editor stay free of web crates");
    check_core_dependencies()?;
    step("native tests");
    // Profile `ci-test` (Cargo.toml): release optimization without link-time optimization, which
    // every test binary would otherwise run over all its dependencies.
    run(
        "cargo",
        &[
            "test",
            "--workspace",
            "--exclude",
            "streamform-web",
            "--profile",
            "ci-test",
        ],
    )?;
    fuzz::fuzz(&fuzz::FuzzOptions::ci())?;
    step("wasm tests in headless Chromium (wasm-pack)");
    // solver and editor code runs in the browser through this crate's handle; their own tests run
    // natively (they cannot depend on wasm-bindgen, so they have no browser test harness).
    run_env(
        "wasm-pack",
        &[
            "test",
            "--headless",
            "--chrome",
            "--chromedriver",
            "/usr/bin/chromedriver",
            "--mode",
            "no-install",
            "--release",
            "crates/web",
        ],
        &[("WASM_BINDGEN_TEST_TIMEOUT", "300")],
    )?;
    build_site()?;
    step("TypeScript typecheck");
    run("npm", &["run", "--silent", "typecheck"])?;
    step("end-to-end tests (Playwright + Debian Chromium)");
    // The e2e tests replay sessions with the CLI the native tests built.
    let cli = root().join("target/ci-test/streamform");
    run_env(
        "node",
        &["--test", "--test-concurrency=1", "tests/e2e/"],
        &[("STREAMFORM_CLI", &cli.to_string_lossy())],
    )?;
    println!("\nall tests passed");
    Ok(())
}

/// `solver` and `editor` must not depend (even transitively) on browser or GPU crates.
fn check_core_dependencies() -> Result {
    for krate in ["streamform-solver", "streamform-editor"] {
        for target in [None, Some(WASM)] {
            let mut args = vec![
                "tree", "-p", krate, "-e", "normal", "--prefix", "none", "--format", "{p}",
            ];
            if let Some(t) = target {
                args.extend(["--target", t]);
            }
            let tree =
                output("cargo", &args).ok_or_else(|| format!("cargo tree failed for {krate}"))?;
            let banned: Vec<&str> = tree
                .lines()
                .filter(|l| {
                    let name = l.split_whitespace().next().unwrap_or("");
                    matches!(
                        name,
                        "wasm-bindgen" | "web-sys" | "js-sys" | "wgpu" | "wgpu-core" | "wgpu-hal"
                    )
                })
                .collect();
            if !banned.is_empty() {
                return Err(format!("{krate} depends on {}", banned.join(", ")));
            }
            println!("    {krate} ({}): clean", target.unwrap_or("native"));
        }
    }
    Ok(())
}

fn bench(report_only: bool) -> Result {
    let root = root();
    // Each benchmark's output is kept (target/bench/) so that the report can be written again
    // from the last run (`cargo xtask bench --report`) without running them.
    let kept = root.join("target/bench");
    let run = |name: &str, cmd: &str, args: &[&str], env: &[(&str, &str)]| -> Result<String> {
        let file = kept.join(format!("{name}.jsonl"));
        if report_only {
            return std::fs::read_to_string(&file)
                .map_err(|e| format!("{}: {e} (run `cargo xtask bench` first)", file.display()));
        }
        let out = report::run_capture(&root, cmd, args, env)?;
        std::fs::create_dir_all(&kept).map_err(|e| format!("{}: {e}", kept.display()))?;
        std::fs::write(&file, &out).map_err(|e| format!("{}: {e}", file.display()))?;
        Ok(out)
    };
    step("native benchmarks (streamform bench)");
    let native = run(
        "native",
        "cargo",
        &[
            "run",
            "--release",
            "-q",
            "-p",
            "streamform-cli",
            "--",
            "bench",
        ],
        &[],
    )?;
    step("native benchmarks of designs of several patches (streamform bench --patches)");
    let patches = run(
        "native-patches",
        "cargo",
        &[
            "run",
            "--release",
            "-q",
            "-p",
            "streamform-cli",
            "--",
            "bench",
            "--patches",
        ],
        &[],
    )?;
    if !report_only {
        build_site()?;
    }
    step("browser benchmarks (wasm in headless Chromium)");
    let wasm = run("wasm", "node", &["tests/bench/browser.mjs"], &[])?;
    step("frame times (headless Chromium, WebGL2 and WebGPU)");
    let gl = run("frames-gl", "node", &["tests/bench/frames.mjs"], &[])?;
    let webgpu = run(
        "frames-webgpu",
        "node",
        &["tests/bench/frames.mjs"],
        &[("STREAMFORM_E2E_BACKEND", "webgpu")],
    )?;
    report::write_benchmarks(
        &root,
        &[
            (
                "Native",
                "`streamform bench` (single thread). Design columns: `incremental_committed_ms` \
                 is the commit a designer waits for after a stroke changes (a new sparsity \
                 pattern, ordered by the region's own elimination order), \
                 `incremental_committed_amd_ms` the same commit ordered by AMD (the earlier \
                 method); `first_design_ms` / `first_design_amd_ms` a new region's solver and \
                 its first committed design (what `streamform param` and opening a session do); \
                 `incremental_ms` a live preview one sample longer, `incremental_quality_ms` the \
                 quality measures the page computes after it; `preview_first_ms` the first \
                 preview on a fresh solver; `timings_ms.*` a re-solve of the same strokes by \
                 stage.",
                native,
            ),
            (
                "Native, designs of several patches",
                "`streamform bench --patches`: three patches on the demo bottle whose regions \
                 do not touch; an edit of the last costs what it costs on the patch alone, an \
                 edit of the first keeps the later two (`later_solves`: patches solved again).",
                patches,
            ),
            (
                "Wasm in headless Chromium",
                "`tests/bench/browser.mjs`: the same cases in the page's wasm module (the \
                 patches cases as `streamform bench --patches`).",
                wasm,
            ),
            (
                "Frame times, WebGL2",
                "`tests/bench/frames.mjs`: SwiftShader (no GPU), headless.",
                gl,
            ),
            (
                "Frame times, WebGPU",
                "`tests/bench/frames.mjs` on SwiftShader's Vulkan, headless.",
                webgpu,
            ),
        ],
    )
}

/// The README's pictures (docs/img), drawn anew by tests/screenshots.mjs.
fn screenshots() -> Result {
    build_site()?;
    step("README screenshots (headless Chromium)");
    run("node", &["tests/screenshots.mjs"])
}

/// Minimal static file server for target/site (the site is plain static files).
fn serve(port: u16) -> Result {
    let site = root().join("target/site");
    let listener = TcpListener::bind(("127.0.0.1", port))
        .map_err(|e| format!("cannot listen on port {port}: {e}"))?;
    println!("\nStreamform is served at http://127.0.0.1:{port}/  (Ctrl+C to stop)");
    for stream in listener.incoming().flatten() {
        let site = site.clone();
        std::thread::spawn(move || {
            let _ = respond(stream, &site);
        });
    }
    Ok(())
}

fn respond(mut stream: TcpStream, site: &Path) -> std::io::Result<()> {
    let mut line = String::new();
    BufReader::new(stream.try_clone()?).read_line(&mut line)?;
    let path = line.split_whitespace().nth(1).unwrap_or("/");
    let path = path.split(['?', '#']).next().unwrap_or("/");
    let rel = path.trim_start_matches('/');
    let mut file = site.to_path_buf();
    for part in rel.split('/') {
        if part.is_empty() || part == "." || part == ".." {
            continue;
        }
        file.push(part);
    }
    if file.is_dir() {
        file.push("index.html");
    }
    let (status, body, kind) = match std::fs::File::open(&file) {
        Ok(mut f) => {
            let mut body = Vec::new();
            f.read_to_end(&mut body)?;
            let kind = match file.extension().and_then(|e| e.to_str()) {
                Some("html") => "text/html; charset=utf-8",
                Some("js") => "text/javascript",
                Some("css") => "text/css",
                Some("wasm") => "application/wasm",
                Some("json") => "application/json",
                _ => "application/octet-stream",
            };
            ("200 OK", body, kind)
        }
        Err(_) => ("404 Not Found", b"not found".to_vec(), "text/plain"),
    };
    write!(stream, "HTTP/1.1 {status}\r\nContent-Type: {kind}\r\nContent-Length: {}\r\nConnection: close\r\n\r\n", body.len())?;
    stream.write_all(&body)
}
