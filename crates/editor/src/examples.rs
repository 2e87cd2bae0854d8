//! Ready designs on the built-in model, for the page's Examples menu: session files drawn by
//! `crates/editor/tests/examples.rs` with pointer drags through the editor (that test checks
//! them and writes them again with `STREAMFORM_BLESS=1`).

/// Each example: its id, its title in the menu, its session (JSON).
pub const EXAMPLES: &[(&str, &str, &str)] = &[
    (
        "bottle-two-sides",
        "Bottle: a bulge in front, ridges at the back (2 patches)",
        include_str!("examples/bottle-two-sides.streamform.json"),
    ),
    (
        "bottle-bulge-and-cut",
        "Bottle: a bulge, and a cut across it (2 patches)",
        include_str!("examples/bottle-bulge-and-cut.streamform.json"),
    ),
    (
        "bottle-three-patches",
        "Bottle: a bulge, a ridge round the shoulder, a cut across the bulge (3 patches)",
        include_str!("examples/bottle-three-patches.streamform.json"),
    ),
];

/// The session of example `id`.
pub fn example(id: &str) -> Option<&'static str> {
    EXAMPLES.iter().find(|e| e.0 == id).map(|e| e.2)
}

/// The undo history an example opens with: one step back to an empty design on its mesh.
pub fn history_json(session: &str) -> Result<String, String> {
    let s = crate::session::Session::parse(session)?;
    let mut h = crate::history::History::default();
    h.record(crate::session::Session {
        mesh: s.mesh,
        ..Default::default()
    });
    Ok(h.to_value().to_string())
}
