//! The experience replay buffer (SPEC.md §8): a fixed-capacity ring (250k for
//! herding) of transitions (s, a, r, s', terminal), sampled uniformly.
//!
//! Fixes against the prototype (SPEC.md §13): the stored action is the *executed*
//! one (noisy and clipped), the terminal reward is stored like any other, and
//! `terminal` is set only by events that end the bootstrap (breach, surround), never
//! by a time-out.

use rand::Rng;

/// Capacity of the herding replay buffer (SPEC.md §8).
pub const HERDING_REPLAY_CAPACITY: usize = 250_000;

/// One transition, borrowed (states and actions are normalised `f32`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Transition<'a> {
    /// s
    pub state: &'a [f32],
    /// a, the executed (noisy, clipped) action in [-1, 1]^A.
    pub action: &'a [f32],
    /// r (after any reward scale).
    pub reward: f32,
    /// s'
    pub next_state: &'a [f32],
    /// Whether s' ends the bootstrap (breach or surround); a time-out is not terminal.
    pub terminal: bool,
}

/// A sampled mini-batch, row-major: `states[i * state_dim + k]`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Batch {
    /// Number of transitions.
    pub size: usize,
    /// `[size, state_dim]`
    pub states: Vec<f32>,
    /// `[size, action_dim]`
    pub actions: Vec<f32>,
    /// `[size]`
    pub rewards: Vec<f32>,
    /// `[size, state_dim]`
    pub next_states: Vec<f32>,
    /// `[size]`, 1.0 where the transition is terminal, else 0.0.
    pub terminals: Vec<f32>,
}

/// A ring buffer of transitions with flat storage; once full, each push overwrites the oldest.
#[derive(Clone, Debug)]
pub struct ReplayBuffer {
    capacity: usize,
    state_dim: usize,
    action_dim: usize,
    len: usize,
    next: usize,
    states: Vec<f32>,
    actions: Vec<f32>,
    rewards: Vec<f32>,
    next_states: Vec<f32>,
    terminals: Vec<f32>,
}

impl ReplayBuffer {
    /// An empty buffer for `capacity` transitions (at least 1); storage grows up to it.
    pub fn new(capacity: usize, state_dim: usize, action_dim: usize) -> Self {
        Self {
            capacity: capacity.max(1),
            state_dim,
            action_dim,
            len: 0,
            next: 0,
            states: Vec::new(),
            actions: Vec::new(),
            rewards: Vec::new(),
            next_states: Vec::new(),
            terminals: Vec::new(),
        }
    }

    /// The most transitions held.
    pub fn capacity(&self) -> usize {
        self.capacity
    }

    /// The number of transitions held.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether nothing is held.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Stores a transition, overwriting the oldest once full.
    ///
    /// # Panics
    /// If a state or the action has the wrong dimension.
    pub fn push(&mut self, t: Transition<'_>) {
        assert_eq!(t.state.len(), self.state_dim, "state of the wrong dimension");
        assert_eq!(t.next_state.len(), self.state_dim, "next state of the wrong dimension");
        assert_eq!(t.action.len(), self.action_dim, "action of the wrong dimension");
        let terminal = if t.terminal { 1.0 } else { 0.0 };
        if self.len < self.capacity {
            self.states.extend_from_slice(t.state);
            self.actions.extend_from_slice(t.action);
            self.rewards.push(t.reward);
            self.next_states.extend_from_slice(t.next_state);
            self.terminals.push(terminal);
            self.len += 1;
        } else {
            let i = self.next;
            let (s, a) = (self.state_dim, self.action_dim);
            self.states[i * s..(i + 1) * s].copy_from_slice(t.state);
            self.actions[i * a..(i + 1) * a].copy_from_slice(t.action);
            self.rewards[i] = t.reward;
            self.next_states[i * s..(i + 1) * s].copy_from_slice(t.next_state);
            self.terminals[i] = terminal;
        }
        self.next = (self.next + 1) % self.capacity;
    }

