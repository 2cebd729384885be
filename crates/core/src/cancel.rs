//! A cancel token for long computations (the identification, the campaign, the servo's lambda
//! limit): the caller keeps one clone and calls [`CancelToken::cancel`], the computation holds
//! another and checks [`CancelToken::is_cancelled`] between its units of work (experiments,
//! fits, Levenberg-Marquardt starts, simulations), so that it ends soon after the request
//! with an error that says it was cancelled ([`Cancelled`]).

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

/// A shared flag: cancelled once, cancelled for good. Clones share the flag.
#[derive(Debug, Clone, Default)]
pub struct CancelToken(Arc<AtomicBool>);

impl CancelToken {
    /// A token not cancelled yet.
    pub fn new() -> Self {
        Self::default()
    }

    /// Asks every holder of a clone to stop.
    pub fn cancel(&self) {
        self.0.store(true, Ordering::Relaxed);
    }

    /// Whether [`Self::cancel`] was called on any clone.
    pub fn is_cancelled(&self) -> bool {
        self.0.load(Ordering::Relaxed)
    }

    /// `Err(Cancelled)` once cancelled: `token.check()?` between units of work.
    pub fn check(&self) -> Result<(), Cancelled> {
        if self.is_cancelled() {
            Err(Cancelled)
        } else {
            Ok(())
        }
    }
}

/// A computation stopped by its [`CancelToken`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("cancelled")]
pub struct Cancelled;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_clone_sees_the_cancel() {
        let token = CancelToken::new();
        let held = token.clone();
        assert!(!held.is_cancelled());
        assert_eq!(held.check(), Ok(()));
        token.cancel();
        assert!(held.is_cancelled());
        assert_eq!(held.check(), Err(Cancelled));
    }
}
