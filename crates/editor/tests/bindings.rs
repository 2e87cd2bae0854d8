//! The shell's TypeScript types of the editor's state snapshot (`web/src/bindings.ts`) cannot
//! drift from the Rust structs: the declared fields are exactly the keys the structs serialize,
//! each value has the declared type, and the file is the text the tables generate.

mod script;

use script::Handle;
use serde_json::Value;
use streamform_editor::editor::{typescript_bindings, typescript_fields};

/// Whether a JSON value has a TypeScript type of the bindings' vocabulary.
fn has_type(v: &Value, ty: &str) -> bool {
    alternatives(ty).into_iter().any(|t| match t {
        "number" => v.is_number(),
        "boolean" => v.is_boolean(),
        "string" => v.is_string(),
        "null" => v.is_null(),
        "number[]" => v.as_array().is_some_and(|a| a.iter().all(Value::is_number)),
        "[number, number]" => v
            .as_array()
            .is_some_and(|a| a.len() == 2 && a.iter().all(Value::is_number)),
        "[number, number, number]" => v
            .as_array()
            .is_some_and(|a| a.len() == 3 && a.iter().all(Value::is_number)),
        "{ family: string; index: number | null; line: number | null }" => {
            v.as_object().is_some_and(|o| {
                o.len() == 3
                    && o["family"].is_string()
                    && ["index", "line"]
                        .iter()
                        .all(|k| has_type(&o[*k], "number | null"))
                    && (o["index"].is_null() != o["line"].is_null())
            })
        }
        "{ u: number[]; v: number[]; mean_u: number; mean_v: number }" => {
            v.as_object().is_some_and(|o| {
                o.len() == 4
                    && ["u", "v"].iter().all(|k| has_type(&o[*k], "number[]"))
                    && o["mean_u"].is_number()
                    && o["mean_v"].is_number()
            })
        }
        "Record<string, number>" => v
            .as_object()
            .is_some_and(|o| o.values().all(Value::is_number)),
        other => panic!("type {other} is not in the bindings' vocabulary"),
    })
}

/// The alternatives of a union type, split at the `|`s outside braces and brackets.
fn alternatives(ty: &str) -> Vec<&str> {
    let (mut out, mut depth, mut from) = (Vec::new(), 0i32, 0);
    for (i, c) in ty.char_indices() {
        match c {
            '{' | '[' | '<' => depth += 1,
            '}' | ']' | '>' => depth -= 1,
            '|' if depth == 0 => {
                out.push(ty[from..i].trim());
                from = i + 1;
            }
            _ => {}
        }
    }
    out.push(ty[from..].trim());
    out
}

#[test]
fn the_typescript_bindings_match_the_snapshot_structs() {
    // A design with a stroke, a feature and mirroring on, so that most optional fields are set.
    let mut h = Handle::new();
    h.open_file("grid.obj", script::grid_obj(16).as_bytes())
        .expect("opens");
    h.set_mirror(true);
    h.drag("u", 1, &[(380.0, 200.0), (385.0, 300.0), (380.0, 400.0)]);
    h.drag(
        "feature",
        2,
        &[
            (300.0, 300.0),
            (350.0, 302.0),
            (400.0, 300.0),
            (450.0, 298.0),
        ],
    );
    let state = h.state();
    // (The stroke and its mirror image.)
    assert!(state["strokes"].as_u64() >= Some(1), "{}", h.message());
    let strokes: Value = serde_json::from_str(&h.strokes_json()).expect("JSON");
    let features: Value = serde_json::from_str(&h.features_json()).expect("JSON");
    let patches: Value = serde_json::from_str(&h.patches_json()).expect("JSON");
    let samples = [
        ("DesignState", state),
        ("StrokeState", strokes[0].clone()),
        (
            "FeatureState",
            features.get(0).cloned().unwrap_or(Value::Null),
        ),
        ("PatchState", patches[0].clone()),
    ];
    let mut checked = 0;
    for ((name, fields), (sample_name, sample)) in typescript_fields().into_iter().zip(samples) {
        assert_eq!(name, sample_name);
        let Some(obj) = sample.as_object() else {
            panic!("no {name} to check: {sample}");
        };
        let declared: Vec<&str> = fields.iter().map(|f| f.0).collect();
        let mut keys: Vec<&str> = obj.keys().map(String::as_str).collect();
        let mut sorted = declared.clone();
        keys.sort_unstable();
        sorted.sort_unstable();
        assert_eq!(keys, sorted, "{name}: serialized keys vs declared fields");
        for (field, ty) in fields {
            assert!(
                has_type(&obj[*field], ty),
                "{name}.{field} = {} is not {ty}",
                obj[*field]
            );
            checked += 1;
        }
    }
    assert!(checked > 30);

    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../web/src/bindings.ts");
    let want = typescript_bindings();
    if std::env::var_os("STREAMFORM_BLESS").is_some() {
        std::fs::write(path, &want).expect("writes bindings.ts");
    }
    let have = std::fs::read_to_string(path).unwrap_or_default();
    assert!(
        have == want,
        "web/src/bindings.ts is not what state.rs generates (STREAMFORM_BLESS=1 writes it)"
    );
}

#[test]
fn a_type_check_can_fail() {
    assert!(!has_type(&Value::Null, "number"));
    assert!(!has_type(
        &serde_json::json!([1, 2]),
        "[number, number, number]"
    ));
    assert!(has_type(
        &serde_json::json!([1, 2]),
        "[number, number] | null"
    ));
}
