//! `streamform`: the native command line tool over the same crates as the page.
//!
//! ```text
//! streamform info MESH            facts about a mesh as one JSON object
//! streamform convert IN OUT       convert between formats (OUT: .glb, .obj, .stl)
//! streamform demo OUT             write the built-in demo model
//! streamform bench [MESH]         load + streamline-design benchmarks (default: spot_loop3.ply)
//! streamform fig5 OUT.png         the paper's Fig. 5 matrix of designs on a plane, as an image
//! streamform fig8 OUT.png         a feature matrix like the paper's Fig. 8 on the demo bottle
//! streamform param MESH --strokes STROKES.json [--no-scale] [--out OUT.obj|OUT.glb]
//!                                 streamline design: one JSON report (see docs/cli.md)
//! streamform edit MESH --session SESSION.json [--no-scale] [--no-refine] [--out OUT.glb|OUT.obj|OUT.stl]
//!                                 design + flow features: one JSON report, the edited mesh
//! streamform replay SESSION.json [--mesh MESH] --out OUT.glb|OUT.obj|OUT.stl
//!                                 rebuild a session saved by the page (default: the built-in model)
//! ```
//! `streamform --help` and `streamform COMMAND --help` describe every argument and the JSON each
//! command reads and prints; `--version` prints the version (both on stdout, exit code 0).
//! Errors, clap's usage errors included: one line on stderr ("streamform: ..."), exit code 2.
//! Nothing here panics on user input. While `bench`, or `param` / `edit` / `replay` on a large
//! mesh file, runs with stderr on a terminal, a spinner with the elapsed time shows there.

mod bench;
mod fig8;
mod figure;
mod param;

use std::io::IsTerminal;
use std::path::Path;
use std::process::ExitCode;
use std::time::{Duration, Instant};

use clap::error::ErrorKind;
use clap::{Parser, Subcommand};
use indicatif::{ProgressBar, ProgressFinish, ProgressStyle};
use streamform_solver::io::{self, Format};
use streamform_solver::{demo, TriMesh};

/// Mesh files from this size on are "large": `param`, `edit` and `replay` show a spinner on a
/// terminal (about 100k triangles in OBJ, 200k in binary PLY).
const LARGE_MESH_BYTES: u64 = 4 << 20;

