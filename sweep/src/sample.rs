//! The values of each run: a grid (every combination, the first quantity slowest) or seeded random draws, run `i` from a generator seeded by `(seed, i)` so that any run is drawn alike on any thread.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::spec::{Quantity, Relative, Sampling, Values};

/// The value of quantity `q` at grid index `k` (`0 <= k < q.values.len()`), before [`absolute`].
fn grid_value(q: &Quantity, k: usize) -> f64 {
    match &q.values {
        Values::List(v) => v[k],
        Values::Range { lo, hi, points, .. } => {
            let n = points.unwrap_or(1);
            if n == 1 {
                *lo
            } else if k == n - 1 {
                *hi
            } else {
                lo + (hi - lo) * k as f64 / (n - 1) as f64
            }
        }
    }
}

/// The drawn value of `q` (before [`absolute`]).
fn random_value(q: &Quantity, rng: &mut ChaCha8Rng) -> f64 {
    match &q.values {
        Values::List(v) => v[rng.gen_range(0..v.len())],
        Values::Range { lo, hi, .. } => rng.gen_range(*lo..*hi),
    }
}

/// The value set on the FMU: a `range` value itself, an `offset` added to the nominal value, a
/// `scale` times it.
fn absolute(q: &Quantity, v: f64, nominal: f64) -> f64 {
    match &q.values {
        Values::List(_) | Values::Range { relative: Relative::Absolute, .. } => v,
        Values::Range { relative: Relative::Offset, .. } => nominal + v,
        Values::Range { relative: Relative::Scale, .. } => nominal * v,
    }
}

/// The values of run `i` of the quantities, absolute (`nominal[j]` is quantity `j`'s nominal value).
pub fn run_values(quantities: &[Quantity], nominal: &[f64], sampling: Sampling, i: usize) -> Vec<f64> {
    match sampling {
        Sampling::Grid => {
            let mut rest = i;
            let mut out = vec![0.0; quantities.len()];
            for (j, q) in quantities.iter().enumerate().rev() {
                let n = q.values.len();
                out[j] = absolute(q, grid_value(q, rest % n), nominal[j]);
                rest /= n;
            }
            out
        }
        Sampling::Random { seed, .. } => {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            rng.set_stream(i as u64);
            quantities.iter().zip(nominal).map(|(q, &m)| absolute(q, random_value(q, &mut rng), m)).collect()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::spec::Target;

    fn q(values: Values) -> Quantity {
        Quantity { targets: vec![Target::Plant("phi".into())], values, line: 1 }
    }

    #[test]
    fn the_grid_puts_the_first_quantity_slowest_and_hits_both_ends() {
        let a = q(Values::List(vec![1.0, 2.0]));
        let b = q(Values::Range { lo: -0.3, hi: 0.7, points: Some(3), relative: Relative::Offset });
        let all: Vec<Vec<f64>> =
            (0..6).map(|i| run_values(&[a.clone(), b.clone()], &[0.0, 10.0], Sampling::Grid, i)).collect();
        assert_eq!(all[0], vec![1.0, 9.7]);
        assert_eq!(all[1], vec![1.0, 10.0 + 0.2]);
        assert_eq!(all[2], vec![1.0, 10.7]);
        assert_eq!(all[3][0], 2.0);
        assert_eq!(all[5], vec![2.0, 10.7]);
    }

    #[test]
    fn random_draws_depend_on_seed_and_run_only() {
        let a = q(Values::Range { lo: 0.9, hi: 1.1, points: None, relative: Relative::Scale });
        let s = Sampling::Random { runs: 10, seed: 7 };
        let v3 = run_values(std::slice::from_ref(&a), &[2.0], s, 3);
        assert_eq!(v3, run_values(std::slice::from_ref(&a), &[2.0], s, 3));
        assert_ne!(v3, run_values(std::slice::from_ref(&a), &[2.0], s, 4));
        assert_ne!(v3, run_values(std::slice::from_ref(&a), &[2.0], Sampling::Random { runs: 10, seed: 8 }, 3));
        for i in 0..200 {
            let v = run_values(std::slice::from_ref(&a), &[2.0], s, i)[0];
            assert!((1.8..2.2).contains(&v), "{v}");
        }
    }
}
