//! The paper's greedy sequential method (Section 3.4): aircraft in the given order each take
//! their cheapest trajectory compatible with those already chosen. Linear in the number of
//! trajectories; not optimal; used for a first answer and as an upper bound.

use super::{Meter, Solution, StopReason};
use crate::separation::Separation;

/// Returns `Ok(None)` when some aircraft has no trajectory compatible with the earlier ones.
pub fn greedy(
    sep: &Separation<'_>,
    order: &[usize],
    meter: &mut Meter<'_>,
) -> Result<Option<Solution>, StopReason> {
    let n = sep.aircraft();
    let mut choice = vec![usize::MAX; n];
    let mut placed: Vec<usize> = Vec::with_capacity(n);
    for &i in order {
        let mut found = None;
        for a in 0..sep.set(i).len() {
            meter.step()?;
            if placed.iter().all(|&j| sep.compatible(i, a, j, choice[j])) {
                found = Some(a);
                break;
            }
        }
        let Some(a) = found else {
            return Ok(None);
        };
        choice[i] = a;
        placed.push(i);
    }
    Ok(Some(Solution::from_choice(sep, choice)))
}

/// The aircraft orders the greedy is tried in: as given, reversed, fewest trajectories first,
/// and from both ends inwards. The greedy is order-sensitive (on a 20-aircraft Roundabout the
/// given order can find nothing where another finds a solution), and each try is cheap.
pub fn orders(sep: &Separation<'_>) -> Vec<Vec<usize>> {
    let n = sep.aircraft();
    let natural: Vec<usize> = (0..n).collect();
    let reversed: Vec<usize> = (0..n).rev().collect();
    let mut by_size = natural.clone();
    by_size.sort_by_key(|&i| (sep.set(i).len(), i));
    let inwards: Vec<usize> = (0..n)
        .map(|k| if k % 2 == 0 { k / 2 } else { n - 1 - k / 2 })
        .collect();
    let mut out: Vec<Vec<usize>> = Vec::with_capacity(4);
    for o in [natural, reversed, by_size, inwards] {
        if !out.contains(&o) {
            out.push(o);
        }
    }
    out
}

/// The cheapest greedy solution over [`orders`].
pub fn greedy_best(
    sep: &Separation<'_>,
    meter: &mut Meter<'_>,
) -> Result<Option<Solution>, StopReason> {
    let mut best: Option<Solution> = None;
    for order in orders(sep) {
        if let Some(s) = greedy(sep, &order, meter)? {
            if best.as_ref().is_none_or(|b| s.cost_g < b.cost_g) {
                best = Some(s);
            }
        }
    }
    Ok(best)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{Conflict, Limits};
    use crate::scenario::{self, Noise};
    use crate::search::tests::sets_for;
    use crate::search::Budget;
    use crate::trajectory::Discretisation;

    #[test]
    fn orders_are_permutations_and_the_best_is_feasible() {
        for n in [1, 2, 5, 8] {
            let c = Conflict::new(
                &scenario::roundabout(n, 3, Noise::PAPER),
                &Limits::default(),
            )
            .expect("valid");
            let sets = sets_for(&c, Discretisation::new(2, 1, 1));
            let sep = Separation::new(&c, sets.iter().collect(), 5.0);
            for o in orders(&sep) {
                let mut sorted = o.clone();
                sorted.sort_unstable();
                assert_eq!(sorted, (0..n).collect::<Vec<_>>());
            }
            let b = Budget::unlimited();
            let best = greedy_best(&sep, &mut b.meter()).expect("no budget");
            if let Some(s) = best {
                assert!(s.is_feasible(&sep));
                let natural =
                    greedy(&sep, &(0..n).collect::<Vec<_>>(), &mut b.meter()).expect("no budget");
                assert!(natural.is_none_or(|g| g.cost_g >= s.cost_g));
            }
        }
    }
}
