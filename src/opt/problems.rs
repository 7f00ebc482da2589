//! Standard benchmark problems for validating the optimiser: ZDT1–3 (30
//! variables), DTLZ2 (3 objectives, 12 variables) and the constrained BNH,
//! TNK and OSY, with the constraint scaling of pymoo (so that violations are
//! comparable) and their hypervolume reference points.

use super::{Evaluated, OptError, Problem};

/// The benchmark problems by name.
pub(crate) const BENCHMARK_NAMES: [&str; 7] =
    ["zdt1", "zdt2", "zdt3", "dtlz2", "bnh", "tnk", "osy"];

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Benchmark {
    Zdt1,
    Zdt2,
    Zdt3,
    Dtlz2,
    Bnh,
    Tnk,
    Osy,
}

impl Benchmark {
    pub fn from_name(name: &str) -> Result<Benchmark, OptError> {
        Ok(match name.to_ascii_lowercase().as_str() {
            "zdt1" => Benchmark::Zdt1,
            "zdt2" => Benchmark::Zdt2,
            "zdt3" => Benchmark::Zdt3,
            "dtlz2" => Benchmark::Dtlz2,
            "bnh" => Benchmark::Bnh,
            "tnk" => Benchmark::Tnk,
            "osy" => Benchmark::Osy,
            _ => {
                return Err(OptError::Setting {
                    field: "--problem".into(),
                    value: name.into(),
                    allowed: BENCHMARK_NAMES.join(", "),
                })
            }
        })
    }

    pub(crate) fn name(&self) -> &'static str {
        match self {
            Benchmark::Zdt1 => "zdt1",
            Benchmark::Zdt2 => "zdt2",
            Benchmark::Zdt3 => "zdt3",
            Benchmark::Dtlz2 => "dtlz2",
            Benchmark::Bnh => "bnh",
            Benchmark::Tnk => "tnk",
            Benchmark::Osy => "osy",
        }
    }

    pub(crate) fn n_var(&self) -> usize {
        match self {
            Benchmark::Zdt1 | Benchmark::Zdt2 | Benchmark::Zdt3 => 30,
            Benchmark::Dtlz2 => 12,
            Benchmark::Bnh | Benchmark::Tnk => 2,
            Benchmark::Osy => 6,
        }
    }

    pub(crate) fn n_obj(&self) -> usize {
        match self {
            Benchmark::Dtlz2 => 3,
            _ => 2,
        }
    }

    /// The hypervolume reference point used for comparisons.
    pub(crate) fn reference_point(&self) -> Vec<f64> {
        match self {
            Benchmark::Zdt1 | Benchmark::Zdt2 | Benchmark::Zdt3 | Benchmark::Tnk => vec![1.1, 1.1],
            Benchmark::Dtlz2 => vec![1.1, 1.1, 1.1],
            Benchmark::Bnh => vec![140.0, 55.0],
            Benchmark::Osy => vec![0.0, 80.0],
        }
    }

    /// Evaluates one decision vector.
    pub(crate) fn eval(&self, x: &[f64]) -> Evaluated {
        use std::f64::consts::PI;
        let n = x.len();
        let (f, g) = match self {
            Benchmark::Zdt1 | Benchmark::Zdt2 | Benchmark::Zdt3 => {
                let f1 = x[0];
                let gx = 1.0 + 9.0 * x[1..].iter().sum::<f64>() / (n - 1) as f64;
                let r = f1 / gx;
                let h = match self {
                    Benchmark::Zdt1 => 1.0 - r.sqrt(),
                    Benchmark::Zdt2 => 1.0 - r * r,
                    _ => 1.0 - r.sqrt() - r * (10.0 * PI * f1).sin(),
                };
                (vec![f1, gx * h], vec![])
            }
            Benchmark::Dtlz2 => {
                let m = 3;
                let gx: f64 = x[m - 1..].iter().map(|v| (v - 0.5) * (v - 0.5)).sum();
                let a = x[0] * PI / 2.0;
                let b = x[1] * PI / 2.0;
                let s = 1.0 + gx;
                (
                    vec![s * a.cos() * b.cos(), s * a.cos() * b.sin(), s * a.sin()],
                    vec![],
                )
            }
            Benchmark::Bnh => {
                let (x1, x2) = (x[0], x[1]);
                let f1 = 4.0 * x1 * x1 + 4.0 * x2 * x2;
                let f2 = (x1 - 5.0).powi(2) + (x2 - 5.0).powi(2);
                let g1 = ((x1 - 5.0).powi(2) + x2 * x2 - 25.0) / 25.0;
                let g2 = -((x1 - 8.0).powi(2) + (x2 + 3.0).powi(2) - 7.7) / 7.7;
                (vec![f1, f2], vec![g1, g2])
            }
            Benchmark::Tnk => {
                let (x1, x2) = (x[0], x[1]);
                let g1 = -(x1 * x1 + x2 * x2 - 1.0 - 0.1 * (16.0 * (x1 / x2).atan()).cos());
                let g2 = 2.0 * ((x1 - 0.5).powi(2) + (x2 - 0.5).powi(2)) - 1.0;
                (vec![x1, x2], vec![g1, g2])
            }
            Benchmark::Osy => {
                let f1 = -(25.0 * (x[0] - 2.0).powi(2)
                    + (x[1] - 2.0).powi(2)
                    + (x[2] - 1.0).powi(2)
                    + (x[3] - 4.0).powi(2)
                    + (x[4] - 1.0).powi(2));
                let f2: f64 = x.iter().map(|v| v * v).sum();
                let g = vec![
                    -(x[0] + x[1] - 2.0) / 2.0,
                    -(6.0 - x[0] - x[1]) / 6.0,
                    -(2.0 - x[1] + x[0]) / 2.0,
                    -(2.0 - x[0] + 3.0 * x[1]) / 2.0,
                    -(4.0 - (x[2] - 3.0).powi(2) - x[3]) / 4.0,
                    -((x[4] - 3.0).powi(2) + x[5] - 4.0) / 4.0,
                ];
                (vec![f1, f2], g)
            }
        };
        Evaluated {
            f,
            g,
            extra: vec![],
        }
    }
}

