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
