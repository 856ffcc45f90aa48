//! The colour map of particle speeds: viridis.
//!
//! Viridis (van der Walt and Smith, matplotlib's default since 2.0) runs from dark purple
//! through teal to yellow. Its lightness rises steadily, so a faster particle is always a
//! lighter one, also in grey print and for the common colour-vision deficiencies, and it is
//! saturated everywhere, which keeps particles apart from the grey bodies. It is taken
//! here as its nine published key colours at `t = 0, 1/8, ..., 1`, joined linearly in sRGB.

/// Viridis at `t = k / 8`, sRGB.
const KEYS: [[u8; 3]; 9] = [
    [0x44, 0x01, 0x54],
    [0x47, 0x2d, 0x7b],
    [0x3b, 0x52, 0x8b],
    [0x2c, 0x72, 0x8e],
    [0x21, 0x91, 0x8c],
    [0x28, 0xae, 0x80],
    [0x5e, 0xc9, 0x62],
    [0xad, 0xdc, 0x30],
    [0xfd, 0xe7, 0x25],
];

/// The colour of `t` in `[0, 1]` (clamped; NaN is 0), sRGB.
pub fn viridis(t: f64) -> [u8; 3] {
    let t = if t.is_nan() { 0.0 } else { t.clamp(0.0, 1.0) };
    let x = t * (KEYS.len() - 1) as f64;
    let k = (x.floor() as usize).min(KEYS.len() - 2);
    let f = x - k as f64;
    let (a, b) = (KEYS[k], KEYS[k + 1]);
    std::array::from_fn(|c| (a[c] as f64 + f * (b[c] as f64 - a[c] as f64)).round() as u8)
}

/// The key positions and colours, for a legend's gradient.
pub fn stops() -> impl Iterator<Item = (f32, [u8; 3])> {
    KEYS.iter()
        .enumerate()
        .map(|(k, &c)| (k as f32 / (KEYS.len() - 1) as f32, c))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_ends_and_keys_are_exact_and_between_is_between() {
        assert_eq!(viridis(0.0), KEYS[0]);
        assert_eq!(viridis(1.0), KEYS[8]);
        assert_eq!(viridis(0.5), KEYS[4]);
        assert_eq!(viridis(-3.0), KEYS[0]);
        assert_eq!(viridis(f64::NAN), KEYS[0]);
        assert_eq!(viridis(7.0), KEYS[8]);
        let mid = viridis(1.0 / 16.0);
        for c in 0..3 {
            let (lo, hi) = (KEYS[0][c].min(KEYS[1][c]), KEYS[0][c].max(KEYS[1][c]));
            assert!((lo..=hi).contains(&mid[c]), "{mid:?}");
        }
    }

    #[test]
    fn lightness_rises_with_speed() {
        let luma = |c: [u8; 3]| 0.2126 * c[0] as f64 + 0.7152 * c[1] as f64 + 0.0722 * c[2] as f64;
        let mut last = -1.0;
        for k in 0..=64 {
            let l = luma(viridis(k as f64 / 64.0));
            assert!(l > last, "at {k}: {l} after {last}");
            last = l;
        }
    }
}