#[derive(Debug, Parser)]
#[command(
    name = "streamform",
    version,
    about = "Streamline design and flow features on triangle meshes (the page's crates, native).",
    long_about = None,
    after_long_help = concat!(
        "Every command prints one JSON object on stdout (bench: one per line).\n",
        "Bad input: one line on stderr (\"streamform: ...\"), exit code 2.\n",
        "Meshes: read from .obj, .ply, .stl, .off, .gltf, .glb; written as .glb, .obj, .stl.\n",
        "Strokes / session files (param, edit, replay): JSON documented at the top of\n",
        "crates/editor/src/session.rs and in docs/cli.md (the JSON each command reads and prints).\n",
        "'streamform COMMAND --help' describes each command's arguments and JSON output."
    )
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Facts about a mesh as one JSON object
    #[command(
        args_override_self = true,
        long_about = concat!(
            "Facts about a mesh as one JSON object: counts, topology and every kind of problem\n",
            "found (problems are counted, never fixed)."
        ),
        after_long_help = concat!(
            "Prints {\"name\", \"triangles\", \"vertices\", \"edges\", \"components\",\n",
            "\"boundary_loops\", \"non_manifold_edges\", \"inconsistent_edges\", \"degenerate_faces\",\n",
            "\"duplicate_faces\", \"unreferenced_vertices\", \"non_finite_vertices\",\n",
            "\"euler_characteristic\", \"genus\" (null unless one manifold, consistently oriented\n",
            "component), \"is_disc\", \"is_closed\", \"problems\": [plain-language descriptions]}."
        )
    )]
    Info {
        /// The mesh (.obj, .ply, .stl, .off, .gltf or .glb)
        #[arg(value_name = "MESH")]
        mesh: String,
    },
    /// Convert a mesh between formats (OUT: .glb, .obj or .stl)
    #[command(
        args_override_self = true,
        after_long_help = "Prints {\"wrote\": OUT, \"triangles\", \"vertices\"}."
    )]
    Convert {
        /// The mesh to read (.obj, .ply, .stl, .off, .gltf or .glb)
        #[arg(value_name = "IN")]
        input: String,
        /// The file to write; its type from the name: .glb, .obj or .stl
        #[arg(value_name = "OUT")]
        output: String,
    },
    /// Write the built-in demo model (the bottle the page opens with)
    #[command(
        args_override_self = true,
        after_long_help = "Prints {\"wrote\": OUT, \"triangles\"}."
    )]
    Demo {
        /// The file to write: .glb, .obj or .stl
        #[arg(value_name = "OUT")]
        output: String,
    },
    /// Load and streamline-design benchmarks (default mesh: ../shared/meshes/spot_loop3.ply)
    #[command(
        args_override_self = true,
        long_about = concat!(
            "Load and streamline-design benchmarks: parsing, connectivity and validation of MESH,\n",
            "then designs with 3 strokes on geodesic regions of about 7k, 20k, 100k and 370k\n",
            "triangles (with the incremental re-solve when a stroke grows by one sample), and\n",
            "feature application at 20k and 370k. Medians of several runs; takes minutes."
        ),
        after_long_help = concat!(
            "Prints one JSON object per line:\n",
            "  {\"bench\": \"load\", \"mesh\", \"triangles\", \"bytes\", \"parse_ms\", \"connectivity_ms\",\n",
            "   \"parse_plus_connectivity_ms\", \"validate_ms\"}\n",
            "  {\"bench\": \"design\", \"case\": \"7k\"|\"20k\"|\"100k\"|\"370k\", \"region_triangles\", \"strokes\",\n",
            "   \"timings_ms\": {\"strokes\", \"field\", \"scale\", \"param\", \"untangle\", \"total\"}, \"incremental_ms\",\n",
            "   \"incremental_quality_ms\",\n",
            "   \"incremental_committed_ms\", \"incremental_committed_amd_ms\", \"first_design_ms\",\n",
            "   \"first_design_amd_ms\", \"preview_first_ms\", \"warm_up_steps\", \"warm_up_ms\",\n",
            "   \"stroke_residual\", \"singular_vertices\", \"flipped_triangles\", \"wall_ms\", \"target\"}\n",
            "  {\"bench\": \"feature\", \"case\": \"20k\"|\"370k\", \"region_triangles\", \"mesh_triangles\",\n",
            "   \"preview_ms\", \"preview_detail_ms\", \"with_refinement_ms\", \"with_refinement_detail_ms\",\n",
            "   \"displaced_vertices\", \"refined_triangles\", \"max_displacement\", \"drawn_height\", \"target\"}\n",
            "`cargo xtask bench` runs it and writes the latest numbers to docs/benchmarks.md."
        )
    )]
    Bench {
        /// The mesh to benchmark on (default: spot_loop3.ply in ../shared/meshes beside the
        /// checkout)
        #[arg(value_name = "MESH")]
        mesh: Option<String>,
        /// Only the benchmark of edits in a design of three patches on the demo bottle
        /// ({"bench": "patches", "case", "smooth_stroke_ms", "feature_height_ms",
        /// "later_solves", ...}; seconds)
        #[arg(long)]
        patches: bool,
    },
    /// Streamline design (paper section 3) from constraint strokes: one JSON report
    #[command(
        args_override_self = true,
        long_about = concat!(
            "Streamline design (paper section 3): the guidance field, curl-reducing scale and (u,v)\n",
            "whose isolines interpolate every stroke, on the region STROKES.json names. One JSON\n",
            "report; --out writes the region's mesh (after stroke insertion) with (u,v)."
        ),
        after_long_help = concat!(
            "STROKES.json: {\"region\": \"all\" | {\"seed\": [x,y,z], \"geodesic_radius\": r}\n",
            "  | {\"seed\": [x,y,z], \"rings\": n} | {\"faces\": [i, ...]},\n",
            "  \"strokes\": [{\"family\": \"u\"|\"v\", \"points\": [[x,y,z], ...]}, ...]}\n",
            "(the session format: crates/editor/src/session.rs and docs/cli.md).\n",
            "\n",
            "Prints {\"triangles\", \"vertices\", \"region_triangles\", \"region_vertices\",\n",
            "\"region_triangles_before_insertion\", \"filled_holes\", \"strokes\", \"constraint_points\",\n",
            "\"timings_ms\": {\"strokes\", \"field\", \"scale\", \"param\", \"untangle\", \"total\"}, \"singular_vertices\",\n",
            "\"stroke_residual\", \"chain_residual\", \"flipped_triangles\",\n",
            "\"angle_error_deg\": {\"u_mean\", \"v_mean\", \"u_p95\", \"v_p95\"},\n",
            "\"scale\": {\"min\", \"max\", \"enabled\"}}."
        )
    )]
    Param {
        /// The mesh to design on (.obj, .ply, .stl, .off, .gltf or .glb)
        #[arg(value_name = "MESH")]
        mesh: String,
        /// The region and constraint strokes (JSON, the session format)
        #[arg(long, value_name = "STROKES.json")]
        strokes: String,
        /// Turn curl reduction off (scale s = 1)
        #[arg(long)]
        no_scale: bool,
        /// For a session of several patches: which one (1-based), designed on the surface the
        /// patches before it made
        #[arg(long, value_name = "N")]
        patch: Option<usize>,
        /// Write the region's mesh with (u,v) as vt / TEXCOORD_0: .obj or .glb
        #[arg(long, value_name = "OUT.obj|OUT.glb")]
        out: Option<String>,
    },
    /// Design plus flow features (paper section 4): one JSON report, the edited mesh
    #[command(
        args_override_self = true,
        long_about = concat!(
            "Streamline design plus flow features (paper section 4): the design of `param`, then\n",
            "each feature of SESSION.json displaced over its (u,v) box (refined where a profile\n",
            "varies within a triangle). One JSON report; --out writes the whole edited mesh."
        ),
        after_long_help = concat!(
            "SESSION.json: the strokes file of `param` plus\n",
            "  \"features\": [{\"stroke\": [[x,y,z], ...], \"family\": \"u\"|\"v\"|\"auto\",\n",
            "    \"direction\": \"normal\"|[x,y,z],\n",
            "    \"across\": \"bump\"|\"cosine\"|\"ridge\"|\"plateau\"|\"step\"|[[t,h], ...],\n",
            "    \"width\": w, \"uv_scale\": [a,b], \"uv_offset\": [c,d], \"enabled\": true}, ...]\n",
            "(the session format: crates/editor/src/session.rs and docs/cli.md).\n",
            "\n",
            "Prints every key of `param` plus \"features\", \"features_applied\", \"displaced_vertices\",\n",
            "\"max_displacement\", \"refined_triangles\", \"edited_triangles\", \"edited_vertices\",\n",
            "\"features_detail\": [{\"family\", \"peak\", \"across\"}, ...], and in \"timings_ms\" also\n",
            "\"features\" and \"features_detail\" (per stage)."
        )
    )]
    Edit {
        /// The mesh to edit (.obj, .ply, .stl, .off, .gltf or .glb)
        #[arg(value_name = "MESH")]
        mesh: String,
        /// The region, constraint strokes and features (JSON, the session format)
        #[arg(long, value_name = "SESSION.json")]
        session: String,
        /// Turn curl reduction off (scale s = 1)
        #[arg(long)]
        no_scale: bool,
        /// Do not refine the region under the features
        #[arg(long)]
        no_refine: bool,
        /// Write the whole edited mesh: .glb, .obj (both with uv; (0, 0) outside the region)
        /// or .stl
        #[arg(long, value_name = "OUT.glb|OUT.obj|OUT.stl")]
        out: Option<String>,
    },
    /// Rebuild a session saved by the page and write the edited mesh
    #[command(
        args_override_self = true,
        long_about = concat!(
            "Rebuild a session saved by the page (Save, a *.streamform.json) on the built-in model,\n",
            "or on --mesh, and write the same edited mesh the page exports."
        ),
        after_long_help = concat!(
            "SESSION.json: the page's session format (crates/editor/src/session.rs and docs/cli.md).\n",
            "A session made on a user's mesh needs --mesh.\n",
            "\n",
            "Prints {\"wrote\": OUT, \"triangles\", \"vertices\", \"strokes\", \"features\", \"mesh_hash\",\n",
            "\"mesh_hash_matches\", \"stroke_residual\", \"singular_vertices\"}."
        )
    )]
    Replay {
        /// The session saved by the page (JSON)
        #[arg(value_name = "SESSION.json")]
        session: String,
        /// The mesh the session was made on (default: the built-in model)
        #[arg(long, value_name = "MESH")]
        mesh: Option<String>,
        /// The edited mesh to write: .glb, .obj or .stl
        #[arg(long, value_name = "OUT.glb|OUT.obj|OUT.stl")]
        out: String,
    },
    /// The paper's Fig. 5 matrix of designs on a plane, as an image
    #[command(
        args_override_self = true,
        long_about = concat!(
            "The paper's Fig. 5 matrix on a plane: rows are sets of u constraints, columns sets of\n",
            "v constraints (straight, two straight, curved, two curved), each cell the design's\n",
            "streamline grid."
        ),
        after_long_help = concat!(
            "Prints {\"wrote\": OUT.png, \"cells\", \"max_stroke_residual\", \"flipped_triangles\"}."
        )
    )]
    Fig5 {
        /// The PNG image to write
        #[arg(value_name = "OUT.png")]
        output: String,
    },
    /// A feature matrix like the paper's Fig. 8 on the demo bottle, as an image
    #[command(
        args_override_self = true,
        long_about = concat!(
            "A feature matrix like the paper's Fig. 8 on the demo bottle: rows bump, ridge,\n",
            "plateau, step cut; columns parallel, converging, curved streamlines."
        ),
        after_long_help = concat!(
            "Prints {\"wrote\": OUT.png, \"cells\": [{\"pattern\", \"profile\", \"height\",\n",
            "\"max_displacement\", \"refined_triangles\", \"stroke_residual\", \"flipped_triangles\",\n",
            "\"watertight\"}, ...]}."
        )
    )]
    Fig8 {
        /// The PNG image to write
        #[arg(value_name = "OUT.png")]
        output: String,
    },
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) if !e.use_stderr() => {
            // --help, -h, `help` and --version: the text on stdout, exit code 0.
            let _ = e.print();
            return ExitCode::SUCCESS;
        }
        Err(e) => return fail(&usage_error(&e)),
    };
    let spinner = spinner_for(&cli.command);
    let result = run(cli.command);
    if let Some(s) = spinner {
        s.finish_and_clear();
    }
    match result {
        Ok(out) => {
            println!("{out}");
            ExitCode::SUCCESS
        }
        Err(msg) => fail(&msg),
    }
}

