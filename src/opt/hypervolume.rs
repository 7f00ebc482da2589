//! Exact hypervolume of a set of points (minimisation) against a reference
//! point, for 2 and 3 objectives. Points that do not dominate the reference
//! point strictly contribute nothing.

/// Hypervolume of `points` against `reference`; `None` for more than 3
/// objectives.
pub(crate) fn hypervolume(points: &[Vec<f64>], reference: &[f64]) -> Option<f64> {
    let m = reference.len();
    let pts: Vec<&Vec<f64>> = points
        .iter()
        .filter(|p| p.len() == m && p.iter().zip(reference).all(|(a, r)| a.is_finite() && a < r))
        .collect();
    match m {
        1 => Some(pts.iter().map(|p| reference[0] - p[0]).fold(0.0, f64::max)),
        2 => Some(hv2(
            pts.iter().map(|p| [p[0], p[1]]).collect(),
            [reference[0], reference[1]],
        )),
        3 => Some(hv3(
            pts.iter().map(|p| [p[0], p[1], p[2]]).collect(),
            [reference[0], reference[1], reference[2]],
        )),
        _ => None,
    }
}

/// 2-D: sort by f1, sweep keeping the best f2 so far.
fn hv2(mut pts: Vec<[f64; 2]>, r: [f64; 2]) -> f64 {
    pts.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    let mut area = 0.0;
    let mut best_f2 = r[1];
    for p in pts {
        if p[1] < best_f2 {
            area += (r[0] - p[0]) * (best_f2 - p[1]);
            best_f2 = p[1];
        }
    }
    area
}

/// 3-D: slices along f3; each slab's area is the 2-D hypervolume of the
/// points at or below it.
fn hv3(mut pts: Vec<[f64; 3]>, r: [f64; 3]) -> f64 {
    pts.sort_by(|a, b| a[2].total_cmp(&b[2]));
    let mut vol = 0.0;
    for i in 0..pts.len() {
        let z_top = if i + 1 < pts.len() {
            pts[i + 1][2]
        } else {
            r[2]
        };
        let depth = z_top - pts[i][2];
        if depth <= 0.0 {
            continue;
        }
        let slice: Vec<[f64; 2]> = pts[..=i].iter().map(|p| [p[0], p[1]]).collect();
        vol += hv2(slice, [r[0], r[1]]) * depth;
    }
    vol
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn boxes_add_up() {
        let hv = hypervolume(&[vec![0.0, 1.0], vec![1.0, 0.0]], &[2.0, 2.0]).unwrap();
        assert!((hv - 3.0).abs() < 1e-12);
        let hv = hypervolume(&[vec![0.0, 0.0, 0.0]], &[1.0, 2.0, 3.0]).unwrap();
        assert!((hv - 6.0).abs() < 1e-12);
        let hv = hypervolume(
            &[vec![0.0, 0.0, 1.0], vec![0.5, 0.5, 0.0]],
            &[1.0, 1.0, 2.0],
        )
        .unwrap();
        // Box A: 1×1×1 (z from 1 to 2), box B: 0.5×0.5×2; overlap 0.5×0.5×1.
        assert!((hv - (1.0 + 0.5 - 0.25)).abs() < 1e-12, "{hv}");
        // Dominated and out-of-reference points change nothing.
        let hv = hypervolume(
            &[
                vec![0.0, 1.0],
                vec![1.0, 0.0],
                vec![1.5, 1.5],
                vec![3.0, -1.0],
            ],
            &[2.0, 2.0],
        )
        .unwrap();
        assert!((hv - 3.0).abs() < 1e-12);
    }
}
