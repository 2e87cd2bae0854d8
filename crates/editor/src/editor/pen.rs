//! Pen input: the pressure a stroke uses, how it scales and varies a feature's width, and the
//! recorded pointer samples.

use streamform_solver::clock;

/// The pressure a stroke uses at one pointer event: the pen's, else 0.5 (mid pressure).
pub(super) fn pen_pressure(device: &str, pressure: Option<f32>) -> f64 {
    match pressure {
        Some(p) if device == "pen" && p.is_finite() => p.clamp(0.0, 1.0) as f64,
        _ => 0.5,
    }
}

/// A pen's mean pressure over a stroke scales a new feature's width: 0.5 + mean, so from 0.5x
/// (lightest) to 1.5x (full pressure), and 1x at mid pressure and for a mouse or touch.
pub(super) fn width_scale(device: &str, samples: &[[f64; 4]]) -> f64 {
    if device != "pen" || samples.is_empty() {
        return 1.0;
    }
    let mean = samples.iter().map(|s| s[2]).sum::<f64>() / samples.len() as f64;
    0.5 + mean.clamp(0.0, 1.0)
}

/// How a pen's pressure varies a feature's width along its stroke: factors of the width at the
/// mean pressure ([`width_scale`]) at 16 points spaced evenly by the stroke's length on screen,
/// each from the mean pressure over its stretch (a stretch without samples takes its
/// neighbour's). Empty for other devices, and when the factors stay within 5% of each other.
pub(super) fn width_profile(device: &str, samples: &[[f64; 4]]) -> Vec<f64> {
    const POINTS: usize = 16;
    if device != "pen" || samples.len() < 2 {
        return Vec::new();
    }
    let mut at = Vec::with_capacity(samples.len());
    let mut len = 0.0;
    for (k, s) in samples.iter().enumerate() {
        if k > 0 {
            let p = samples[k - 1];
            len += libm::hypot(s[0] - p[0], s[1] - p[1]);
        }
        at.push(len);
    }
    if !(len > 0.0) {
        return Vec::new();
    }
    let mut sum = [0.0; POINTS];
    let mut count = [0usize; POINTS];
    for (s, l) in samples.iter().zip(&at) {
        let k = ((l / len * POINTS as f64) as usize).min(POINTS - 1);
        sum[k] += s[2].clamp(0.0, 1.0);
        count[k] += 1;
    }
    let mut mean: Vec<Option<f64>> = (0..POINTS)
        .map(|k| (count[k] > 0).then(|| sum[k] / count[k] as f64))
        .collect();
    for k in 1..POINTS {
        if mean[k].is_none() {
            mean[k] = mean[k - 1];
        }
    }
    for k in (0..POINTS - 1).rev() {
        if mean[k].is_none() {
            mean[k] = mean[k + 1];
        }
    }
    let base = width_scale(device, samples);
    let factors: Vec<f64> = mean
        .iter()
        .map(|p| (0.5 + p.unwrap_or(0.5)) / base)
        .collect();
    let (lo, hi) = factors
        .iter()
        .fold((f64::INFINITY, 0.0f64), |m, &f| (m.0.min(f), m.1.max(f)));
    if hi <= 1.05 * lo {
        return Vec::new();
    }
    factors
}

/// One recorded pointer sample, rounded to what the devices resolve (1/100 pixel, 1/1000 of
/// pressure, 1/10 ms) so sessions and share links stay compact. Pressure is in [0, 1]; 0.5 (the
/// browsers' value for a pressed mouse button) when the device reports none.
pub(super) fn sample(x: f32, y: f32, pressure: Option<f32>, t: f64) -> [f64; 4] {
    let round = |v: f64, step: f64| (v / step).round() * step;
    let p = pressure
        .filter(|p| p.is_finite())
        .map_or(0.5, |p| p.clamp(0.0, 1.0) as f64);
    [
        round(x as f64, 0.01),
        round(y as f64, 0.01),
        round(p, 0.001),
        round(t.max(0.0), 0.1),
    ]
}

/// An event's time stamp when it has a finite one, else the present time (milliseconds).
pub(super) fn event_time(time: Option<f64>) -> f64 {
    time.filter(|t| t.is_finite()).unwrap_or_else(clock::now)
}
