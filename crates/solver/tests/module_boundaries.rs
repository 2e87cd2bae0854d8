//! The solver's stages depend one way: the design pipeline (and what it uses) never imports the
//! feature stage, which builds on designs. A `use` of `crate::feature` (or a path through it) in
//! those modules fails here, doc links aside.

use std::path::Path;

/// The code lines of a source file that name `crate::feature` (comments and doc links skipped).
fn feature_paths(file: &Path) -> Vec<String> {
    let text = std::fs::read_to_string(file).unwrap_or_else(|e| panic!("{}: {e}", file.display()));
    text.lines()
        .map(str::trim)
        .filter(|l| !l.starts_with("//"))
        .filter(|l| l.contains("crate::feature") || l.contains("super::feature"))
        .map(str::to_string)
        .collect()
}

#[test]
fn the_design_pipeline_does_not_import_the_feature_stage() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let below = [
        "design.rs",
        "locate.rs",
        "clock.rs",
        "field.rs",
        "scale.rs",
        "param.rs",
        "stroke.rs",
        "quality.rs",
        "preview.rs",
        "region.rs",
    ];
    let mut checked = 0;
    for name in below {
        let path = src.join(name);
        if !path.exists() {
            // A module split into a folder keeps its files there.
            let dir = src.join(name.trim_end_matches(".rs"));
            for entry in std::fs::read_dir(&dir).unwrap_or_else(|e| panic!("{name}: {e}")) {
                let p = entry.expect("entry").path();
                assert!(
                    feature_paths(&p).is_empty(),
                    "{}: {:?}",
                    p.display(),
                    feature_paths(&p)
                );
                checked += 1;
            }
            continue;
        }
        assert!(
            feature_paths(&path).is_empty(),
            "{name}: {:?}",
            feature_paths(&path)
        );
        checked += 1;
    }
    assert!(checked >= below.len());
    // The check sees an import when there is one, and not a doc link.
    let probe = std::env::temp_dir().join(format!("module_boundaries_{}.rs", std::process::id()));
    std::fs::write(
        &probe,
        "/// [`crate::feature::Surface`]\nuse crate::feature::apply;\n",
    )
    .expect("probe");
    let found = feature_paths(&probe);
    let _ = std::fs::remove_file(&probe);
    assert_eq!(found, vec!["use crate::feature::apply;".to_string()]);
}
