//! NSGA-II (Deb, Pratap, Agarwal & Meyarivan 2002), evaluated one whole
//! generation per [`Problem::evaluate`] call, so that a generation is one
//! GPU batch.
//!
//! The operators and their defaults follow the reference implementation
//! pymoo 0.6.2, so that results are comparable:
//! * random initial population (generation 1), duplicates removed;
//! * binary tournament: the smaller constraint violation wins where either
//!   is infeasible, otherwise Pareto dominance, then the larger crowding
//!   distance, then a coin flip;
//! * SBX crossover (eta 15, probability 0.9 per mating, 0.5 per variable,
//!   children's values exchanged with probability 0.5), bounded;
//! * polynomial mutation (eta 20, probability 0.9 per individual,
//!   min(0.5, 1/n) per variable), bounded;
//! * offspring that duplicate a population member or one another are
//!   removed and mating repeats until the offspring are complete;
//! * survival: feasible solutions by non-dominated rank and crowding
//!   distance, then infeasible ones by constraint violation (Deb's
//!   constraint domination).
//!
//! One ChaCha8 stream drives every random choice; a checkpoint stores its
//! position, so a resumed run continues bit for bit.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::hypervolume::hypervolume;
use super::{Evaluated, OptError, Problem};

/// Algorithm settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Settings {
    pub pop_size: usize,
    /// Generations, counting the random initial population as the first.
    pub generations: usize,
    pub seed: u64,
    pub sbx_eta: f64,
    pub sbx_prob: f64,
    pub sbx_prob_var: f64,
    pub sbx_prob_exch: f64,
    pub pm_eta: f64,
    pub pm_prob: f64,
    /// Per-variable mutation probability; None: min(0.5, 1/n).
    pub pm_prob_var: Option<f64>,
    pub eliminate_duplicates: bool,
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            pop_size: 100,
            generations: 250,
            seed: 1,
            sbx_eta: 15.0,
            sbx_prob: 0.9,
            sbx_prob_var: 0.5,
            sbx_prob_exch: 1.0,
            pm_eta: 20.0,
            pm_prob: 0.9,
            pm_prob_var: None,
            eliminate_duplicates: true,
        }
    }
}

impl Settings {
    pub fn validate(&self) -> Result<(), OptError> {
        let bad = |field: &str, value: String, allowed: &str| {
            Err(OptError::Setting {
                field: field.into(),
                value,
                allowed: allowed.into(),
            })
        };
        if self.pop_size < 4 || self.pop_size > 1_000_000 {
            return bad("--pop", self.pop_size.to_string(), "4 to 1000000");
        }
        if self.generations < 1 || self.generations > 1_000_000 {
            return bad("--gens", self.generations.to_string(), "1 to 1000000");
        }
        for (name, v, lo, hi) in [
            ("sbx_eta", self.sbx_eta, 0.0, 1e4),
            ("pm_eta", self.pm_eta, 0.0, 1e4),
            ("sbx_prob", self.sbx_prob, 0.0, 1.0),
            ("sbx_prob_var", self.sbx_prob_var, 0.0, 1.0),
            ("sbx_prob_exch", self.sbx_prob_exch, 0.0, 1.0),
            ("pm_prob", self.pm_prob, 0.0, 1.0),
            ("pm_prob_var", self.pm_prob_var.unwrap_or(0.5), 0.0, 1.0),
        ] {
            if !(v.is_finite() && v >= lo && v <= hi) {
                return bad(name, v.to_string(), &format!("{lo} to {hi}"));
            }
        }
        Ok(())
    }
}

/// JSON has no infinities or NaN: checkpoints write them as the strings
/// "inf", "-inf" and "nan" so that every value round-trips exactly.
pub(crate) mod nonfinite {
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    #[derive(Serialize, Deserialize)]
    #[serde(untagged)]
    enum Repr {
        Num(f64),
        Text(String),
    }

    fn to_repr(v: f64) -> Repr {
        if v.is_finite() {
            Repr::Num(v)
        } else if v.is_nan() {
            Repr::Text("nan".into())
        } else if v > 0.0 {
            Repr::Text("inf".into())
        } else {
            Repr::Text("-inf".into())
        }
    }

    fn from_repr<E: serde::de::Error>(r: Repr) -> Result<f64, E> {
        match r {
            Repr::Num(v) => Ok(v),
            Repr::Text(t) => match t.as_str() {
                "inf" => Ok(f64::INFINITY),
                "-inf" => Ok(f64::NEG_INFINITY),
                "nan" => Ok(f64::NAN),
                other => Err(E::custom(format!("'{other}' is not a number"))),
            },
        }
    }

