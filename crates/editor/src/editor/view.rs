//! The range a saved view (a session's camera) must be in to be shown.

use crate::session::View;

/// Why a saved view cannot be shown on a model with bounding box `bbox`, if it cannot: angles
/// beyond a million radians, a target more than a million model sizes from the model, or an eye
/// distance outside 1e-12 .. 1e6 model sizes (single precision loses the view past those).
pub fn view_problem(v: &View, bbox: Option<([f64; 3], [f64; 3])>) -> Option<String> {
    let finite = |x: f64| x.is_finite();
    if !(finite(v.yaw) && finite(v.pitch) && v.yaw.abs() <= 1e6 && v.pitch.abs() <= 1e6) {
        return Some("its angles are out of range".into());
    }
    let (lo, hi) = bbox?;
    let size = (0..3)
        .map(|k| (hi[k] - lo[k]).powi(2))
        .sum::<f64>()
        .sqrt()
        .max(f64::MIN_POSITIVE);
    let centre: Vec<f64> = (0..3).map(|k| 0.5 * (lo[k] + hi[k])).collect();
    let off = (0..3)
        .map(|k| (v.target[k] - centre[k]).powi(2))
        .sum::<f64>()
        .sqrt();
    if !(off <= 1e6 * size) {
        return Some("it looks at a point far away from the model".into());
    }
    if !(v.distance >= 1e-12 * size && v.distance <= 1e6 * size) {
        return Some("its distance to the model is out of range".into());
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    fn view(yaw: f64, distance: f64, target: [f64; 3]) -> View {
        View {
            yaw,
            pitch: 0.2,
            distance,
            target,
        }
    }

    #[test]
    fn views_out_of_the_models_range_are_refused() {
        let bbox = Some(([0.0; 3], [1.0, 1.0, 1.0]));
        assert_eq!(view_problem(&view(0.5, 3.0, [0.5; 3]), bbox), None);
        assert!(view_problem(&view(1e308, 3.0, [0.5; 3]), bbox).is_some());
        assert!(view_problem(&view(0.5, 1e-300, [0.5; 3]), bbox).is_some());
        assert!(view_problem(&view(0.5, 1e308, [0.5; 3]), bbox).is_some());
        assert!(view_problem(&view(0.5, 3.0, [1e39, 0.0, 0.0]), bbox).is_some());
        assert!(view_problem(&view(0.5, f64::NAN, [0.5; 3]), bbox).is_some());
    }
}