/// One line on stderr, exit code 2.
fn fail(msg: &str) -> ExitCode {
    eprintln!("streamform: {}", msg.replace('\n', " "));
    ExitCode::from(2)
}

/// Clap's usage error as one line: the message (with its tips), the usage of the command and
/// where its help is.
fn usage_error(e: &clap::Error) -> String {
    let text = e.render().to_string();
    let mut msg = String::new();
    let mut usage = None;
    let mut listing = false;
    for line in text.lines().map(str::trim).filter(|l| !l.is_empty()) {
        if let Some(u) = line.strip_prefix("Usage: ") {
            usage = Some(u.trim());
            break;
        }
        if line.starts_with("For more information") {
            continue;
        }
        if let Some(first) = line.strip_prefix("error: ") {
            msg.push_str(first);
        } else if line.starts_with("tip: ") || !listing {
            msg.push_str("; ");
            msg.push_str(line);
        } else {
            // An item of the list the previous line opened ("not provided:").
            msg.push_str(if msg.ends_with(':') { " " } else { ", " });
            msg.push_str(line);
            continue;
        }
        listing = msg.ends_with(':');
    }
    if e.kind() == ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand {
        // Clap's text is the whole help; say what is missing instead.
        msg = "missing command".to_string();
    }
    let help = format!("see '{} --help'", command_path());
    match usage {
        Some(usage) => format!("{msg} (usage: {usage}; {help})"),
        None => format!("{msg} ({help})"),
    }
}