    /// The transition in slot `index` (0..len; slot order, not age order).
    pub fn get(&self, index: usize) -> Option<Transition<'_>> {
        if index >= self.len {
            return None;
        }
        let (s, a) = (self.state_dim, self.action_dim);
        Some(Transition {
            state: &self.states[index * s..(index + 1) * s],
            action: &self.actions[index * a..(index + 1) * a],
            reward: self.rewards[index],
            next_state: &self.next_states[index * s..(index + 1) * s],
            terminal: self.terminals[index] != 0.0,
        })
    }

    /// `size` transitions drawn uniformly with replacement; empty if the buffer is empty.
    pub fn sample<R: Rng + ?Sized>(&self, size: usize, rng: &mut R) -> Batch {
        let mut batch = Batch::default();
        if self.len == 0 {
            return batch;
        }
        let (s, a) = (self.state_dim, self.action_dim);
        batch.size = size;
        batch.states.reserve(size * s);
        batch.actions.reserve(size * a);
        batch.next_states.reserve(size * s);
        for _ in 0..size {
            let i = rng.random_range(0..self.len);
            batch.states.extend_from_slice(&self.states[i * s..(i + 1) * s]);
            batch.actions.extend_from_slice(&self.actions[i * a..(i + 1) * a]);
            batch.rewards.push(self.rewards[i]);
            batch.next_states.extend_from_slice(&self.next_states[i * s..(i + 1) * s]);
            batch.terminals.push(self.terminals[i]);
        }
        batch
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn push_numbered(buffer: &mut ReplayBuffer, k: usize) {
        let x = k as f32;
        buffer.push(Transition {
            state: &[x],
            action: &[-x],
            reward: 10.0 * x,
            next_state: &[x + 0.5],
            terminal: k % 2 != 1,
        });
    }

    #[test]
    fn wraps_around_overwriting_the_oldest() {
        let mut buffer = ReplayBuffer::new(3, 1, 1);
        for k in 0..5 {
            push_numbered(&mut buffer, k);
        }
        assert_eq!(buffer.len(), 3);
        // Slots 0 and 1 now hold transitions 3 and 4; slot 2 still holds 2.
        let rewards: Vec<f32> = (0..3).map(|i| buffer.get(i).unwrap().reward).collect();
        assert_eq!(rewards, vec![30.0, 40.0, 20.0]);
        let t = buffer.get(1).unwrap();
        assert_eq!((t.state[0], t.action[0], t.next_state[0], t.terminal), (4.0, -4.0, 4.5, true));
        assert!(!buffer.get(0).unwrap().terminal);
        assert!(buffer.get(3).is_none());
    }

    #[test]
    fn samples_only_stored_rows_consistently_and_uniformly() {
        let mut buffer = ReplayBuffer::new(4, 1, 1);
        for k in 0..6 {
            push_numbered(&mut buffer, k);
        }
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let batch = buffer.sample(4000, &mut rng);
        assert_eq!(batch.size, 4000);
        let mut counts = [0usize; 6];
        for i in 0..batch.size {
            let k = batch.states[i] as usize;
            counts[k] += 1;
            assert_eq!(batch.actions[i], -(k as f32));
            assert_eq!(batch.rewards[i], 10.0 * k as f32);
            assert_eq!(batch.next_states[i], k as f32 + 0.5);
            assert_eq!(batch.terminals[i], if k % 2 != 1 { 1.0 } else { 0.0 });
        }
        assert_eq!(&counts[..2], &[0, 0], "overwritten transitions are never sampled");
        for c in &counts[2..] {
            assert!((850..1150).contains(c), "roughly uniform: {counts:?}");
        }
    }

    #[test]
    fn same_seed_samples_same_batch() {
        let mut buffer = ReplayBuffer::new(100, 1, 1);
        for k in 0..100 {
            push_numbered(&mut buffer, k);
        }
        let a = buffer.sample(16, &mut ChaCha8Rng::seed_from_u64(1));
        let b = buffer.sample(16, &mut ChaCha8Rng::seed_from_u64(1));
        assert_eq!(a, b);
        assert!(ReplayBuffer::new(5, 1, 1).sample(3, &mut ChaCha8Rng::seed_from_u64(1)).states.is_empty());
    }
}
