use super::*;
use crate::session::{MeshRef, View};
use streamform_solver::stroke::StrokeInput;

/// A session of two patches with every kind of value a link codes.
fn rich(step: f64) -> Session {
    let on = |p: [f64; 3]| p.map(|x| snap(x, step));
    let line = |n: usize, z: f64| -> Vec<[f64; 3]> {
        (0..n)
            .map(|i| on([0.1 * i as f64, libm::sin(0.3 * i as f64), z]))
            .collect()
    };
    let mut curve = FeatureSpec::new(
        line(30, 0.2),
        Profile::curve(&[(-1.0, 0.0), (0.0, 2.0), (1.0, 0.0)]).expect("ok"),
    );
    curve.family = FamilyChoice::Fixed(Family::V);
    curve.direction = Direction::Fixed([0.0, 0.0, 2.0]);
    curve.width = Some(0.1);
    curve.width_profile = vec![0.5, 1.25, 1.0];
    curve.uv_scale = [1.0, 2.0];
    curve.uv_offset = [0.0, 0.3];
    curve.height_scale = 2.5;
    curve.along = vec![(-1.0, 0.0), (0.0, 1.0), (1.0, 0.0)];
    curve.enabled = false;
    let plain = FeatureSpec::new(line(5, -0.1), Profile::Ridge);
    let first = Session {
        mesh: Some(MeshRef {
            name: "Demo bottle".into(),
            hash: "f9419741df924097".into(),
            builtin: true,
        }),
        region: RegionSpec::Geodesic {
            seed: [0.0, 0.9933729828116762, 0.32935692205724454],
            radius: 0.5666570827217474,
        },
        strokes: vec![
            StrokeInput {
                family: Family::U,
                points: line(13, 0.0),
            },
            StrokeInput {
                family: Family::V,
                // Off the grid: kept exactly as f64s.
                points: vec![[0.123456789, 1.0 / 3.0, -2.5e-7], [1e-300, 5.0, 0.1]],
            },
        ],
        features: vec![curve, plain],
        view: Some(View {
            yaw: 1.1f32 as f64,
            pitch: 0.1,
            distance: 3.952211618423462,
            target: [0.0, 1.11f32 as f64, 0.0],
        }),
        ..Session::default()
    };
    let second = Patch {
        meta: PatchMeta {
            name: "Back ridges ✓".into(),
            enabled: false,
            curl_reduction: false,
        },
        design: Session {
            region: RegionSpec::Faces(vec![7, 3, 4_000_000_000, 0]),
            ..Session::default()
        },
    };
    let third = Patch {
        design: Session {
            region: RegionSpec::Rings {
                seed: [1.0, 2.0, 3.0],
                rings: 12,
            },
            ..Session::default()
        },
        ..Patch::default()
    };
    let design = Session {
        mesh: None,
        view: None,
        ..first.clone()
    };
    first.with_patches(
        vec![
            Patch {
                meta: PatchMeta::default(),
                design,
            },
            second,
            third,
        ],
        1,
    )
}

use crate::session::{Patch, PatchMeta};

#[test]
fn every_value_round_trips_exactly() {
    let step = grid_step(2.5).expect("ok");
    let s = rich(step);
    assert_eq!(s.patch_count(), 3);
    let bytes = encode(&s, step);
    let back = decode(&bytes).expect("reads back");
    assert_eq!(back, s);
    assert_eq!(unpack(&pack(&s, step)).expect("unpacks"), s);
    let text = link_text(&s, step);
    assert_eq!(parse_link(&text).expect("the text reads back"), s);
    // Encoding with another step changes the size, never the design.
    let other = encode(&s, step / 8.0);
    assert_eq!(decode(&other).expect("reads back"), s);
}

#[test]
fn a_one_patch_design_reads_back_as_one() {
    let step = grid_step(1.0).expect("ok");
    let s = rich(step).patch_list().remove(0).design;
    let back = decode(&encode(&s, step)).expect("ok");
    assert_eq!(back, s);
    assert_eq!(back.patch_count(), 1);
}

#[test]
fn points_on_the_grid_take_a_byte_or_two_per_coordinate_and_others_eight() {
    let step = grid_step(2.0).expect("ok");
    let mut smooth: Vec<[f64; 3]> = (0..200)
        .map(|i| {
            let t = i as f64 / 199.0;
            [0.5 * libm::cos(t), t, 0.3 * libm::sin(2.0 * t)]
        })
        .collect();
    let raw = Session {
        strokes: vec![StrokeInput {
            family: Family::U,
            points: smooth.clone(),
        }],
        ..Session::default()
    };
    let raw_len = encode(&raw, step).len();
    assert!(
        raw_len > 200 * 24,
        "off the grid: full f64s ({raw_len} bytes)"
    );
    snap_points(&mut smooth, step);
    let on = Session {
        strokes: vec![StrokeInput {
            family: Family::U,
            points: smooth,
        }],
        ..Session::default()
    };
    let on_len = encode(&on, step).len();
    assert!(
        on_len < 200 * 3 + 30,
        "on the grid: {on_len} bytes for 200 samples"
    );
    assert_eq!(decode(&encode(&on, step)).expect("ok"), on);
}

