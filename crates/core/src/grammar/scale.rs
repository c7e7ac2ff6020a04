//! Author scale (real-scenes issue, item 4): a model its author scaled 0.7-1.5× is still
//! the model it was. The shape densities are over absolute sizes, so a label is asked at
//! a few author scales: the geometry term takes the best, less a prior on the scale
//! (`LearnOptions::author_scale_sigma`), and the `unknown` test whether any label
//! explains the shape at any of them (`null.rs`).

use std::sync::LazyLock;

use crate::density::{DiagGaussian, DiagMixture};
use crate::descriptor::SHAPE_DIMS;

use super::model::LabelKind;

/// Author scales a shape may have been given.
pub const AUTHOR_SCALES: [f64; 9] = [0.7, 0.8, 0.9, 1.0, 1.1, 1.2, 1.3, 1.4, 1.5];

/// `ln k` of each author scale.
static LN_SCALES: LazyLock<[f64; 9]> = LazyLock::new(|| AUTHOR_SCALES.map(f64::ln));

/// What a shape is scaled about.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Pivot {
    /// Its own bottom: an object stands where it stands (a lamp on a table stays on it).
    Base,
    /// The floor (z = 0): a part is scaled with its object, which stands on the floor (the
    /// tray of a desk scaled 1.2× sits 1.2× higher).
    Floor,
}

impl Pivot {
    /// The pivot of a label of this kind: parts scale about the floor, the rest about their base.
    pub fn of(kind: LabelKind) -> Pivot {
        if kind == LabelKind::Part {
            Pivot::Floor
        } else {
            Pivot::Base
        }
    }
}

/// The descriptor of the same shape scaled by `s` about `pivot`: lengths and heights above
/// the pivot times `s`, variances times `s²`; the ratios, the up fraction and the relative
/// height histogram as they are.
pub fn scaled(d: &[f64; SHAPE_DIMS], s: f64, pivot: Pivot) -> [f64; SHAPE_DIMS] {
    let mut x = *d;
    let z0 = match pivot {
        Pivot::Base => d[0],
        Pivot::Floor => 0.0,
    };
    for i in [0, 1, 8] {
        x[i] = z0 + (d[i] - z0) * s; // zmin, zmax, zmean
    }
    for i in [2, 3, 4] {
        x[i] = d[i] * s; // lz, l1, l2
    }
    for i in [9, 10, 11] {
        x[i] = d[i] * s * s; // V1, V2, Vz
    }
    x
}

/// The features an author's scale changes (zmin only about the floor); the others are
/// ratios, the up fraction and the relative height histogram.
const CHANGED: [usize; 9] = [0, 1, 2, 3, 4, 8, 9, 10, 11];
const UNCHANGED: [usize; SHAPE_DIMS - 9] = [5, 6, 7, 12, 13, 14, 15, 16, 17, 18, 19, 20];

/// `max_k [log p(x scaled by 1/k) − ½ (ln k / σ)²]` over the author scales k: the
/// density of the shape as its author's scaling of a model the density explains, at the
/// likeliest scale. k = 1 costs nothing, so this is never below `log p(x)`. The geometry
/// term asks this of every candidate and label, so each component's standardised squares
/// of the unchanged features are computed once, and summed with the others in the order
/// `DiagMixture::log_pdf` sums them: the value is its, bit for bit.
pub fn log_pdf_at_best_scale(density: &DiagMixture, x: &[f64; SHAPE_DIMS], pivot: Pivot, sigma: f64) -> f64 {
    let half_precision = 0.5 / (sigma * sigma);
    let at_scales = AUTHOR_SCALES.map(|k| if k == 1.0 { *x } else { scaled(x, 1.0 / k, pivot) });
    let one = density.components.len() == 1;
    // At each scale, the running log-sum-exp of `DiagMixture::log_pdf`: `top` the largest
    // term so far, `sum` Σ exp(term − top).
    let (mut top, mut sum) = ([f64::NEG_INFINITY; AUTHOR_SCALES.len()], [0.0; AUTHOR_SCALES.len()]);
    for (w, g) in &density.components {
        let mut squares = [0.0; SHAPE_DIMS];
        for i in UNCHANGED {
            squares[i] = standard_square(g, x, i);
        }
        for (j, y) in at_scales.iter().enumerate() {
            for i in CHANGED {
                squares[i] = standard_square(g, y, i);
            }
            let log_pdf = g.log_norm() - 0.5 * squares.iter().sum::<f64>();
            if one {
                top[j] = log_pdf; // ln 1 = 0: one component is its Gaussian
                continue;
            }
            let l = w.ln() + log_pdf;
            if l > top[j] {
                sum[j] = sum[j] * (top[j] - l).exp() + 1.0;
                top[j] = l;
            } else {
                sum[j] += (l - top[j]).exp();
            }
        }
    }
    (0..AUTHOR_SCALES.len())
        .map(|j| {
            let log_pdf = if one || top[j] == f64::NEG_INFINITY { top[j] } else { top[j] + sum[j].ln() };
            log_pdf - half_precision * LN_SCALES[j] * LN_SCALES[j]
        })
        .fold(f64::NEG_INFINITY, f64::max)
}

