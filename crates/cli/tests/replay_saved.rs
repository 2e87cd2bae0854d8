//! Sessions the page saved earlier (`crates/cli/tests/saved/*.streamform.json`) replay to the
//! same mesh: the same vertex and triangle counts, and the same first and second moments of the
//! positions and of the (u,v) (to 1e-9 relative: the last bits may differ between machines'
//! floating-point kernels; a moved vertex or streamline changes them far more). When the solver
//! changes what a design is (on purpose), `STREAMFORM_BLESS=1` writes the expected records again.

use std::path::Path;
use std::process::Command;

use serde_json::Value;

/// Counts and moments of an OBJ's `v` and `vt` lines.
fn moments(obj: &str) -> Value {
    let (mut v, mut t, mut f) = (Vec::new(), Vec::new(), 0usize);
    for line in obj.lines() {
        let nums = |n: usize| -> Vec<f64> {
            line.split_whitespace()
                .skip(1)
                .take(n)
                .map(|x| x.parse().expect("number"))
                .collect()
        };
        if line.starts_with("v ") {
            v.push(nums(3));
        } else if line.starts_with("vt ") {
            t.push(nums(2));
        } else if line.starts_with("f ") {
            f += 1;
        }
    }
    let sum = |p: &[Vec<f64>], k: usize, sq: bool| -> f64 {
        p.iter().map(|q| if sq { q[k] * q[k] } else { q[k] }).sum()
    };
    serde_json::json!({
        "vertices": v.len(), "triangles": f,
        "sum": (0..3).map(|k| sum(&v, k, false)).collect::<Vec<_>>(),
        "sum_sq": (0..3).map(|k| sum(&v, k, true)).collect::<Vec<_>>(),
        "uv_sum": (0..2).map(|k| sum(&t, k, false)).collect::<Vec<_>>(),
        "uv_sum_sq": (0..2).map(|k| sum(&t, k, true)).collect::<Vec<_>>(),
    })
}

/// Whether two moment records agree: counts exactly, sums to 1e-9 relative.
fn same(a: &Value, b: &Value) -> bool {
    let close = |x: &Value, y: &Value| -> bool {
        let (x, y) = (
            x.as_f64().unwrap_or(f64::NAN),
            y.as_f64().unwrap_or(f64::NAN),
        );
        (x - y).abs() <= 1e-9 * (1.0 + x.abs().max(y.abs()))
    };
    a["vertices"] == b["vertices"]
        && a["triangles"] == b["triangles"]
        && ["sum", "sum_sq", "uv_sum", "uv_sum_sq"].iter().all(|k| {
            let (x, y) = (a[k].as_array(), b[k].as_array());
            x.zip(y).is_some_and(|(x, y)| {
                x.len() == y.len() && x.iter().zip(y).all(|(p, q)| close(p, q))
            })
        })
}

#[test]
fn saved_page_sessions_replay_to_the_same_mesh() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/saved");
    let out_dir = std::env::temp_dir().join(format!("streamform-replay-{}", std::process::id()));
    std::fs::create_dir_all(&out_dir).expect("temp dir");
    let mut replayed = 0;
    for entry in std::fs::read_dir(&dir).expect("tests/saved") {
        let path = entry.expect("entry").path();
        let name = path
            .file_name()
            .and_then(|n| n.to_str())
            .unwrap_or_default()
            .to_string();
        let Some(stem) = name.strip_suffix(".streamform.json") else {
            continue;
        };
        let want: Value = serde_json::from_str(
            &std::fs::read_to_string(dir.join(format!("{stem}.expected.json"))).expect("expected"),
        )
        .expect("expected JSON");
        let out = out_dir.join(format!("{stem}.obj"));
        let run = Command::new(env!("CARGO_BIN_EXE_streamform"))
            .arg("replay")
            .arg(&path)
            .arg("--out")
            .arg(&out)
            .output()
            .expect("runs");
        assert!(
            run.status.success(),
            "{stem}: {}",
            String::from_utf8_lossy(&run.stderr)
        );
        let report: Value = serde_json::from_slice(&run.stdout).expect("report JSON");
        assert_eq!(report["mesh_hash_matches"], true, "{stem}: {report}");
        let got = moments(&std::fs::read_to_string(&out).expect("OBJ"));
        if std::env::var_os("STREAMFORM_BLESS").is_some() {
            std::fs::write(dir.join(format!("{stem}.expected.json")), got.to_string())
                .expect("writes the expected record");
            replayed += 1;
            continue;
        }
        assert!(same(&got, &want), "{stem}: replayed {got}\nexpected {want}");
        replayed += 1;
    }
    let _ = std::fs::remove_dir_all(&out_dir);
    assert!(replayed >= 1, "no saved session in {}", dir.display());
}

#[test]
fn the_comparison_sees_a_moved_vertex() {
    let a = moments("v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nf 1 2 3\n");
    let b = moments("v 0 0 0\nv 1 0 0\nv 0 1 1e-6\nvt 0 0\nvt 1 0\nvt 0 1\nf 1 2 3\n");
    assert!(same(&a, &a));
    assert!(!same(&a, &b));
}
