//! Plots checked pixel by pixel: a dense trace drawn solid with its peaks,
//! the reference black on top, confidence bands, a robust Pareto set's
//! error bars.

use std::path::{Path, PathBuf};

use crate::report::plots::{lines_plot, pareto_scatter, Series, PALETTE};

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("isdlab-outputs-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// An RGB image: width, height, pixels row by row.
struct Image {
    w: usize,
    h: usize,
    px: Vec<[u8; 3]>,
}

impl Image {
    fn read(path: &Path) -> Image {
        let decoder = png::Decoder::new(std::fs::File::open(path).expect("png"));
        let mut reader = decoder.read_info().expect("png header");
        let mut buf = vec![0; reader.output_buffer_size()];
        let info = reader.next_frame(&mut buf).expect("png frame");
        let channels = info.color_type.samples();
        let px = buf[..info.buffer_size()]
            .chunks(channels)
            .map(|c| [c[0], c[1], c[2]])
            .collect();
        Image {
            w: info.width as usize,
            h: info.height as usize,
            px,
        }
    }

    fn at(&self, x: usize, y: usize) -> [u8; 3] {
        self.px[y * self.w + x]
    }

    /// Pixels within `tol` of `c` in every channel.
    fn count(&self, c: [u8; 3], tol: u8) -> usize {
        self.px.iter().filter(|p| close(**p, c, tol)).count()
    }
}

fn close(p: [u8; 3], c: [u8; 3], tol: u8) -> bool {
    p.iter().zip(c).all(|(a, b)| a.abs_diff(b) <= tol)
}

fn rgb(c: plotters::style::RGBColor) -> [u8; 3] {
    [c.0, c.1, c.2]
}
#[test]
fn a_dense_trace_is_drawn_solid_and_keeps_its_peaks() {
    // 200 000 samples of five sine periods with a fast ripple (about three
    // cycles per pixel column, as a road-driven acceleration has) on 900
    // pixels, with and without a one-sample spike. Drawn sample by sample
    // as a thick line this renders as hollow outlines: 43 of 716 columns
    // unbroken.
    let dir = tmp("dense");
    let trace = |spike: bool| -> Vec<(f64, f64)> {
        (0..200_000)
            .map(|k| {
                let x = k as f64 / 200_000.0;
                let y = (std::f64::consts::TAU * 5.0 * x).sin()
                    + 0.3 * (std::f64::consts::TAU * 3001.0 * x).sin();
                (x, if spike && k == 123_456 { 4.0 } else { y })
            })
            .collect()
    };
    let blue = rgb(PALETTE[0]);
    let mut peaks = Vec::new();
    for spike in [false, true] {
        let path = dir.join(format!("spike-{spike}.png"));
        let series = [Series {
            name: "trace".into(),
            points: trace(spike),
            ..Series::default()
        }];
        lines_plot(&path, "dense", "x", "y", &series, false).expect("plot");
        let img = Image::read(&path);
        // Every column the trace crosses holds one unbroken run of its
        // colour: a line, not a hollow outline.
        let (mut columns, mut solid) = (0, 0);
        let mut tops = Vec::new();
        for x in 0..img.w {
            let rows: Vec<usize> = (0..img.h)
                .filter(|&y| close(img.at(x, y), blue, 40))
                .collect();
            if rows.is_empty() {
                continue;
            }
            tops.push(rows[0]);
            columns += 1;
            if rows.windows(2).all(|w| w[1] == w[0] + 1) {
                solid += 1;
            }
        }
        assert!(columns > 600, "the trace spans the plot: {columns} columns");
        assert!(
            solid as f64 >= 0.97 * columns as f64,
            "{solid} of {columns} columns unbroken (spike {spike})"
        );
        // The columns that reach the top of the drawn data.
        let top = *tops.iter().min().unwrap();
        peaks.push(tops.iter().filter(|&&t| t <= top + 5).count());
    }
    // Without the spike the five crests reach the top, many columns wide;
    // with it (three times the trace's amplitude) only the spike's own
    // column or two do: its one sample is drawn, joined to the trace.
    assert!(peaks[0] >= 20, "{} columns at the crests", peaks[0]);
    assert!(
        (1..=3).contains(&peaks[1]),
        "{} columns at the spike",
        peaks[1]
    );
    // A dense flat trace (a steer angle that stays 0) is drawn too.
    let path = dir.join("flat.png");
    let flat = [Series {
        name: "flat".into(),
        points: (0..100_000).map(|k| (k as f64, 0.0)).collect(),
        ..Series::default()
    }];
    lines_plot(&path, "flat", "x", "y", &flat, false).expect("plot");
    let img = Image::read(&path);
    let columns = (0..img.w)
        .filter(|&x| (0..img.h).any(|y| close(img.at(x, y), blue, 40)))
        .count();
    assert!(columns > 600, "the flat trace spans {columns} columns");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_reference_is_black_and_on_top_and_bands_are_shaded() {
    let dir = tmp("reference");
    let line: Vec<(f64, f64)> = (0..=50).map(|k| (k as f64, 0.2)).collect();
    let path = dir.join("ref.png");
    let series = [
        Series {
            name: "passive".into(),
            points: line.clone(),
            dashed: true,
            ..Series::default()
        },
        Series {
            name: "L6".into(),
            points: line.clone(),
            band: line.iter().map(|&(x, y)| (x, y - 0.05, y + 0.05)).collect(),
            ..Series::default()
        },
        Series {
            name: "L4".into(),
            points: line.iter().map(|&(x, y)| (x, y + 0.1)).collect(),
            ..Series::default()
        },
    ];
    lines_plot(&path, "reference", "x", "y", &series, false).expect("plot");
    let img = Image::read(&path);
    // The dashed passive line lies exactly on L6's: its dashes, drawn
    // last, stay black over the blue.
    let black_on_line = (0..img.w)
        .filter(|&x| (0..img.h).any(|y| close(img.at(x, y), [0, 0, 0], 30)))
        .count();
    assert!(black_on_line > 300, "{black_on_line} columns show black");
    // L6's band: its colour at 18 % on white, over a wide area.
    let c = PALETTE[0];
    let tint = |v: u8| (0.18 * v as f64 + 0.82 * 255.0).round() as u8;
    let band = img.count([tint(c.0), tint(c.1), tint(c.2)], 4);
    assert!(band > 5_000, "{band} band pixels");
    // L4 keeps the second colour of the palette (passive takes none).
    assert!(img.count(rgb(PALETTE[1]), 20) > 500);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_robust_pareto_set_carries_its_error_bars() {
    let dir = tmp("pareto");
    let names: Vec<String> = ["a", "b", "c"].iter().map(|s| s.to_string()).collect();
    let points: Vec<Vec<f64>> = (0..10)
        .map(|k| vec![1.0 + 0.1 * k as f64, 2.0 - 0.1 * k as f64, 3.0])
        .collect();
    let errors: Vec<Vec<f64>> = points.iter().map(|_| vec![0.2, 0.2, 0.2]).collect();
    // Red at 30 % on white: the bars' tint.
    let tint = [255, 179, 179];
    let mut counts = Vec::new();
    for (name, e) in [("plain", &[][..]), ("bars", &errors[..])] {
        let path = dir.join(format!("{name}.png"));
        pareto_scatter(&path, "robust", &names, &[], &points, e, None, None).expect("plot");
        counts.push(Image::read(&path).count(tint, 6));
    }
    assert!(counts[0] < 50, "no bars without errors: {}", counts[0]);
    assert!(counts[1] > 1_000, "{} bar pixels", counts[1]);
    let _ = std::fs::remove_dir_all(&dir);
}