    pub(crate) fn serialize<S: Serializer>(v: &f64, s: S) -> Result<S::Ok, S::Error> {
        to_repr(*v).serialize(s)
    }

    pub(crate) fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        from_repr(Repr::deserialize(d)?)
    }

    pub(crate) mod vec {
        use super::*;

        pub(crate) fn serialize<S: Serializer>(v: &[f64], s: S) -> Result<S::Ok, S::Error> {
            v.iter()
                .map(|x| to_repr(*x))
                .collect::<Vec<_>>()
                .serialize(s)
        }

        pub(crate) fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<f64>, D::Error> {
            Vec::<Repr>::deserialize(d)?
                .into_iter()
                .map(from_repr)
                .collect()
        }
    }
}

/// One member of a population.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Individual {
    #[serde(with = "nonfinite::vec")]
    pub x: Vec<f64>,
    #[serde(with = "nonfinite::vec")]
    pub f: Vec<f64>,
    #[serde(with = "nonfinite::vec")]
    pub g: Vec<f64>,
    #[serde(with = "nonfinite::vec")]
    pub extra: Vec<f64>,
    /// Total constraint violation.
    #[serde(with = "nonfinite")]
    pub cv: f64,
    /// Non-dominated rank among the feasible (0 = first front); usize::MAX
    /// for infeasible members.
    pub rank: usize,
    #[serde(with = "nonfinite")]
    pub crowding: f64,
}

impl Individual {
    fn new(x: Vec<f64>, e: Evaluated) -> Individual {
        let cv = e.cv();
        Individual {
            x,
            f: e.f,
            g: e.g,
            extra: e.extra,
            cv,
            rank: usize::MAX,
            crowding: 0.0,
        }
    }
    pub(crate) fn feasible(&self) -> bool {
        self.cv <= 0.0
    }
}

/// One row of the run history.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct HistoryRow {
    pub generation: usize,
    pub evaluations: usize,
    pub feasible: usize,
    /// Hypervolume of the feasible non-dominated set (None above 3 objectives).
    pub hypervolume: Option<f64>,
}

/// Everything needed to continue a run: the checkpoint.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunState {
    pub settings: Settings,
    pub problem: String,
    /// The problem's fingerprint (configuration, road, backend).
    pub fingerprint: String,
    pub generation: usize,
    pub evaluations: usize,
    pub population: Vec<Individual>,
    pub history: Vec<HistoryRow>,
    pub reference_point: Vec<f64>,
    /// Position of the random stream (ChaCha8 word position, decimal).
    pub rng_word_pos: String,
    /// FNV-1a (64 bits, hex) of the checkpoint's JSON with this field
    /// empty: a checkpoint is trusted only when it matches.
    #[serde(default)]
    pub checksum: String,
}

/// `a` Pareto-dominates `b` (minimisation).
pub(crate) fn dominates(a: &[f64], b: &[f64]) -> bool {
    let mut strictly = false;
    for (x, y) in a.iter().zip(b) {
        if x > y {
            return false;
        }
        if x < y {
            strictly = true;
        }
    }
    strictly
}

/// Fast non-dominated sorting: fronts of indices into `f`.
pub fn non_dominated_fronts(f: &[&[f64]]) -> Vec<Vec<usize>> {
    let n = f.len();
    let mut dominated_by: Vec<Vec<usize>> = vec![Vec::new(); n];
    let mut count = vec![0usize; n];
    for i in 0..n {
        for j in (i + 1)..n {
            if dominates(f[i], f[j]) {
                dominated_by[i].push(j);
                count[j] += 1;
            } else if dominates(f[j], f[i]) {
                dominated_by[j].push(i);
                count[i] += 1;
            }
        }
    }
    let mut fronts = Vec::new();
    let mut current: Vec<usize> = (0..n).filter(|&i| count[i] == 0).collect();
    while !current.is_empty() {
        let mut next = Vec::new();
        for &i in &current {
            for &j in &dominated_by[i] {
                count[j] -= 1;
                if count[j] == 0 {
                    next.push(j);
                }
            }
        }
        next.sort_unstable();
        fronts.push(current);
        current = next;
    }
    fronts
}

