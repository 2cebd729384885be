//! A budget of work shared by the parts of one computation (threads included): each part
//! charges what it is about to do before doing it, and the first charge past the cap is
//! refused, so that a computation's total is bounded whatever its input and however its parts
//! are scheduled (the refusal happens iff the parts' total passes the cap, as long as every
//! part charges before it works).

use std::sync::atomic::{AtomicUsize, Ordering};

/// A cap on units of work (points evaluated, say) and what has been charged against it.
#[derive(Debug)]
pub struct WorkBudget {
    max: usize,
    used: AtomicUsize,
}

/// A charge refused: `used` (this charge included) would pass `max`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct OverBudget {
    pub used: usize,
    pub max: usize,
}

impl WorkBudget {
    pub fn new(max: usize) -> Self {
        Self {
            max,
            used: AtomicUsize::new(0),
        }
    }

    /// Charges `units`; refused (and still counted, so that later charges are refused too)
    /// where the total passes the cap.
    pub fn charge(&self, units: usize) -> Result<(), OverBudget> {
        let used = self
            .used
            .fetch_add(units, Ordering::Relaxed)
            .saturating_add(units);
        if used > self.max {
            Err(OverBudget {
                used,
                max: self.max,
            })
        } else {
            Ok(())
        }
    }

    /// The units charged so far.
    pub fn used(&self) -> usize {
        self.used.load(Ordering::Relaxed)
    }

    pub fn max(&self) -> usize {
        self.max
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_first_charge_past_the_cap_is_refused_and_every_later_one() {
        let b = WorkBudget::new(10);
        assert!(b.charge(4).is_ok());
        assert!(b.charge(6).is_ok());
        assert_eq!(b.charge(1), Err(OverBudget { used: 11, max: 10 }));
        assert!(b.charge(0).is_err());
        assert_eq!(b.used(), 11);
    }
}
