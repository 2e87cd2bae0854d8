//! What the shell's design store needs from Rust: a check that a saved design reads back, an
//! empty undo history, and a history trimmed to fit a full storage.

use streamform_editor::history::History;
use streamform_editor::session::Session;
use wasm_bindgen::prelude::*;

/// Checks that a session and its undo history (what a design's slot in the browser's storage
/// holds) parse again, without applying them: the shell writes a slot only when this passes, so a
/// save that could not be restored never replaces the last good one.
#[wasm_bindgen]
pub fn check_saved(session: &str, history: &str) -> Result<(), JsError> {
    Session::parse(session).map_err(|e| JsError::new(&format!("session: {e}")))?;
    let hv: serde_json::Value =
        serde_json::from_str(history).map_err(|e| JsError::new(&format!("history: {e}")))?;
    History::from_value(&hv).map_err(|e| JsError::new(&format!("history: {e}")))?;
    Ok(())
}

/// An undo history with no steps, as JSON (a design opened from a file or a link starts with it).
#[wasm_bindgen]
pub fn empty_history() -> String {
    History::default().to_value().to_string()
}

/// `history` (JSON) with the older half of its undo steps and the farther half of its redo steps
/// dropped, to fit a full storage; `undefined` when it has no step left to drop or is not a
/// history.
#[wasm_bindgen]
pub fn trim_history(history: &str) -> Option<String> {
    let v: serde_json::Value = serde_json::from_str(history).ok()?;
    let h = History::from_value(&v).ok()?;
    h.halved().map(|h| h.to_value().to_string())
}

/// The session JSON of a short share link's fragment (`z=...` after the `#`, see
/// `streamform_editor::link`), checked as a session file is; a damaged link gives the reason.
#[wasm_bindgen]
pub fn short_link_session(fragment: &str) -> Result<String, JsError> {
    streamform_editor::link::parse_link(fragment)
        .map(|s| s.to_value().to_string())
        .map_err(|e| JsError::new(&e))
}