/// Crowding distance of a front (pymoo's "cd"): boundary points infinite,
/// others the normalised side lengths averaged over objectives; every point
/// of a front of one or two is infinite, as in pymoo.
pub fn crowding_distance(f: &[&[f64]]) -> Vec<f64> {
    let n = f.len();
    if n <= 2 {
        return vec![f64::INFINITY; n];
    }
    let m = f[0].len();
    let mut cd = vec![0.0; n];
    for k in 0..m {
        let mut idx: Vec<usize> = (0..n).collect();
        idx.sort_by(|&a, &b| f[a][k].total_cmp(&f[b][k])); // stable, like mergesort
        let lo = f[idx[0]][k];
        let hi = f[idx[n - 1]][k];
        let norm = hi - lo;
        for (pos, &i) in idx.iter().enumerate() {
            let prev = if pos == 0 {
                f64::NEG_INFINITY
            } else {
                f[idx[pos - 1]][k]
            };
            let next = if pos + 1 == n {
                f64::INFINITY
            } else {
                f[idx[pos + 1]][k]
            };
            let (dl, dn) = if norm > 0.0 {
                ((f[i][k] - prev) / norm, (next - f[i][k]) / norm)
            } else {
                (0.0, 0.0)
            };
            cd[i] += dl + dn;
        }
    }
    cd.iter().map(|v| v / m as f64).collect()
}

/// Indices of `v` sorted descending, ties broken at random (pymoo's
/// randomized_argsort: shuffle, then a stable sort).
fn randomized_argsort_desc(v: &[f64], rng: &mut ChaCha8Rng) -> Vec<usize> {
    let mut idx = permutation(v.len(), rng);
    idx.sort_by(|&a, &b| v[b].total_cmp(&v[a]));
    idx
}

fn permutation(n: usize, rng: &mut ChaCha8Rng) -> Vec<usize> {
    let mut p: Vec<usize> = (0..n).collect();
    for i in (1..n).rev() {
        let j = rng.random_range(0..=i);
        p.swap(i, j);
    }
    p
}

/// Survival of `n` members: feasible ones by rank and crowding, then
/// infeasible ones by violation. Sets rank and crowding.
fn survive(mut pool: Vec<Individual>, n: usize, rng: &mut ChaCha8Rng) -> Vec<Individual> {
    let (mut feas, mut infeas): (Vec<Individual>, Vec<Individual>) =
        pool.drain(..).partition(|i| i.feasible());
    let mut survivors: Vec<Individual> = Vec::with_capacity(n);
    if !feas.is_empty() {
        let n_feas = n.min(feas.len());
        let fronts = {
            let f: Vec<&[f64]> = feas.iter().map(|i| i.f.as_slice()).collect();
            non_dominated_fronts(&f)
        };
        let mut chosen: Vec<usize> = Vec::new();
        for (rank, front) in fronts.iter().enumerate() {
            if chosen.len() >= n_feas {
                break;
            }
            let cd = {
                let f: Vec<&[f64]> = front.iter().map(|&i| feas[i].f.as_slice()).collect();
                crowding_distance(&f)
            };
            for (j, &i) in front.iter().enumerate() {
                feas[i].rank = rank;
                feas[i].crowding = cd[j];
            }
            if chosen.len() + front.len() > n_feas {
                let keep = n_feas - chosen.len();
                let order = randomized_argsort_desc(&cd, rng);
                chosen.extend(order[..keep].iter().map(|&j| front[j]));
            } else {
                chosen.extend(front.iter().copied());
            }
        }
        for i in chosen {
            survivors.push(feas[i].clone());
        }
    }
    if survivors.len() < n {
        infeas.sort_by(|a, b| a.cv.total_cmp(&b.cv));
        for mut i in infeas.into_iter().take(n - survivors.len()) {
            i.rank = usize::MAX;
            i.crowding = 0.0;
            survivors.push(i);
        }
    }
    survivors
}

/// Binary tournament between population members a and b.
fn tournament(pop: &[Individual], a: usize, b: usize, rng: &mut ChaCha8Rng) -> usize {
    let (pa, pb) = (&pop[a], &pop[b]);
    if pa.cv > 0.0 || pb.cv > 0.0 {
        return if pa.cv < pb.cv {
            a
        } else if pb.cv < pa.cv {
            b
        } else if rng.random::<f64>() < 0.5 {
            a
        } else {
            b
        };
    }
    if dominates(&pa.f, &pb.f) {
        return a;
    }
    if dominates(&pb.f, &pa.f) {
        return b;
    }
    if pa.crowding > pb.crowding {
        a
    } else if pb.crowding > pa.crowding {
        b
    } else if rng.random::<f64>() < 0.5 {
        a
    } else {
        b
    }
}

