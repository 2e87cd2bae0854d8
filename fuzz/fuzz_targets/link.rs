//! `link::unpack` and `link::decode`, the readers of short share links (`#z=`: the page passes
//! the fragment to `link::parse_link`, which undoes the base64url, then `unpack` inflates the
//! bytes and `decode` reads the binary form; this target gives any bytes to both). A link that
//! reads must encode to bytes that read back to the same session (sharing an opened link again
//! changes nothing).
#![no_main]

use libfuzzer_sys::fuzz_target;
use streamform_editor::link;

fuzz_target!(|data: &[u8]| {
    let _ = link::unpack(data);
    if let Ok(session) = link::decode(data) {
        let step = link::grid_step(2.5).expect("a step");
        let again = link::decode(&link::encode(&session, step));
        assert_eq!(again.as_ref(), Ok(&session), "a link changed when shared again");
    }
});
