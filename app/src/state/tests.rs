//! The state's logic without a window: opening, live runs equal to the recording, camera actions.

use super::*;
use crate::options::ViewOptions;

fn state() -> AppState {
    AppState::new(&ViewOptions::default())
}

#[test]
fn a_bad_file_keeps_what_was_open_and_shows_one_line() {
    let mut s = state();
    s.apply(Action::OpenBuiltin("paper-tank".into()));
    assert!(s.is_running() || matches!(s.content, Content::Episode(_)));
    let before = s.content_version;
    s.open_bytes(
        NamedBytes {
            name: "broken.ply".into(),
            bytes: b"ply\nformat ascii 1.0\nend_header\n".to_vec(),
        },
        &|_| Err("none".into()),
    );
    let e = s.error.clone().expect("an error");
    assert!(e.starts_with("broken.ply"), "{e}");
    assert!(!e.contains('\n'));
    assert_eq!(s.content_version, before, "content kept");
    assert_eq!(s.content.source(), Some("builtin:paper-tank"));
}