/// Parent pairs by binary tournament over random permutations.
fn select_parents(pop: &[Individual], n_pairs: usize, rng: &mut ChaCha8Rng) -> Vec<(usize, usize)> {
    let need = n_pairs * 2 * 2;
    let mut p = Vec::with_capacity(need + pop.len());
    while p.len() < need {
        p.extend(permutation(pop.len(), rng));
    }
    p.truncate(need);
    let winners: Vec<usize> = p
        .chunks(2)
        .map(|c| tournament(pop, c[0], c[1], rng))
        .collect();
    winners.chunks(2).map(|c| (c[0], c[1])).collect()
}

/// SBX spread factor of one side.
fn sbx_betaq(beta: f64, eta: f64, rand: f64) -> f64 {
    let alpha = 2.0 - beta.powf(-(eta + 1.0));
    if rand <= 1.0 / alpha {
        (rand * alpha).powf(1.0 / (eta + 1.0))
    } else {
        (1.0 / (2.0 - rand * alpha)).powf(1.0 / (eta + 1.0))
    }
}

/// Simulated binary crossover of one pair (bounded).
fn sbx(
    p1: &[f64],
    p2: &[f64],
    xl: &[f64],
    xu: &[f64],
    s: &Settings,
    rng: &mut ChaCha8Rng,
) -> (Vec<f64>, Vec<f64>) {
    let n = p1.len();
    let mut c1 = p1.to_vec();
    let mut c2 = p2.to_vec();
    if rng.random::<f64>() >= s.sbx_prob {
        return (c1, c2);
    }
    let exch = rng.random::<f64>() <= s.sbx_prob_exch;
    for i in 0..n {
        let cross = rng.random::<f64>() < s.sbx_prob_var;
        if !cross || (p1[i] - p2[i]).abs() <= 1e-14 || xl[i] == xu[i] {
            continue;
        }
        let y1 = p1[i].min(p2[i]);
        let y2 = p1[i].max(p2[i]);
        let delta = y2 - y1;
        let r = rng.random::<f64>();
        let b1 = sbx_betaq(1.0 + 2.0 * (y1 - xl[i]) / delta, s.sbx_eta, r);
        let mut v1 = 0.5 * ((y1 + y2) - b1 * delta);
        let b2 = sbx_betaq(1.0 + 2.0 * (xu[i] - y2) / delta, s.sbx_eta, r);
        let mut v2 = 0.5 * ((y1 + y2) + b2 * delta);
        if exch && rng.random::<f64>() < 0.5 {
            std::mem::swap(&mut v1, &mut v2);
        }
        c1[i] = v1.clamp(xl[i], xu[i]);
        c2[i] = v2.clamp(xl[i], xu[i]);
    }
    (c1, c2)
}

/// Polynomial mutation of one individual (bounded).
fn polynomial_mutation(x: &mut [f64], xl: &[f64], xu: &[f64], s: &Settings, rng: &mut ChaCha8Rng) {
    let n = x.len();
    if rng.random::<f64>() > s.pm_prob {
        return;
    }
    let prob_var = s.pm_prob_var.unwrap_or_else(|| (1.0 / n as f64).min(0.5));
    let eta = s.pm_eta;
    for i in 0..n {
        if rng.random::<f64>() >= prob_var || xl[i] == xu[i] {
            continue;
        }
        let range = xu[i] - xl[i];
        let d1 = (x[i] - xl[i]) / range;
        let d2 = (xu[i] - x[i]) / range;
        let pow = 1.0 / (eta + 1.0);
        let r = rng.random::<f64>();
        let dq = if r <= 0.5 {
            let val = 2.0 * r + (1.0 - 2.0 * r) * (1.0 - d1).powf(eta + 1.0);
            val.powf(pow) - 1.0
        } else {
            let val = 2.0 * (1.0 - r) + 2.0 * (r - 0.5) * (1.0 - d2).powf(eta + 1.0);
            1.0 - val.powf(pow)
        };
        x[i] = (x[i] + dq * range).clamp(xl[i], xu[i]);
    }
}

