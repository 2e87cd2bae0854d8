//! The millisecond clock of the stage timings ([`crate::design::Timings`],
//! [`crate::feature::FeatureTimings`]).

static CLOCK: std::sync::OnceLock<fn() -> f64> = std::sync::OnceLock::new();

/// Sets the millisecond clock used for the stage timings (the web crate passes
/// `performance.now`; wasm32 has no clock without web APIs). Natively a monotonic clock is the
/// default.
pub fn set_clock(clock: fn() -> f64) {
    let _ = CLOCK.set(clock);
}

/// Milliseconds from the settable clock (a monotonic clock natively by default).
pub fn now() -> f64 {
    if let Some(c) = CLOCK.get() {
        return c();
    }
    #[cfg(not(target_arch = "wasm32"))]
    {
        use std::sync::OnceLock;
        static START: OnceLock<std::time::Instant> = OnceLock::new();
        START
            .get_or_init(std::time::Instant::now)
            .elapsed()
            .as_secs_f64()
            * 1e3
    }
    #[cfg(target_arch = "wasm32")]
    {
        0.0
    }
}
