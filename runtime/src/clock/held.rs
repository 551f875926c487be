//! The late-input policy: hold the last good value, count a miss.
//!
//! When a stage's input of step k has not arrived by the step's deadline,
//! the consumer goes on with the newest value it has (from an earlier
//! step) and counts one miss; the late message, if it comes, is discarded
//! when step k+1 is asked for.
//!
//! ```text
//! deadline:  | k    | k+1                | k+2   |
//! producer:  | x_k  |      (late) x_k+1  | x_k+2 |
//! consumer:  | x_k  | x_k held, misses+1 | x_k+2 |
//! ```

/// The last good value of one input, and how often it had to be held.
#[derive(Debug, Clone, PartialEq)]
pub struct HoldLast<T> {
    value: Option<T>,
    value_step: Option<u64>,
    misses: u64,
}

impl<T> Default for HoldLast<T> {
    fn default() -> Self {
        Self { value: None, value_step: None, misses: 0 }
    }
}

impl<T> HoldLast<T> {
    /// Nothing received yet.
    pub fn new() -> Self {
        Self::default()
    }

    /// Feeds the outcome of waiting for the input of `step`: `Some` when it
    /// arrived in time (it becomes the held value), `None` when it missed
    /// its deadline (one miss). Returns the value to use for this step, if
    /// any value was ever received.
    pub fn update(&mut self, step: u64, arrived: Option<T>) -> Option<&T> {
        match arrived {
            Some(v) => {
                self.value = Some(v);
                self.value_step = Some(step);
            }
            None => self.misses += 1,
        }
        self.value.as_ref()
    }

    /// The held value.
    pub fn value(&self) -> Option<&T> {
        self.value.as_ref()
    }

    /// The step the held value belongs to.
    pub fn value_step(&self) -> Option<u64> {
        self.value_step
    }

    /// How many steps used a held (old) value or none.
    pub fn misses(&self) -> u64 {
        self.misses
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn late_input_holds_last_value_and_counts_a_miss() {
        let mut held = HoldLast::new();
        assert_eq!(held.update(0, None), None);
        assert_eq!(held.update(1, Some(10)), Some(&10));
        assert_eq!(held.update(2, None), Some(&10));
        assert_eq!(held.update(3, Some(30)), Some(&30));
        assert_eq!(held.misses(), 2);
        assert_eq!(held.value_step(), Some(3));
    }
}
