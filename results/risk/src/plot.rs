//! Scatter plots of two principal components, a point per planning call: green the calls of
//! episodes that succeeded, red of those that failed, thin grey lines through zero. No text: the
//! report's caption names the axes and their explained variance.

pub const SUCCESS: [u8; 3] = [26, 127, 55];
pub const FAILURE: [u8; 3] = [200, 35, 24];
const SIDE: usize = 320;
const MARGIN: usize = 12;

/// `points` as (pc1, pc2, failed); the PNG's bytes.
pub fn scatter(points: &[(f64, f64, bool)]) -> Result<Vec<u8>, String> {
    let mut rgb = vec![255u8; SIDE * SIDE * 3];
    let extent = |f: fn(&(f64, f64, bool)) -> f64| {
        let values = points.iter().map(f).filter(|v| v.is_finite());
        let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
        if lo.is_finite() && hi > lo {
            (lo, hi)
        } else {
            (-1.0, 1.0)
        }
    };
    let (x0, x1) = extent(|p| p.0);
    let (y0, y1) = extent(|p| p.1);
    let inner = (SIDE - 2 * MARGIN) as f64;
    let to_px = |x: f64, y: f64| {
        let px = MARGIN as f64 + (x - x0) / (x1 - x0) * inner;
        let py = MARGIN as f64 + (1.0 - (y - y0) / (y1 - y0)) * inner;
        (px.round() as i64, py.round() as i64)
    };
    let mut put = |x: i64, y: i64, c: [u8; 3]| {
        if (0..SIDE as i64).contains(&x) && (0..SIDE as i64).contains(&y) {
            let i = (y as usize * SIDE + x as usize) * 3;
            rgb[i..i + 3].copy_from_slice(&c);
        }
    };
    let (zx, zy) = to_px(0.0, 0.0);
    for t in 0..SIDE as i64 {
        put(zx, t, [210, 210, 210]);
        put(t, zy, [210, 210, 210]);
    }
    // Successes first, then failures: a failure among successes stays visible.
    for failed in [false, true] {
        let colour = if failed { FAILURE } else { SUCCESS };
        for &(x, y, _) in points.iter().filter(|p| p.2 == failed) {
            if !(x.is_finite() && y.is_finite()) {
                continue;
            }
            let (px, py) = to_px(x, y);
            for dx in -2..=2 {
                for dy in -2..=2 {
                    if dx * dx + dy * dy <= 5 {
                        put(px + dx, py + dy, colour);
                    }
                }
            }
        }
    }
    results::png::rgb_png(SIDE as u32, SIDE as u32, &rgb).map_err(|e| e.to_string())
}