/// "streamform" and the command the arguments name, if any ("streamform param").
fn command_path() -> String {
    let cli = <Cli as clap::CommandFactory>::command();
    let named = std::env::args_os()
        .skip(1)
        .filter_map(|a| a.into_string().ok())
        .find(|a| !a.starts_with('-'))
        .filter(|a| a != "help" && cli.find_subcommand(a).is_some());
    match named {
        Some(c) => format!("streamform {c}"),
        None => "streamform".to_string(),
    }
}

/// A spinner with the elapsed time on stderr while a long command runs, only when stderr is a
/// terminal (never in a pipe, a log or a test).
fn spinner_for(command: &Command) -> Option<ProgressBar> {
    let (label, mesh) = match command {
        Command::Bench { .. } => ("bench: loading, then designs of 7k to 370k triangles", None),
        Command::Param { mesh, .. } => ("param: solving the design", Some(mesh)),
        Command::Edit { mesh, .. } => ("edit: solving the design and features", Some(mesh)),
        Command::Replay { mesh, .. } => ("replay: rebuilding the session", mesh.as_ref()),
        _ => return None,
    };
    if !matches!(command, Command::Bench { .. }) {
        let large = mesh
            .and_then(|m| std::fs::metadata(m).ok())
            .is_some_and(|m| m.len() >= LARGE_MESH_BYTES);
        if !large {
            return None;
        }
    }
    if !std::io::stderr().is_terminal() {
        return None;
    }
    let style = ProgressStyle::with_template("{spinner} streamform {msg} ({elapsed})").ok()?;
    let bar = ProgressBar::new_spinner()
        .with_style(style)
        .with_message(label)
        .with_finish(ProgressFinish::AndClear);
    bar.enable_steady_tick(Duration::from_millis(120));
    Some(bar)
}

