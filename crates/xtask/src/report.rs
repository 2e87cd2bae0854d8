//! `docs/benchmarks.md`, written by `cargo xtask bench` from the JSON lines its benchmarks print:
//! one table per benchmark and section, the latest run only, with the machine and the date.

use std::collections::BTreeMap;
use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Command, Stdio};

use serde_json::Value;

use crate::Result;

/// Runs a command in `root`, echoing its standard output line by line, and returns that output.
pub fn run_capture(root: &Path, cmd: &str, args: &[&str], env: &[(&str, &str)]) -> Result<String> {
    println!("    $ {cmd} {}", args.join(" "));
    let mut child = Command::new(cmd)
        .args(args)
        .envs(env.iter().copied())
        .current_dir(root)
        .stdout(Stdio::piped())
        .spawn()
        .map_err(|e| format!("cannot run {cmd}: {e}"))?;
    let mut out = String::new();
    if let Some(stdout) = child.stdout.take() {
        for line in BufReader::new(stdout).lines() {
            let line = line.map_err(|e| format!("{cmd}: {e}"))?;
            println!("{line}");
            out.push_str(&line);
            out.push('\n');
        }
    }
    let status = child.wait().map_err(|e| format!("{cmd}: {e}"))?;
    if !status.success() {
        return Err(format!("`{cmd} {}` failed ({status})", args.join(" ")));
    }
    Ok(out)
}

/// A value as a table cell: numbers to four significant digits, nested objects inline.
fn cell(v: &Value) -> String {
    match v {
        Value::Number(n) => match (n.as_i64(), n.as_f64()) {
            (Some(i), _) => i.to_string(),
            (None, Some(0.0)) => "0".into(),
            (None, Some(x)) if x.abs() >= 1e5 || x.abs() < 1e-3 => format!("{x:.3e}"),
            (None, Some(x)) => {
                let digits = (4 - (x.abs().log10().floor() as i32 + 1)).clamp(0, 6) as usize;
                format!("{x:.digits$}")
            }
            _ => n.to_string(),
        },
        Value::String(s) => s.replace('|', "/"),
        Value::Null => "–".into(),
        other => other.to_string().replace('|', "/"),
    }
}

/// The JSON objects among `output`'s lines, nested objects flattened one level (`a.b`).
fn records(output: &str) -> Vec<BTreeMap<String, Value>> {
    output
        .lines()
        .filter_map(|l| serde_json::from_str::<Value>(l.trim()).ok())
        .filter_map(|v| match v {
            Value::Object(m) => Some(m),
            _ => None,
        })
        .map(|m| {
            let mut flat = BTreeMap::new();
            for (k, v) in m {
                match v {
                    Value::Object(inner) => {
                        for (k2, v2) in inner {
                            flat.insert(format!("{k}.{k2}"), v2);
                        }
                    }
                    v => {
                        flat.insert(k, v);
                    }
                }
            }
            flat
        })
        .collect()
}

/// Markdown tables for one section's output: one per value of the records' `bench` key, with
/// the columns in the order the first record of that kind gives them.
fn tables(output: &str) -> String {
    let mut kinds: Vec<(String, Vec<BTreeMap<String, Value>>)> = Vec::new();
    for r in records(output) {
        let kind = r
            .get("bench")
            .and_then(Value::as_str)
            .unwrap_or("result")
            .to_string();
        match kinds.iter_mut().find(|(k, _)| *k == kind) {
            Some((_, list)) => list.push(r),
            None => kinds.push((kind, vec![r])),
        }
    }
    let mut md = String::new();
    for (kind, list) in kinds {
        let mut cols: Vec<String> = Vec::new();
        for r in &list {
            for k in r.keys() {
                if k != "bench" && !cols.contains(k) {
                    cols.push(k.clone());
                }
            }
        }
        md.push_str(&format!(
            "\n### {kind}\n\n| {} |\n|{}\n",
            cols.join(" | "),
            "---|".repeat(cols.len())
        ));
        for r in &list {
            let row: Vec<String> = cols
                .iter()
                .map(|c| r.get(c).map_or(String::new(), cell))
                .collect();
            md.push_str(&format!("| {} |\n", row.join(" | ")));
        }
        if kind == "design" {
            md.push_str(&growth(&list));
        }
    }
    md
}