impl Problem for Benchmark {
    fn name(&self) -> String {
        Benchmark::name(self).to_string()
    }
    fn var_names(&self) -> Vec<String> {
        (1..=self.n_var()).map(|i| format!("x{i}")).collect()
    }
    fn obj_names(&self) -> Vec<String> {
        (1..=self.n_obj()).map(|i| format!("f{i}")).collect()
    }
    fn n_constr(&self) -> usize {
        match self {
            Benchmark::Bnh | Benchmark::Tnk => 2,
            Benchmark::Osy => 6,
            _ => 0,
        }
    }
    fn bounds(&self) -> (Vec<f64>, Vec<f64>) {
        let n = self.n_var();
        match self {
            Benchmark::Bnh => (vec![0.0, 0.0], vec![5.0, 3.0]),
            Benchmark::Tnk => (vec![1e-12, 1e-12], vec![std::f64::consts::PI; 2]),
            Benchmark::Osy => (
                vec![0.0, 0.0, 1.0, 0.0, 1.0, 0.0],
                vec![10.0, 10.0, 5.0, 6.0, 5.0, 10.0],
            ),
            _ => (vec![0.0; n], vec![1.0; n]),
        }
    }
    fn evaluate(&mut self, xs: &[Vec<f64>]) -> Result<Vec<Evaluated>, OptError> {
        Ok(xs.iter().map(|x| self.eval(x)).collect())
    }
}

/// Points of the analytical Pareto front of ZDT1 (f2 = 1 − √f1), for IGD.
#[cfg(test)]
pub(crate) fn zdt1_front(n: usize) -> Vec<Vec<f64>> {
    (0..n)
        .map(|i| {
            let f1 = i as f64 / (n - 1).max(1) as f64;
            vec![f1, 1.0 - f1.sqrt()]
        })
        .collect()
}

/// Inverted generational distance: mean distance from each front point to
/// the nearest point of `set`.
#[cfg(test)]
pub(crate) fn igd(front: &[Vec<f64>], set: &[Vec<f64>]) -> f64 {
    if set.is_empty() {
        return f64::INFINITY;
    }
    front
        .iter()
        .map(|p| {
            set.iter()
                .map(|q| {
                    p.iter()
                        .zip(q)
                        .map(|(a, b)| (a - b) * (a - b))
                        .sum::<f64>()
                        .sqrt()
                })
                .fold(f64::INFINITY, f64::min)
        })
        .sum::<f64>()
        / front.len() as f64
}
