//! Metrics of a run: force reflection ratio, velocity statistics, overshoot, passivity
//! indices, bounded/diverging verdict. Every function returns `None` rather than a NaN when
//! its window holds no usable sample.

/// A time window `[start, end)` in seconds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Window {
    /// Start (s), inclusive.
    pub start: f64,
    /// End (s), exclusive.
    pub end: f64,
}

impl Window {
    /// `[start, end)`.
    pub fn new(start: f64, end: f64) -> Self {
        Self { start, end }
    }

    /// Indices of the samples of `t` inside the window.
    pub(crate) fn indices<'a>(&'a self, t: &'a [f64]) -> impl Iterator<Item = usize> + 'a {
        t.iter()
            .enumerate()
            .filter(move |(_, ti)| **ti >= self.start && **ti < self.end)
            .map(|(i, _)| i)
    }
}

/// Mean of `|x|` over the window.
pub fn mean_abs(t: &[f64], x: &[f64], w: Window) -> Option<f64> {
    let (mut s, mut n) = (0.0, 0usize);
    for i in w.indices(t) {
        if x[i].is_finite() {
            s += x[i].abs();
            n += 1;
        }
    }
    (n > 0).then(|| s / n as f64)
}

/// Peak of `|x|` over the window.
pub fn peak_abs(t: &[f64], x: &[f64], w: Window) -> Option<f64> {
    let mut p: Option<f64> = None;
    for i in w.indices(t) {
        if x[i].is_finite() {
            p = Some(p.map_or(x[i].abs(), |q: f64| q.max(x[i].abs())));
        }
    }
    p
}

/// Force reflection ratio `mean|f_mod| / mean|f_th|` (\[mtdpc\], Table II, as docs/references.md
/// reads the mangled formula).
pub fn force_reflection_ratio(t: &[f64], f_mod: &[f64], f_th: &[f64], w: Window) -> Option<f64> {
    let num = mean_abs(t, f_mod, w)?;
    let den = mean_abs(t, f_th, w)?;
    (den > 1e-12).then(|| num / den)
}

/// Passivity index `int f v / int v v` over the window (N s/m) with samples held for `dt`.
pub fn passivity_index(t: &[f64], f: &[f64], v: &[f64], w: Window) -> Option<f64> {
    let (mut e, mut x) = (0.0, 0.0);
    for i in w.indices(t) {
        if f[i].is_finite() && v[i].is_finite() {
            e += f[i] * v[i];
            x += v[i] * v[i];
        }
    }
    (x > 1e-15).then(|| e / x)
}

/// Overshoot of the peak after a switch over the steady peak: `peak_after / peak_steady - 1`.
pub fn overshoot(peak_after: Option<f64>, peak_steady: Option<f64>) -> Option<f64> {
    match (peak_after, peak_steady) {
        (Some(a), Some(s)) if s > 1e-12 => Some(a / s - 1.0),
        _ => None,
    }
}

/// Whether a run stayed bounded: it never crossed the divergence speed, and the envelope of
/// its last `tail` seconds did not grow by more than `growth` over the `tail` before.
pub fn bounded(t: &[f64], v: &[f64], end: f64, diverged: bool, tail: f64, growth: f64) -> bool {
    if diverged {
        return false;
    }
    let last = peak_abs(t, v, Window::new(end - tail, end + 1e-9));
    let before = peak_abs(t, v, Window::new(end - 2.0 * tail, end - tail));
    match (last, before) {
        (Some(l), Some(b)) => l <= growth * b.max(1e-9),
        _ => true,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn window_statistics() {
        let t: Vec<f64> = (0..10).map(|i| i as f64).collect();
        let x: Vec<f64> = (0..10)
            .map(|i| if i % 2 == 0 { -1.0 } else { 3.0 })
            .collect();
        assert_eq!(mean_abs(&t, &x, Window::new(0.0, 4.0)), Some(2.0));
        assert_eq!(peak_abs(&t, &x, Window::new(0.0, 1.0)), Some(1.0));
        assert_eq!(mean_abs(&t, &x, Window::new(20.0, 30.0)), None);
        let half: Vec<f64> = x.iter().map(|v| v / 2.0).collect();
        assert_eq!(
            force_reflection_ratio(&t, &half, &x, Window::new(0.0, 10.0)),
            Some(0.5)
        );
        assert_eq!(overshoot(Some(3.0), Some(1.0)), Some(2.0));
        assert_eq!(overshoot(Some(3.0), None), None);
    }

    #[test]
    fn growing_envelope_is_not_bounded() {
        let t: Vec<f64> = (0..3000).map(|i| i as f64 * 0.01).collect();
        let grow: Vec<f64> = t
            .iter()
            .map(|&s| (0.3 * s).exp() * (5.0 * s).sin())
            .collect();
        let steady: Vec<f64> = t.iter().map(|&s| (5.0 * s).sin()).collect();
        assert!(!bounded(&t, &grow, 30.0, false, 10.0, 1.5));
        assert!(bounded(&t, &steady, 30.0, false, 10.0, 1.5));
        assert!(!bounded(&t, &steady, 30.0, true, 10.0, 1.5));
    }
}