/// The design timings' growth with the region: least-squares exponent `p` of `ms ~ n^p` over
/// every case, and over the cases up to 150k triangles.
fn growth(list: &[BTreeMap<String, Value>]) -> String {
    const COLUMNS: [&str; 7] = [
        "incremental_committed_ms",
        "incremental_committed_amd_ms",
        "first_design_ms",
        "first_design_amd_ms",
        "incremental_ms",
        "incremental_quality_ms",
        "timings_ms.total",
    ];
    let fit = |col: &str, most: f64| -> Option<f64> {
        let pts: Vec<(f64, f64)> = list
            .iter()
            .filter_map(|r| {
                let n = r.get("region_triangles")?.as_f64()?;
                let t = r.get(col)?.as_f64()?;
                (n > 0.0 && n <= most && t > 0.0).then(|| (n.ln(), t.ln()))
            })
            .collect();
        if pts.len() < 2 {
            return None;
        }
        let k = pts.len() as f64;
        let (mx, my) = (
            pts.iter().map(|p| p.0).sum::<f64>() / k,
            pts.iter().map(|p| p.1).sum::<f64>() / k,
        );
        let sxx: f64 = pts.iter().map(|p| (p.0 - mx) * (p.0 - mx)).sum();
        let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
        (sxx > 0.0).then(|| sxy / sxx)
    };
    let parts: Vec<String> = COLUMNS
        .iter()
        .filter_map(|c| {
            let all = fit(c, f64::INFINITY)?;
            let small = fit(c, 150_000.0).map_or("-".to_string(), |p| format!("{p:.2}"));
            Some(format!("`{c}` {all:.2} / {small}"))
        })
        .collect();
    if parts.is_empty() {
        return String::new();
    }
    format!(
        "\nGrowth with the region's size, the exponent p of a least-squares fit ms ~ \
         triangles^p (every case / the cases up to 150k triangles): {}.\n",
        parts.join(", ")
    )
}

fn read(path: &str) -> String {
    std::fs::read_to_string(path).unwrap_or_default()
}

/// This machine in a line: CPU model, cores, memory, OS.
fn machine() -> String {
    let cpu = read("/proc/cpuinfo")
        .lines()
        .find(|l| l.starts_with("model name"))
        .and_then(|l| l.split(':').nth(1))
        .map_or("unknown CPU".to_string(), |s| s.trim().to_string());
    let cores = std::thread::available_parallelism().map_or(0, |n| n.get());
    let mem_gb = read("/proc/meminfo")
        .lines()
        .find(|l| l.starts_with("MemTotal"))
        .and_then(|l| l.split_whitespace().nth(1))
        .and_then(|kb| kb.parse::<f64>().ok())
        .map_or(0.0, |kb| kb / 1024.0 / 1024.0);
    format!(
        "{cpu}, {cores} cores, {mem_gb:.0} GiB, {}",
        std::env::consts::OS
    )
}

fn today() -> String {
    Command::new("date")
        .args(["-u", "+%Y-%m-%d %H:%M UTC"])
        .output()
        .ok()
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_default()
}

/// Writes `docs/benchmarks.md` from each section's title, note and captured output.
pub fn write_benchmarks(root: &Path, sections: &[(&str, &str, String)]) -> Result {
    let mut md = format!(
        "# Benchmarks\n\nWritten by `cargo xtask bench` on {}; machine: {}. Times in milliseconds \
         unless a column says otherwise; each table is one benchmark's JSON lines.\n",
        today(),
        machine()
    );
    for (title, note, output) in sections {
        md.push_str(&format!("\n## {title}\n\n{note}\n"));
        md.push_str(&tables(output));
    }
    let path = root.join("docs/benchmarks.md");
    std::fs::create_dir_all(root.join("docs")).map_err(|e| e.to_string())?;
    std::fs::write(&path, md).map_err(|e| format!("cannot write {}: {e}", path.display()))?;
    println!("    wrote {}", path.display());
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn json_lines_become_one_table_per_benchmark() {
        let out = "noise\n{\"bench\":\"load\",\"mesh\":\"a.ply\",\"parse_ms\":1.23456}\n\
                   {\"bench\":\"design\",\"case\":\"7k\",\"timings_ms\":{\"total\":12.5}}\n\
                   {\"bench\":\"load\",\"mesh\":\"b|c\",\"parse_ms\":0.0001}\n";
        let md = tables(out);
        assert!(md.contains("### load\n\n| mesh | parse_ms |"), "{md}");
        assert!(md.contains("| a.ply | 1.235 |"), "{md}");
        assert!(md.contains("| b/c | 1.000e-4 |"), "{md}");
        assert!(
            md.contains("### design\n\n| case | timings_ms.total |"),
            "{md}"
        );
        assert!(md.contains("| 7k | 12.50 |"), "{md}");
    }

    #[test]
    fn design_timings_get_their_growth_exponent() {
        let line = |n: u32, ms: f64| {
            format!("{{\"bench\":\"design\",\"region_triangles\":{n},\"incremental_ms\":{ms}}}\n")
        };
        // n^1.5 up to 16k triangles, then n^1 to 400k: fitted over all, n^1.22.
        let out = [(1000, 2.0), (4000, 16.0), (16000, 128.0), (400_000, 3200.0)]
            .map(|(n, ms)| line(n, ms))
            .concat();
        let md = tables(&out);
        assert!(md.contains("`incremental_ms` 1.22 / 1.50"), "{md}");
        // A column without two cases has no fit.
        assert!(!md.contains("incremental_committed_ms"), "{md}");
    }

    #[test]
    fn cells_of_every_kind_of_number() {
        assert_eq!(cell(&serde_json::json!(0.0)), "0");
        assert_eq!(cell(&serde_json::json!(12)), "12");
        assert_eq!(cell(&serde_json::json!(1.23456)), "1.235");
        assert_eq!(cell(&serde_json::json!(2.5e-7)), "2.500e-7");
        assert_eq!(cell(&serde_json::json!(-0.0)), "0");
        assert_eq!(cell(&Value::Null), "–");
    }
}
