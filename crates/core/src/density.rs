//! Densities of the grammar's attributes: per-label diagonal Gaussians over shape
//! descriptors (Eq. 3) and per-dimension kernel density estimates over layout
//! descriptors (Eq. 4).

const LN_SQRT_2PI: f64 = 0.918_938_533_204_672_8;

/// `log N(x; mean, std²)`.
pub fn log_normal(x: f64, mean: f64, std: f64) -> f64 {
    let z = (x - mean) / std;
    -0.5 * z * z - std.ln() - LN_SQRT_2PI
}

/// Independent Gaussians, one per descriptor dimension (Eq. 3).
#[derive(Debug, Clone, PartialEq)]
pub struct DiagGaussian {
    /// Per-dimension means.
    pub mean: Vec<f64>,
    /// Per-dimension standard deviations, already floored.
    pub std: Vec<f64>,
    /// How many observations the fit used.
    pub count: usize,
    /// `Σ_i (−ln σ_i − ln √(2π))`, the part of the log density that does not depend on x.
    log_norm: f64,
}

impl DiagGaussian {
    /// A Gaussian from its parameters.
    pub fn new(mean: Vec<f64>, std: Vec<f64>, count: usize) -> DiagGaussian {
        let log_norm = std.iter().map(|s| -s.ln() - LN_SQRT_2PI).sum();
        DiagGaussian { mean, std, count, log_norm }
    }

    /// Fits means and variances; each variance becomes `var + floor²` so that a label seen
    /// once, or a feature constant in training, still has a usable spread.
    pub fn fit(observations: &[Vec<f64>], std_floor: &[f64]) -> DiagGaussian {
        let n = observations.len().max(1) as f64;
        let dims = std_floor.len();
        let mut mean = vec![0.0; dims];
        for o in observations {
            for (m, v) in mean.iter_mut().zip(o) {
                *m += v / n;
            }
        }
        let mut var = vec![0.0; dims];
        for o in observations {
            for ((s, v), m) in var.iter_mut().zip(o).zip(&mean) {
                *s += (v - m).powi(2) / n;
            }
        }
        let std = var.iter().zip(std_floor).map(|(v, f)| (v + f * f).sqrt()).collect();
        DiagGaussian::new(mean, std, observations.len())
    }

    /// `Σ_i (−ln σ_i − ln √(2π))`: the log density at the mean.
    pub fn log_norm(&self) -> f64 {
        self.log_norm
    }

    /// `log P_g` of Eq. 3.
    pub fn log_pdf(&self, x: &[f64]) -> f64 {
        let quadratic: f64 = x
            .iter()
            .zip(&self.mean)
            .zip(&self.std)
            .map(|((&x, &m), &s)| {
                let z = (x - m) / s;
                z * z
            })
            .sum();
        self.log_norm - 0.5 * quadratic
    }
}

/// A mixture of diagonal Gaussians, for shapes too varied for one (the clutter a grammar
/// has seen annotated `unknown`: vases, boxes, pendant lights).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct DiagMixture {
    /// `(weight, component)`; the weights sum to one.
    pub components: Vec<(f64, DiagGaussian)>,
}

impl DiagMixture {
    /// Fits `k` components by k-means on the observations standardised per dimension
    /// (deterministic: farthest-point seeds from the observation nearest the mean, then
    /// Lloyd iterations), each cluster a floored [`DiagGaussian`] weighted by its share.
    /// Empty without observations.
    pub fn fit(observations: &[Vec<f64>], std_floor: &[f64], k: usize) -> DiagMixture {
        if observations.is_empty() || k == 0 {
            return DiagMixture::default();
        }
        let all = DiagGaussian::fit(observations, std_floor);
        let z: Vec<Vec<f64>> =
            observations.iter().map(|o| o.iter().zip(&all.mean).zip(&all.std).map(|((x, m), s)| (x - m) / s).collect()).collect();
        let dist = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum::<f64>();
        let origin = vec![0.0; std_floor.len()];
        let first = (0..z.len()).min_by(|&a, &b| dist(&z[a], &origin).total_cmp(&dist(&z[b], &origin))).unwrap_or(0);
        let mut centres = vec![z[first].clone()];
        while centres.len() < k.min(z.len()) {
            let nearest = |x: &[f64]| centres.iter().map(|c| dist(x, c)).fold(f64::INFINITY, f64::min);
            let far = (0..z.len()).max_by(|&a, &b| nearest(&z[a]).total_cmp(&nearest(&z[b]))).unwrap_or(0);
            centres.push(z[far].clone());
        }
        let mut assignment = vec![0; z.len()];
        for _ in 0..50 {
            let next: Vec<usize> = z
                .iter()
                .map(|x| (0..centres.len()).min_by(|&a, &b| dist(x, &centres[a]).total_cmp(&dist(x, &centres[b]))).unwrap_or(0))
                .collect();
            let converged = next == assignment;
            assignment = next;
            for (c, centre) in centres.iter_mut().enumerate() {
                let members: Vec<&Vec<f64>> = z.iter().zip(&assignment).filter(|(_, a)| **a == c).map(|(x, _)| x).collect();
                if !members.is_empty() {
                    *centre =
                        (0..centre.len()).map(|d| members.iter().map(|m| m[d]).sum::<f64>() / members.len() as f64).collect();
                }
            }
            if converged {
                break;
            }
        }
        let n = observations.len() as f64;
        let components = (0..centres.len())
            .filter_map(|c| {
                let members: Vec<Vec<f64>> =
                    observations.iter().zip(&assignment).filter(|(_, a)| **a == c).map(|(o, _)| o.clone()).collect();
                (!members.is_empty()).then(|| (members.len() as f64 / n, DiagGaussian::fit(&members, std_floor)))
            })
            .collect();
        DiagMixture { components }
    }