#[test]
fn the_grid_step_is_a_power_of_two_of_the_models_size() {
    for d in [1e-6, 0.37, 1.0, 2.5, 4.0, 1234.5, 1e20] {
        let s = grid_step(d).expect("ok");
        assert_eq!(s.to_bits() & ((1 << 52) - 1), 0, "a power of two");
        assert!(s >= d / 65536.0 && s < 2.0 * d / 65536.0, "{d}: {s}");
        assert_eq!(
            snap(snap(0.3 * d, s), s),
            snap(0.3 * d, s),
            "snapping twice changes nothing"
        );
        assert!((snap(0.3 * d, s) - 0.3 * d).abs() <= s / 2.0);
    }
    assert_eq!(grid_step(0.0), None);
    assert_eq!(grid_step(f64::NAN), None);
    assert_eq!(snap(1e300, 1e-6), 1e300, "too large to move");
}

#[test]
fn base64url_round_trips_and_refuses_other_characters() {
    for n in 0..40 {
        let bytes: Vec<u8> = (0..n).map(|i| (i * 37 + 11) as u8).collect();
        let t = base64url(&bytes);
        assert!(t
            .bytes()
            .all(|c| c.is_ascii_alphanumeric() || c == b'-' || c == b'_'));
        assert_eq!(from_base64url(&t).expect("ok"), bytes);
    }
    assert_eq!(base64url(b"\xfb\xff"), "-_8");
    assert!(from_base64url("ab+c")
        .expect_err("refused")
        .contains("do not belong"));
    assert!(from_base64url("abcde").is_err(), "one character too many");
}

#[test]
fn damaged_and_hostile_links_give_a_message() {
    let step = grid_step(2.5).expect("ok");
    let bytes = encode(&rich(step), step);
    // Every cut of a good link is refused (none panics).
    for n in 0..bytes.len() {
        assert!(
            decode(&bytes[..n]).is_err(),
            "cut at {n} of {}",
            bytes.len()
        );
    }
    // Every single-byte change either reads (a different but valid design) or is refused.
    for i in 0..bytes.len() {
        for v in [0u8, 1, 2, 3, 5, 0x7f, 0x80, 0xff] {
            let mut b = bytes.clone();
            b[i] = v;
            if let Ok(s) = decode(&b) {
                assert_eq!(decode(&encode(&s, step)).expect("ok"), s, "byte {i} = {v}");
            }
        }
    }
    let mut longer = bytes.clone();
    longer.push(0);
    assert!(decode(&longer).is_err(), "bytes after the design");
    assert!(decode(&[9])
        .expect_err("refused")
        .contains("newer Streamform"));
    assert!(unpack(&[9, 1, 2])
        .expect_err("refused")
        .contains("newer Streamform"));
    assert!(unpack(&[]).is_err() && unpack(&[0]).is_err() && unpack(&[1]).is_err());
    let packed = pack(&rich(step), step);
    for n in 0..packed.len() {
        assert!(unpack(&packed[..n]).is_err(), "a packed link cut at {n}");
    }
    // A deflate bomb (a body past the limit) is refused, not inflated.
    let bomb = {
        let mut b = vec![1u8];
        b.extend(miniz_oxide::deflate::compress_to_vec(
            &vec![0u8; MAX_BODY + 1],
            10,
        ));
        b
    };
    assert!(unpack(&bomb).expect_err("refused").contains("too large"));
    // A count far beyond the bytes there are is refused before anything is allocated.
    let huge = [1, 0, 0, 0, 0xff, 0xff, 0xff, 0xff, 0x0f];
    assert!(decode(&huge).is_err());
    assert!(parse_link("s=abc")
        .expect_err("refused")
        .contains("does not hold"));
    assert!(parse_link("z=!!")
        .expect_err("refused")
        .contains("do not belong"));
}

#[test]
fn values_a_file_refuses_are_refused_in_a_link_too() {
    let step = grid_step(2.5).expect("ok");
    let mut s = rich(step).patch_list().remove(0).design;
    s.features[0].width = Some(1e300);
    assert!(decode(&encode(&s, step))
        .expect_err("refused")
        .contains("width"));
    let mut s = rich(step).patch_list().remove(0).design;
    s.strokes[1].points[0][0] = f64::NAN;
    assert!(decode(&encode(&s, step))
        .expect_err("refused")
        .contains("points"));
    let mut s = rich(step).patch_list().remove(0).design;
    s.features[0].height_scale = -1.0;
    assert!(decode(&encode(&s, step))
        .expect_err("refused")
        .contains("height_scale"));
}
