//! `Session::parse`, the reader of saved sessions, the CLI's session files and share links (a
//! link is base64url(raw deflate(JSON)); the page inflates it and decodes it as strict UTF-8, so
//! what reaches Rust is exactly this target's input: any valid UTF-8 text). A session that parses
//! must write JSON that parses back to the same session (saving and reopening changes nothing).
#![no_main]

use libfuzzer_sys::fuzz_target;
use streamform_editor::session::Session;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(session) = Session::parse(text) {
        let written = session.to_value().to_string();
        match Session::parse(&written) {
            Ok(again) => assert_eq!(again, session, "a session changed when written and read"),
            Err(e) => panic!("a written session does not parse: {e}\n{written}"),
        }
    }
});
