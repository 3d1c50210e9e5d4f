//! The training curves as a PNG: every loss term of `train_log.csv` against the step, on a log
//! scale with a grey line per decade. Colours: total black, video blue, action red, align green,
//! reconstruction orange (there is no text: the README's training section has the key).

use std::path::Path;

const WIDTH: usize = 720;
const HEIGHT: usize = 400;
const MARGIN: usize = 20;
const COLOURS: [(usize, [u8; 3]); 5] = [
    (2, [0, 0, 0]),
    (3, [30, 90, 220]),
    (4, [220, 40, 40]),
    (5, [30, 160, 60]),
    (6, [240, 140, 0]),
];

pub fn plot(log: &Path, out: &Path) -> std::io::Result<()> {
    let text = std::fs::read_to_string(log)?;
    let rows: Vec<Vec<f64>> = text
        .lines()
        .skip(1)
        // An empty field is a term that step did not compute.
        .filter_map(|l| {
            l.split(',')
                .map(|v| match v {
                    "" => Some(f64::NAN),
                    v => v.parse::<f64>().ok(),
                })
                .collect()
        })
        .collect();
    let mut rgb = vec![255u8; WIDTH * HEIGHT * 3];
    let put = |x: usize, y: usize, c: [u8; 3], rgb: &mut Vec<u8>| {
        if x < WIDTH && y < HEIGHT {
            rgb[(y * WIDTH + x) * 3..(y * WIDTH + x) * 3 + 3].copy_from_slice(&c);
        }
    };
    let positive: Vec<f64> = rows
        .iter()
        .flat_map(|r| COLOURS.iter().map(move |(i, _)| r[*i]))
        .filter(|v| *v > 0.0 && v.is_finite())
        .collect();
    if rows.len() >= 2 && !positive.is_empty() {
        let lo = positive
            .iter()
            .copied()
            .fold(f64::INFINITY, f64::min)
            .log10()
            .floor();
        let hi = positive
            .iter()
            .copied()
            .fold(f64::NEG_INFINITY, f64::max)
            .log10()
            .ceil()
            .max(lo + 1.0);
        let (w, h) = ((WIDTH - 2 * MARGIN) as f64, (HEIGHT - 2 * MARGIN) as f64);
        let last_step = rows.last().map_or(1.0, |r| r[0]).max(1.0);
        let to_xy = |step: f64, v: f64| {
            let x = MARGIN as f64 + w * step / last_step;
            let y = MARGIN as f64 + h * (hi - v.log10()) / (hi - lo);
            (x, y)
        };
        for decade in lo as i32..=hi as i32 {
            let (_, y) = to_xy(0.0, 10f64.powi(decade));
            for x in MARGIN..WIDTH - MARGIN {
                put(x, y.round() as usize, [200, 200, 200], &mut rgb);
            }
        }
        for y in MARGIN..HEIGHT - MARGIN {
            put(MARGIN, y, [120, 120, 120], &mut rgb);
        }
        for (column, colour) in COLOURS {
            let points: Vec<(f64, f64)> = rows
                .iter()
                .filter(|r| r[column] > 0.0 && r[column].is_finite())
                .map(|r| to_xy(r[0], r[column]))
                .collect();
            for pair in points.windows(2) {
                let ((x0, y0), (x1, y1)) = (pair[0], pair[1]);
                let n = ((x1 - x0).abs().max((y1 - y0).abs()).ceil() as usize).max(1);
                for i in 0..=n {
                    let f = i as f64 / n as f64;
                    put(
                        (x0 + f * (x1 - x0)).round() as usize,
                        (y0 + f * (y1 - y0)).round() as usize,
                        colour,
                        &mut rgb,
                    );
                }
            }
        }
    }
    let png = results::png::rgb_png(WIDTH as u32, HEIGHT as u32, &rgb)?;
    std::fs::write(out, png)
}