    /// One Gaussian, as a mixture of one.
    pub fn single(g: DiagGaussian) -> DiagMixture {
        DiagMixture { components: vec![(1.0, g)] }
    }

    /// Fits 1 to `max_k` components ([`DiagMixture::fit`]) and keeps the number of lowest
    /// BIC, `−2 ln L + p ln n` with `p = 2d` per component plus `k − 1` weights, among those
    /// whose every component holds at least `min_members` observations: a label drawn
    /// from several designs (a plant in a pot with a crown, or with every leaf a mesh) gets
    /// a component for each, and a few outliers never get a spike of their own. One
    /// component is exactly [`DiagGaussian::fit`].
    pub fn fit_selected(observations: &[Vec<f64>], std_floor: &[f64], max_k: usize, min_members: usize) -> DiagMixture {
        let one = DiagMixture::single(DiagGaussian::fit(observations, std_floor));
        let n = observations.len();
        if max_k <= 1 || n < 2 * min_members.max(1) {
            return one;
        }
        let bic = |m: &DiagMixture| {
            let log_l: f64 = observations.iter().map(|o| m.log_pdf(o)).sum();
            let k = m.components.len() as f64;
            let params = k * 2.0 * std_floor.len() as f64 + (k - 1.0);
            -2.0 * log_l + params * (n as f64).ln()
        };
        let mut best = (bic(&one), one);
        for k in 2..=max_k.min(n / min_members.max(1)) {
            let m = DiagMixture::fit(observations, std_floor, k);
            if m.components.len() == k && m.components.iter().all(|(_, g)| g.count >= min_members) {
                let b = bic(&m);
                if b < best.0 {
                    best = (b, m);
                }
            }
        }
        best.1
    }

    /// Observations the components were fitted on.
    pub fn count(&self) -> usize {
        self.components.iter().map(|(_, g)| g.count).sum()
    }

    /// The one Gaussian of the mixture's mean and variance: for hard-assigned components
    /// of floored variances, the floored Gaussian of all their observations. One
    /// component is itself.
    pub fn broad(&self) -> DiagGaussian {
        if let [(_, g)] = self.components.as_slice() {
            return g.clone();
        }
        let dims = self.components.first().map_or(0, |(_, g)| g.mean.len());
        let mut mean = vec![0.0; dims];
        let mut second = vec![0.0; dims];
        for (w, g) in &self.components {
            for d in 0..dims {
                mean[d] += w * g.mean[d];
                second[d] += w * (g.std[d] * g.std[d] + g.mean[d] * g.mean[d]);
            }
        }
        let std = mean.iter().zip(&second).map(|(m, s)| (s - m * m).max(0.0).sqrt()).collect();
        DiagGaussian::new(mean, std, self.count())
    }

    /// `log Σ_k w_k N(x; μ_k, σ_k²)`; −∞ for an empty mixture. One pass, no allocation:
    /// the refinement asks it of every object it evaluates.
    pub fn log_pdf(&self, x: &[f64]) -> f64 {
        if let [(_, g)] = self.components.as_slice() {
            return g.log_pdf(x); // ln 1 = 0: one component is its Gaussian, bit for bit
        }
        // Running log-sum-exp: `top` the largest term so far, `sum` Σ exp(term − top).
        let (mut top, mut sum) = (f64::NEG_INFINITY, 0.0);
        for (w, g) in &self.components {
            let l = w.ln() + g.log_pdf(x);
            if l > top {
                sum = sum * (top - l).exp() + 1.0;
                top = l;
            } else {
                sum += (l - top).exp();
            }
        }
        if top == f64::NEG_INFINITY {
            top
        } else {
            top + sum.ln()
        }
    }
}

