//! What the shell's design store needs from Rust: a check that a saved design reads back.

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
