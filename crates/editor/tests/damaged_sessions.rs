//! Damaged session files (numbers changed, blown up, negated, padded): each is refused with a
//! message or loads into a design, never a panic; a refused one leaves the loaded design as it was.

use streamform_editor::session::Session;
use streamform_editor::streamlines::Streamlines;
use streamform_solver::TriMesh;

/// A flat 21 x 21 vertex grid on the unit square.
fn grid() -> TriMesh {
    streamform_solver::geometry::unit_grid(20, 0.0)
}

/// A u stroke, a v stroke and a bump along the u stroke.
fn session() -> String {
    let line =
        |f: &dyn Fn(f64) -> [f64; 3]| (0..=10).map(|k| f(k as f64 / 10.0)).collect::<Vec<_>>();
    serde_json::json!({
        "version": 1, "region": "all",
        "strokes": [
            {"family": "u", "points": line(&|t| [0.5, 0.05 + 0.9 * t, 0.0])},
            {"family": "v", "points": line(&|t| [0.1 + 0.8 * t, 0.3, 0.0])},
        ],
        "features": [{"stroke": line(&|t| {
            let s = libm::sin(std::f64::consts::PI * t);
            [0.5, 0.2 + 0.6 * t, 0.08 * s * s]
        }), "across": "bump", "width": 0.1}],
    })
    .to_string()
}

#[test]
fn damaged_sessions_load_or_give_a_message_never_a_panic() {
    let mesh = grid();
    let text = session();
    let mut good = Streamlines::default();
    good.load_session(&mesh, &Session::parse(&text).expect("parses"))
        .expect("the intact session loads");
    let intact = good.session().to_value();
    assert_eq!((good.strokes().len(), good.features().len()), (2, 1));
    let digits: Vec<usize> = text
        .bytes()
        .enumerate()
        .filter(|(_, b)| b.is_ascii_digit())
        .map(|(i, _)| i)
        .collect();
    let mut state = 0x9e37_79b9_7f4a_7c15u64;
    let mut rnd = move |n: usize| {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state % n as u64) as usize
    };
    let (mut loaded, mut refused, mut panicked) = (0, 0, Vec::new());
    for k in 0..200 {
        let mut b = text.clone().into_bytes();
        // Back to front, so the positions found before stay valid.
        let mut at: Vec<usize> = (0..1 + rnd(4)).map(|_| digits[rnd(digits.len())]).collect();
        at.sort_unstable();
        for &i in at.iter().rev() {
            let patch: &[u8] = match rnd(5) {
                0 => b"e300",
                1 => b"-",
                2 => b"0000000",
                3 => b"9",
                _ => b"e-300",
            };
            b.splice(i..i, patch.iter().copied());
        }
        let damaged = String::from_utf8(b).expect("ascii");
        let outcome = std::panic::catch_unwind(|| {
            let s = Session::parse(&damaged)?;
            let mut st = Streamlines::default();
            st.load_session(&mesh, &s).map_err(|e| e.to_string())?;
            Ok::<_, String>(())
        });
        match outcome {
            Ok(Ok(())) => loaded += 1,
            Ok(Err(e)) => {
                assert!(!e.is_empty(), "#{k}: an empty message");
                refused += 1;
            }
            Err(_) => panicked.push(k),
        }
        // A refused session on a loaded design leaves the document as it was.
        if let Ok(parsed) = Session::parse(&damaged) {
            if good.load_session(&mesh, &parsed).is_err() {
                assert_eq!(
                    good.session().to_value(),
                    intact,
                    "#{k}: a refused session changed the document"
                );
            } else {
                good.load_session(&mesh, &Session::parse(&text).expect("parses"))
                    .expect("reloads");
            }
        }
    }
    assert!(panicked.is_empty(), "panicked on {panicked:?}");
    println!("{loaded} damaged sessions loaded, {refused} refused");
    assert!(
        loaded > 10 && refused > 10,
        "loaded {loaded}, refused {refused}"
    );
}