/// A 1-d kernel density estimate: the mean of Gaussian kernels, one per exemplar, each
/// with its own bandwidth, floored. Its logarithm is tabulated on a grid at load time,
/// because the parser evaluates it millions of times; outside the grid (eight of the
/// largest bandwidths beyond the exemplars) the density is the floor.
#[derive(Debug, Clone)]
pub struct Kde1d {
    lo: f64,
    /// Grid points per unit of `x`.
    inv_step: f64,
    /// The last grid interval's start, in grid units: `len − 1`.
    last: f64,
    log_floor: f64,
    log_table: Vec<f32>,
    /// The largest value of `log_density` ([`Kde1d::max_log_density`]).
    max_log: f64,
}

impl Kde1d {
    /// The exact density at `x` (used to build the table, and by tests).
    pub fn exact(centres: &[f64], bandwidths: &[f64], x: f64) -> f64 {
        let n = centres.len() as f64;
        centres.iter().zip(bandwidths).map(|(&c, &h)| log_normal(x, c, h).exp()).sum::<f64>() / n
    }

    /// Tabulates the KDE with at least four grid points per smallest bandwidth, over the
    /// exemplars' range widened by eight of the largest bandwidths.
    pub fn tabulate(centres: &[f64], bandwidths: &[f64], floor: f64) -> Kde1d {
        let h_min = bandwidths.iter().copied().fold(f64::INFINITY, f64::min);
        let h_max = bandwidths.iter().copied().fold(0.0, f64::max);
        let c_min = centres.iter().copied().fold(f64::INFINITY, f64::min);
        let c_max = centres.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let (lo, hi) = (c_min - 8.0 * h_max, c_max + 8.0 * h_max);
        let points = (((hi - lo) / (h_min / 4.0)).ceil() as usize + 1).clamp(64, 1 << 16);
        let step = (hi - lo) / (points - 1) as f64;
        // Sum each kernel only over the grid points within 8 bandwidths of its centre. On an
        // even grid a Gaussian's ratio of one point to the next is itself geometric, so two
        // products per point replace an `exp` (relative drift ~1e-13 over a kernel's
        // points, far below the f32 the table keeps).
        let mut table = vec![0.0f64; points];
        let n = centres.len() as f64;
        for (&c, &h) in centres.iter().zip(bandwidths) {
            let first = (((c - 8.0 * h) - lo) / step).floor().max(0.0) as usize;
            let last = ((((c + 8.0 * h) - lo) / step).ceil() as usize).min(points - 1);
            if first > last {
                continue;
            }
            let t = lo + first as f64 * step - c;
            let (two_h2, step2) = (2.0 * h * h, step * step);
            let mut value = log_normal(lo + first as f64 * step, c, h).exp() / n;
            let mut ratio = (-(2.0 * t * step + step2) / two_h2).exp();
            let shrink = (-step2 / (h * h)).exp();
            for v in &mut table[first..=last] {
                *v += value;
                value *= ratio;
                ratio *= shrink;
            }
        }
        let log_table: Vec<f32> = table.into_iter().map(|v| v.max(floor).ln() as f32).collect();
        let max_log = log_table.iter().map(|&v| f64::from(v)).fold(floor.ln(), f64::max);
        Kde1d { lo, inv_step: 1.0 / step, last: (points - 1) as f64, log_floor: floor.ln(), log_table, max_log }
    }

    /// The largest value [`Kde1d::log_density`] takes: the largest of the table (between
    /// two grid points it interpolates) and of the floor (outside it).
    pub fn max_log_density(&self) -> f64 {
        self.max_log
    }

