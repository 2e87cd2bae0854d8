//! `History::from_value`, the autosave's undo/redo stacks: JSON text (as the page's
//! `restore_autosave` receives it) -> a value -> a history or an error. A history read must write
//! JSON that reads back to the same history.
#![no_main]

use libfuzzer_sys::fuzz_target;
use streamform_editor::history::History;

fuzz_target!(|data: &[u8]| {
    let Some(value) = std::str::from_utf8(data)
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(t).ok())
    else {
        return;
    };
    if let Ok(history) = History::from_value(&value) {
        let written = history.to_value().to_string();
        let again: serde_json::Value =
            serde_json::from_str(&written).expect("a written history is JSON");
        match History::from_value(&again) {
            Ok(back) => assert_eq!(back, history, "a history changed when written and read"),
            Err(e) => panic!("a written history does not read: {e}\n{written}"),
        }
    }
});