fn is_duplicate(x: &[f64], others: &[&[f64]]) -> bool {
    others.iter().any(|o| {
        o.iter()
            .zip(x)
            .map(|(a, b)| (a - b) * (a - b))
            .sum::<f64>()
            .sqrt()
            <= 1e-16
    })
}

/// Feasible non-dominated members of a population.
pub(crate) fn pareto_set(pop: &[Individual]) -> Vec<&Individual> {
    let feas: Vec<&Individual> = pop.iter().filter(|i| i.feasible()).collect();
    feas.iter()
        .filter(|a| !feas.iter().any(|b| dominates(&b.f, &a.f)))
        .copied()
        .collect()
}

fn history_row(
    pop: &[Individual],
    generation: usize,
    evaluations: usize,
    reference: &[f64],
) -> HistoryRow {
    let front: Vec<Vec<f64>> = pareto_set(pop).iter().map(|i| i.f.clone()).collect();
    HistoryRow {
        generation,
        evaluations,
        feasible: pop.iter().filter(|i| i.feasible()).count(),
        hypervolume: hypervolume(&front, reference),
    }
}

/// Pairs decision vectors with their evaluations.
fn individuals(xs: Vec<Vec<f64>>, evals: Vec<Evaluated>) -> Result<Vec<Individual>, OptError> {
    if evals.len() != xs.len() {
        return Err(OptError::EvaluationCount {
            returned: evals.len(),
            points: xs.len(),
        });
    }
    Ok(xs
        .into_iter()
        .zip(evals)
        .map(|(x, e)| Individual::new(x, e))
        .collect())
}

/// The optimiser.
pub struct Nsga2 {
    pub state: RunState,
    rng: ChaCha8Rng,
}

impl Nsga2 {
    /// Starts a run: samples and evaluates the initial population (generation 1).
    pub(crate) fn start(
        problem: &mut dyn Problem,
        settings: Settings,
        reference_point: Vec<f64>,
    ) -> Result<Nsga2, OptError> {
        let (rng, xs) = Nsga2::initial(&settings, &problem.bounds())?;
        let evals = problem.evaluate(&xs)?;
        Nsga2::from_initial(
            problem.name(),
            problem.fingerprint(),
            settings,
            reference_point,
            rng,
            xs,
            evals,
        )
    }

    /// The first half of [`Nsga2::start`]: the random stream and the initial
    /// population's decision vectors, to be evaluated (in any batch) and
    /// handed to [`Nsga2::from_initial`].
    pub(crate) fn initial(
        settings: &Settings,
        bounds: &(Vec<f64>, Vec<f64>),
    ) -> Result<(ChaCha8Rng, Vec<Vec<f64>>), OptError> {
        settings.validate()?;
        let mut rng = ChaCha8Rng::seed_from_u64(settings.seed);
        let (xl, xu) = bounds;
        let mut xs: Vec<Vec<f64>> = Vec::with_capacity(settings.pop_size);
        let mut attempts = 0;
        while xs.len() < settings.pop_size && attempts < 100 {
            attempts += 1;
            while xs.len() < settings.pop_size {
                let x: Vec<f64> = xl
                    .iter()
                    .zip(xu)
                    .map(|(l, u)| l + (u - l) * rng.random::<f64>())
                    .collect();
                let refs: Vec<&[f64]> = xs.iter().map(|v| v.as_slice()).collect();
                if !settings.eliminate_duplicates || !is_duplicate(&x, &refs) {
                    xs.push(x);
                }
            }
        }
        Ok((rng, xs))
    }

    /// The second half of [`Nsga2::start`]: survival of the evaluated
    /// initial population.
    pub(crate) fn from_initial(
        problem: String,
        fingerprint: String,
        settings: Settings,
        reference_point: Vec<f64>,
        mut rng: ChaCha8Rng,
        xs: Vec<Vec<f64>>,
        evals: Vec<Evaluated>,
    ) -> Result<Nsga2, OptError> {
        let pop = individuals(xs, evals)?;
        let evaluations = pop.len();
        let pop = survive(pop, settings.pop_size, &mut rng);
        let history = vec![history_row(&pop, 1, evaluations, &reference_point)];
        let rng_word_pos = rng.get_word_pos().to_string();
        Ok(Nsga2 {
            state: RunState {
                problem,
                fingerprint,
                settings,
                generation: 1,
                evaluations,
                population: pop,
                history,
                reference_point,
                rng_word_pos,
                checksum: String::new(),
            },
            rng,
        })
    }