    /// `ln max(density(x), floor)`, linearly interpolated in the table.
    pub fn log_density(&self, x: f64) -> f64 {
        let u = (x - self.lo) * self.inv_step;
        // `!(u < last)` is also true of NaN.
        if !(u >= 0.0 && u < self.last) {
            return self.log_floor;
        }
        let i = u as usize;
        let f = u - i as f64;
        let (a, b) = (self.log_table[i], self.log_table[i + 1]);
        f64::from(a) * (1.0 - f) + f64::from(b) * f
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normal_density_at_the_mean() {
        // 1/(sqrt(2π)·0.5) at the mean
        let p = log_normal(1.0, 1.0, 0.5).exp();
        assert!((p - 1.0 / (0.5 * (2.0 * std::f64::consts::PI).sqrt())).abs() < 1e-12);
    }

    #[test]
    fn gaussian_fit_by_hand() {
        let obs = vec![vec![1.0, 10.0], vec![3.0, 10.0]];
        let g = DiagGaussian::fit(&obs, &[0.0, 0.5]);
        assert_eq!(g.mean, vec![2.0, 10.0]);
        // variance of {1, 3} is 1; the constant feature gets the floor
        assert!((g.std[0] - 1.0).abs() < 1e-12);
        assert!((g.std[1] - 0.5).abs() < 1e-12);
        let expected = log_normal(2.0, 2.0, 1.0) + log_normal(10.5, 10.0, 0.5);
        assert!((g.log_pdf(&[2.0, 10.5]) - expected).abs() < 1e-12);
    }

    #[test]
    fn mixture_of_two_clusters_by_hand() {
        // two pairs in 1-d, {0, 2} and {6, 8}: k-means splits them, each component the
        // pair's Gaussian (mean 1 or 7, std 1) with weight ½.
        let obs = vec![vec![0.0], vec![2.0], vec![6.0], vec![8.0]];
        let m = DiagMixture::fit(&obs, &[0.0], 2);
        let mut comps: Vec<(f64, f64, f64)> = m.components.iter().map(|(w, g)| (*w, g.mean[0], g.std[0])).collect();
        comps.sort_by(|a, b| a.1.total_cmp(&b.1));
        assert_eq!(comps, vec![(0.5, 1.0, 1.0), (0.5, 7.0, 1.0)]);
        // log(½ N(x; 1, 1) + ½ N(x; 7, 1))
        for x in [1.0, 2.5, 4.0] {
            let expected = (0.5 * log_normal(x, 1.0, 1.0).exp() + 0.5 * log_normal(x, 7.0, 1.0).exp()).ln();
            assert!((m.log_pdf(&[x]) - expected).abs() < 1e-12, "x = {x}");
        }
        // midway both count equally: log N(4; 1, 1), not the larger term's log(½ N)
        assert!((m.log_pdf(&[4.0]) - log_normal(4.0, 1.0, 1.0)).abs() < 1e-12);
        // one component is the plain Gaussian; an empty mixture has no density
        let one = DiagMixture::fit(&obs, &[0.0], 1);
        assert!((one.log_pdf(&[3.0]) - DiagGaussian::fit(&obs, &[0.0]).log_pdf(&[3.0])).abs() < 1e-12);
        assert_eq!(DiagMixture::default().log_pdf(&[0.0]), f64::NEG_INFINITY);
        assert!(DiagMixture::fit(&[], &[0.0], 3).components.is_empty());
    }

    #[test]
    fn bic_keeps_two_components_for_two_designs_and_one_for_one() {
        // Two designs of 8 observations each, about 0 and about 10 (±1); 1-d, floor 0.
        let design = |c: f64| (0..8).map(move |i| vec![c + if i % 2 == 0 { 1.0 } else { -1.0 }]);
        let two: Vec<Vec<f64>> = design(0.0).chain(design(10.0)).collect();
        // One Gaussian: mean 5, std √26; log L = 16 log N(·) = −8 ln(2π·26) − 8 (every
        // z² = 25/26); BIC = −2 log L + 2 ln 16. Two: each N(c, 1), weight ½, log L =
        // 16 (ln ½ + log N(c ± 1; c, 1)); BIC with 5 parameters.
        let bic1 = 16.0 * (2.0 * std::f64::consts::PI * 26.0).ln() + 16.0 + 2.0 * 16f64.ln();
        let bic2 = -2.0 * 16.0 * (0.5f64.ln() + log_normal(1.0, 0.0, 1.0)) + 5.0 * 16f64.ln();
        assert!(bic2 < bic1, "{bic2} < {bic1}");
        let m = DiagMixture::fit_selected(&two, &[0.0], 4, 8);
        let mut means: Vec<f64> = m.components.iter().map(|(_, g)| g.mean[0]).collect();
        means.sort_by(f64::total_cmp);
        assert_eq!(means, vec![0.0, 10.0], "3 or 4 components would leave one under 8 members");
        // Its broad Gaussian is the pooled one: mean 5, variance 1 + 25.
        let b = m.broad();
        assert!((b.mean[0] - 5.0).abs() < 1e-12 && (b.std[0] - 26f64.sqrt()).abs() < 1e-12 && b.count == 16);
        // Fewer than 8 a component, or one design: the plain Gaussian, bit for bit.
        // (one design: a peak at 0 with tails, [0 ×8, ±1 ×3, ±2 ×1])
        let one_design: Vec<Vec<f64>> =
            [0.0; 8].into_iter().chain([1.0, -1.0].repeat(3)).chain([2.0, -2.0]).map(|x| vec![x]).collect();
        for (obs, min) in [(&two, 9), (&one_design, 8)] {
            let m = DiagMixture::fit_selected(obs, &[0.0], 4, min);
            assert_eq!(m, DiagMixture::single(DiagGaussian::fit(obs, &[0.0])));
            assert_eq!(m.log_pdf(&[0.3]), DiagGaussian::fit(obs, &[0.0]).log_pdf(&[0.3]));
            assert_eq!(m.broad(), m.components[0].1);
        }
    }

    #[test]
    fn kde_value_at_a_point_by_hand() {
        // two exemplars at 0 and 1 with bandwidth 0.5, evaluated at 0.5:
        // each kernel gives N(0.5; c, 0.25) = exp(-0.5)/(0.5·sqrt(2π)); the mean is the same.
        let expected = (-0.5f64).exp() / (0.5 * (2.0 * std::f64::consts::PI).sqrt());
        assert!((Kde1d::exact(&[0.0, 1.0], &[0.5, 0.5], 0.5) - expected).abs() < 1e-12);
        let table = Kde1d::tabulate(&[0.0, 1.0], &[0.5, 0.5], 1e-3);
        assert!((table.log_density(0.5).exp() - expected).abs() < 1e-3 * expected);
        assert!((table.log_density(100.0) - 1e-3f64.ln()).abs() < 1e-12, "the floor far away");
    }

    #[test]
    fn every_grid_point_holds_the_exact_density() {
        // Bandwidths 200x apart: the widest kernel spans thousands of grid points, the
        // longest run of the table's recurrence.
        let centres = [0.0, 0.02, 0.5, 3.0, -1.0];
        let h = [0.075, 0.075, 0.3, 0.01, 2.0];
        let t = Kde1d::tabulate(&centres, &h, 1e-6);
        assert!(t.log_table.len() > 5000);
        for (i, &v) in t.log_table.iter().enumerate() {
            let x = t.lo + i as f64 / t.inv_step;
            let e = Kde1d::exact(&centres, &h, x).max(1e-6).ln();
            assert!((f64::from(v) - e).abs() < 1e-5 * e.abs().max(1.0), "grid point {i}: {v} against {e}");
        }
    }

    #[test]
    fn tabulated_kde_tracks_the_exact_one() {
        let centres = [0.0, 0.02, 0.5, 3.0];
        let h = [0.075, 0.075, 0.3, 0.01];
        let t = Kde1d::tabulate(&centres, &h, 1e-3);
        for i in 0..400 {
            let x = -0.5 + i as f64 * 0.01;
            let e = Kde1d::exact(&centres, &h, x).max(1e-3).ln();
            assert!((t.log_density(x) - e).abs() < 0.01 * e.abs().max(1.0), "x = {x}");
        }
    }

    #[test]
    fn no_point_exceeds_the_largest_value_and_the_peak_reaches_it() {
        // One narrow kernel at 3 over two wide ones: the peak is the narrow kernel's,
        // N(3; 3, 0.01) / 3 = 1 / (3 · 0.01 · sqrt(2π)).
        let (centres, h) = ([0.0, 0.5, 3.0], [0.3, 0.3, 0.01]);
        let t = Kde1d::tabulate(&centres, &h, 1e-3);
        let max = t.max_log_density();
        let peak = (1.0 / (3.0 * 0.01 * (2.0 * std::f64::consts::PI).sqrt())).ln();
        assert!((max - peak).abs() < 1e-3, "{max} against {peak}");
        for i in 0..20_000 {
            let x = -2.0 + i as f64 * 3.7e-4;
            // Interpolating between two equal values may round one ulp above them.
            assert!(t.log_density(x) <= max + 1e-12, "x = {x}");
        }
        assert!(t.log_density(f64::NAN) <= max && t.log_density(1e9) <= max);
        // All floor: the floor is the largest value.
        let flat = Kde1d::tabulate(&[0.0], &[1.0], 10.0);
        assert!((flat.max_log_density() - 10.0f64.ln()).abs() < 1e-6);
    }
}