/// `((y_i − μ_i) / σ_i)²`.
fn standard_square(g: &DiagGaussian, y: &[f64; SHAPE_DIMS], i: usize) -> f64 {
    let z = (y[i] - g.mean[i]) / g.std[i];
    z * z
}

#[cfg(test)]
mod tests {
    use super::*;

    /// zmin 0.5, zmax 1.5, lz 1, l1 2, l2 1, three ratios, zmean 1, V1 0.25, V2 0.04,
    /// Vz 0.09, then ratios, up fraction and histogram.
    fn shape() -> [f64; SHAPE_DIMS] {
        let mut d = [0.0; SHAPE_DIMS];
        d[..12].copy_from_slice(&[0.5, 1.5, 1.0, 2.0, 1.0, 0.5, 0.5, 1.0, 1.0, 0.25, 0.04, 0.09]);
        d[12..].copy_from_slice(&[0.16, 0.36, 2.25, 0.3, 0.7, 0.1, 0.2, 0.3, 0.4]);
        d
    }

    #[test]
    fn a_shape_scaled_by_hand_about_its_base_and_about_the_floor() {
        let d = shape();
        let about_base = scaled(&d, 2.0, Pivot::Base);
        let about_floor = scaled(&d, 2.0, Pivot::Floor);
        let base_head = [0.5, 2.5, 2.0, 4.0, 2.0, 0.5, 0.5, 1.0, 1.5, 1.0, 0.16, 0.36];
        let floor_head = [1.0, 3.0, 2.0, 4.0, 2.0, 0.5, 0.5, 1.0, 2.0, 1.0, 0.16, 0.36];
        for i in 0..12 {
            assert!((about_base[i] - base_head[i]).abs() < 1e-12, "feature {i} about the base: {}", about_base[i]);
            assert!((about_floor[i] - floor_head[i]).abs() < 1e-12, "feature {i} about the floor: {}", about_floor[i]);
        }
        assert_eq!(about_base[12..], d[12..], "ratios, up fraction and histogram do not change");
        assert_eq!(scaled(&d, 1.0, Pivot::Base), d);
        assert_eq!(scaled(&d, 1.0, Pivot::Floor), d);
    }

    #[test]
    fn the_best_scale_pays_its_prior_and_scale_one_is_free() {
        let d = shape();
        let label = DiagMixture::single(DiagGaussian::fit(&[d.to_vec()], &[0.01; SHAPE_DIMS]));
        let sigma = 0.2;
        // The model itself: scale 1, no cost.
        assert_eq!(log_pdf_at_best_scale(&label, &d, Pivot::Base, sigma), label.log_pdf(&d));
        // Its author's 1.4× copy: explained at k = 1.4 exactly, less ½ (ln 1.4 / 0.2)².
        let big = scaled(&d, 1.4, Pivot::Base);
        let expected = label.log_pdf(&d) - 0.5 * (1.4f64.ln() / sigma).powi(2);
        assert!((log_pdf_at_best_scale(&label, &big, Pivot::Base, sigma) - expected).abs() < 1e-9);
        assert!(log_pdf_at_best_scale(&label, &big, Pivot::Base, sigma) > label.log_pdf(&big) + 100.0);
        // 3×, beyond any author scale: hardly better than as it is at 1.5.
        let huge = scaled(&d, 3.0, Pivot::Base);
        assert!(log_pdf_at_best_scale(&label, &huge, Pivot::Base, sigma) < label.log_pdf(&d) - 100.0);
    }

    #[test]
    fn the_best_scale_is_the_best_of_the_density_at_every_scale_bit_for_bit() {
        // The shape read at author scale k (as it is at k = 1).
        let at = |x: &[f64; SHAPE_DIMS], k: f64, pivot| if k == 1.0 { *x } else { scaled(x, 1.0 / k, pivot) };
        let prior = |k: f64| 0.5 / (0.2 * 0.2) * k.ln() * k.ln();
        let d = shape();
        let design = |stretch: f64| {
            let mean: Vec<f64> = d.iter().enumerate().map(|(i, v)| v * (1.0 + stretch * (i % 3) as f64)).collect();
            DiagGaussian::new(mean, vec![0.3; SHAPE_DIMS], 10)
        };
        let mixture = DiagMixture { components: vec![(0.3, design(0.0)), (0.7, design(0.4))] };
        for pivot in [Pivot::Base, Pivot::Floor] {
            for s in [0.6, 1.0, 1.35, 2.0] {
                let x = scaled(&d, s, pivot);
                let by_definition = AUTHOR_SCALES
                    .iter()
                    .map(|&k| mixture.log_pdf(&at(&x, k, pivot)) - prior(k))
                    .fold(f64::NEG_INFINITY, f64::max);
                assert_eq!(log_pdf_at_best_scale(&mixture, &x, pivot, 0.2), by_definition, "{pivot:?} at {s}");
                let single = DiagMixture::single(design(0.2));
                let by_definition =
                    AUTHOR_SCALES.iter().map(|&k| single.log_pdf(&at(&x, k, pivot)) - prior(k)).fold(f64::NEG_INFINITY, f64::max);
                assert_eq!(log_pdf_at_best_scale(&single, &x, pivot, 0.2), by_definition, "one component, {pivot:?} at {s}");
            }
        }
    }
}