fn run(command: Command) -> Result<String, String> {
    match command {
        Command::Info { mesh: path } => {
            let mesh = load(&path)?;
            let mut v = serde_json::to_value(mesh.validate()).map_err(|e| e.to_string())?;
            v["name"] = serde_json::json!(file_name(&path));
            Ok(v.to_string())
        }
        Command::Convert { input, output } => {
            let mesh = load(&input)?;
            save(&mesh, &output)?;
            Ok(serde_json::json!({"wrote": output, "triangles": mesh.face_count(), "vertices": mesh.vertex_count()})
                .to_string())
        }
        Command::Demo { output } => {
            let mesh = demo::bottle();
            save(&mesh, &output)?;
            Ok(serde_json::json!({"wrote": output, "triangles": mesh.face_count()}).to_string())
        }
        Command::Bench { patches: true, .. } => streamform_editor::bench_patches::run("native")
            .map(|cases| {
                let lines: Vec<String> = cases.iter().map(|c| c.to_string()).collect();
                lines.join("\n")
            }),
        Command::Bench { mesh, .. } => bench::run(&mesh.unwrap_or_else(default_bench_mesh)),
        Command::Param {
            mesh,
            strokes,
            no_scale,
            patch,
            out,
        } => param::run(
            &mesh,
            param::Args::new(&strokes, out.as_deref(), !no_scale, true),
            patch,
        ),
        Command::Edit {
            mesh,
            session,
            no_scale,
            no_refine,
            out,
        } => param::edit(
            &mesh,
            param::Args::new(&session, out.as_deref(), !no_scale, !no_refine),
        ),
        Command::Replay { session, mesh, out } => param::replay(&session, mesh.as_deref(), &out),
        Command::Fig5 { output } => figure::run(&output),
        Command::Fig8 { output } => fig8::run(&output),
    }
}

fn file_name(path: &str) -> String {
    Path::new(path)
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| path.to_string())
}

pub(crate) fn load(path: &str) -> Result<TriMesh, String> {
    let bytes = std::fs::read(path).map_err(|e| format!("cannot read {path}: {e}"))?;
    io::import(path, &bytes).map_err(|e| format!("{path}: {e}"))
}

fn save(mesh: &TriMesh, path: &str) -> Result<(), String> {
    let fmt = Format::from_name(path)
        .ok_or_else(|| format!("{path}: unknown output type; use .glb, .obj or .stl"))?;
    let bytes = io::export(mesh, None, fmt).map_err(|e| format!("{path}: {e}"))?;
    std::fs::write(path, bytes).map_err(|e| format!("cannot write {path}: {e}"))
}

fn default_bench_mesh() -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/meshes/spot_loop3.ply")
        .to_string_lossy()
        .into_owned()
}

/// Parse + connectivity + validation timings (median of 5 runs), as one JSON object.
pub(crate) fn bench_load(path: &str) -> Result<String, String> {
    let bytes = std::fs::read(path).map_err(|e| format!("cannot read {path}: {e}"))?;
    let mut parse = Vec::new();
    let mut conn = Vec::new();
    let mut valid = Vec::new();
    let mut tris = 0;
    for _ in 0..5 {
        let t0 = Instant::now();
        let mesh = io::import(path, &bytes).map_err(|e| format!("{path}: {e}"))?;
        let t1 = Instant::now();
        let c = mesh.connectivity();
        let t2 = Instant::now();
        let r = mesh.validate();
        let t3 = Instant::now();
        tris = r.triangles;
        std::hint::black_box(c.edge_count());
        parse.push((t1 - t0).as_secs_f64() * 1e3);
        conn.push((t2 - t1).as_secs_f64() * 1e3);
        valid.push((t3 - t2).as_secs_f64() * 1e3);
    }
    let med = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let (p, c, v) = (med(&mut parse), med(&mut conn), med(&mut valid));
    Ok(serde_json::json!({
        "bench": "load", "mesh": file_name(path), "triangles": tris, "bytes": bytes.len(),
        "parse_ms": p, "connectivity_ms": c, "parse_plus_connectivity_ms": p + c, "validate_ms": v,
    })
    .to_string())
}