    /// Continues from a checkpoint.
    pub fn resume(state: RunState) -> Result<Nsga2, OptError> {
        state.settings.validate()?;
        let pos: u128 = state
            .rng_word_pos
            .parse()
            .map_err(|_| OptError::Checkpoint {
                path: "checkpoint".into(),
                message: format!("rng_word_pos '{}' is not a number", state.rng_word_pos),
            })?;
        let mut rng = ChaCha8Rng::seed_from_u64(state.settings.seed);
        rng.set_word_pos(pos);
        Ok(Nsga2 { state, rng })
    }

    /// True once every generation has run.
    pub(crate) fn finished(&self) -> bool {
        self.state.generation >= self.state.settings.generations
    }

    /// Runs one generation: mating, one batch evaluation, survival.
    pub fn step(&mut self, problem: &mut dyn Problem) -> Result<(), OptError> {
        let off = self.offspring(&problem.bounds());
        let evals = problem.evaluate(&off)?;
        self.accept(off, evals)
    }

    /// The first part of [`Nsga2::step`]: the offspring's decision vectors,
    /// to be evaluated (in any batch) and handed to [`Nsga2::accept`].
    pub(crate) fn offspring(&mut self, bounds: &(Vec<f64>, Vec<f64>)) -> Vec<Vec<f64>> {
        let s = self.state.settings.clone();
        let (xl, xu) = bounds;
        let pop = &self.state.population;
        let n_off = s.pop_size;
        let mut off: Vec<Vec<f64>> = Vec::with_capacity(n_off);
        let mut tries = 0;
        while off.len() < n_off && tries < 100 {
            tries += 1;
            let n_pairs = (n_off - off.len()).div_ceil(2);
            let pairs = select_parents(pop, n_pairs, &mut self.rng);
            let mut batch: Vec<Vec<f64>> = Vec::with_capacity(2 * n_pairs);
            for (a, b) in pairs {
                let (mut c1, mut c2) = sbx(&pop[a].x, &pop[b].x, xl, xu, &s, &mut self.rng);
                polynomial_mutation(&mut c1, xl, xu, &s, &mut self.rng);
                polynomial_mutation(&mut c2, xl, xu, &s, &mut self.rng);
                batch.push(c1);
                batch.push(c2);
            }
            for x in batch {
                if off.len() >= n_off {
                    break;
                }
                if s.eliminate_duplicates {
                    let mut refs: Vec<&[f64]> = pop.iter().map(|i| i.x.as_slice()).collect();
                    refs.extend(off.iter().map(|v| v.as_slice()));
                    if is_duplicate(&x, &refs) {
                        continue;
                    }
                }
                off.push(x);
            }
        }
        off
    }

    /// The second part of [`Nsga2::step`]: survival over the population and
    /// the evaluated offspring, and the generation's history row.
    pub(crate) fn accept(
        &mut self,
        off: Vec<Vec<f64>>,
        evals: Vec<Evaluated>,
    ) -> Result<(), OptError> {
        let offspring = individuals(off, evals)?;
        let pop_size = self.state.settings.pop_size;
        self.state.evaluations += offspring.len();
        let mut pool = self.state.population.clone();
        pool.extend(offspring);
        self.state.population = survive(pool, pop_size, &mut self.rng);
        self.state.generation += 1;
        self.state.rng_word_pos = self.rng.get_word_pos().to_string();
        let row = history_row(
            &self.state.population,
            self.state.generation,
            self.state.evaluations,
            &self.state.reference_point,
        );
        self.state.history.push(row);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sorting_and_crowding_follow_the_definitions() {
        let pts = [
            vec![1.0, 4.0],
            vec![2.0, 2.0],
            vec![4.0, 1.0],
            vec![3.0, 3.0],
            vec![5.0, 5.0],
        ];
        let f: Vec<&[f64]> = pts.iter().map(|p| p.as_slice()).collect();
        let fronts = non_dominated_fronts(&f);
        assert_eq!(fronts, vec![vec![0, 1, 2], vec![3], vec![4]]);
        let front0: Vec<&[f64]> = fronts[0].iter().map(|&i| f[i]).collect();
        let cd = crowding_distance(&front0);
        assert!(cd[0].is_infinite() && cd[2].is_infinite());
        // Middle point: ((4−1)/3 + (4−1)/3)/2 = 1.
        assert!((cd[1] - 1.0).abs() < 1e-12);
    }
}
