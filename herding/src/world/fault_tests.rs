//! The World under faults: a lost broadcast, a crashed defender, late links.

use super::*;
use crate::scripted::ScriptedStrategy;

/// Links that lose and delay what the closures say.
struct Radios {
    lose_broadcast: fn(u32, usize) -> bool,
    lose_estimate: fn(u32, usize, usize) -> bool,
    delay: u32,
}

impl Radios {
    const PERFECT: Radios = Radios { lose_broadcast: |_, _| false, lose_estimate: |_, _, _| false, delay: 0 };

    fn perfect() -> Radios {
        Radios::PERFECT
    }
}

impl LinkDelivery for Radios {
    fn delivered(&mut self, step: u32, from: usize, to: usize) -> bool {
        !(self.lose_estimate)(step, from, to)
    }
    fn broadcast_delivered(&mut self, step: u32, to: usize) -> bool {
        !(self.lose_broadcast)(step, to)
    }
    fn delay_steps(&self, _from: usize, _to: usize) -> u32 {
        self.delay
    }
}

/// The train scenario's mission of seed 5, defenders starting in disagreement so that
/// what they hear matters.
fn world() -> World {
    let scenario = Scenario::builtin("train").unwrap();
    let start = scenario.sample_start(&mut mission_rng(5, START_STREAM), None, None);
    World::new(&scenario, start, 5, WorldOptions { perturb_estimates: Some(0.1), ..WorldOptions::default() })
}

/// The records of `steps` steps (fewer if the mission ends).
fn records(world: &mut World, links: &mut dyn LinkDelivery, steps: u32) -> Vec<StepRecord> {
    let mut strategy = ScriptedStrategy::default();
    strategy.reset(&world.context);
    let mut out = Vec::new();
    while world.outcome.is_none() && world.step < steps {
        out.push(world.step(&mut strategy, links).clone());
    }
    out
}

#[test]
fn the_faulty_path_without_a_fault_that_fires_is_the_team_path_bit_for_bit() {
    let reference = records(&mut world(), &mut PerfectLinks, 200);
    let mut armed = world();
    armed.crashes = DefenderCrashes::new(8, [(3, 1_000_000)]);
    assert_eq!(records(&mut armed, &mut Radios::perfect(), 200), reference);
    assert!(reference.len() > 100);
}

#[test]
fn a_defender_that_misses_the_broadcast_decides_on_its_prediction() {
    let reference = records(&mut world(), &mut PerfectLinks, 60);
    let mut lossy = world();
    let mut radios = Radios { lose_broadcast: |k, i| i == 0 && (10..20).contains(&k), ..Radios::PERFECT };
    let faulty = records(&mut lossy, &mut radios, 15);
    assert_eq!(faulty[..10], reference[..10], "nothing was lost before step 10");
    assert_eq!(lossy.received_observations[0].as_ref().unwrap().step, 9, "defender 0 last heard step 9");
    assert_eq!(lossy.received_observations[1].as_ref().unwrap().step, 14);
    assert_ne!(faulty[10..], reference[10..15], "its predictions changed what it did");
    // The prediction moves every robot on at its velocity.
    let last = lossy.received_observations[0].as_ref().unwrap();
    let predicted = last.predicted(12, 0.1);
    let d = &last.defenders[2];
    assert!((predicted.defenders[2].position - (d.position + d.velocity * 0.3)).norm() < 1e-12);
    assert_eq!((predicted.step, predicted.phase), (12, last.phase));
}

#[test]
fn a_crashed_defender_sends_nothing_has_its_slot_held_and_rejoins_the_next_step() {
    let reference = records(&mut world(), &mut PerfectLinks, 40);
    let mut crashing = world();
    crashing.crashes = DefenderCrashes::new(8, [(2, 10)]);
    let faulty = records(&mut crashing, &mut Radios::perfect(), 40);
    assert_eq!(faulty[..10], reference[..10]);
    // Step 10: defender 2 decided nothing; the controller held its step-9 slot and rate,
    // and its θ stayed.
    assert_eq!(faulty[10].slots[2], faulty[9].slots[2]);
    assert_eq!(faulty[10].rates[2], faulty[9].rates[2]);
    assert_eq!(faulty[10].estimates[2], faulty[9].estimates[2]);
    assert_ne!(faulty[10].slots[2], reference[10].slots[2]);
    assert_eq!(crashing.crashes.restarts()[2], 1);
    assert_eq!(crashing.crashes.joined_at(2), 11);
    assert_ne!(faulty[11..], reference[11..]);
}

#[test]
fn on_late_links_a_step_hears_the_estimates_sent_that_many_steps_before() {
    // One step late: at step 0 nothing has arrived yet, as if every estimate were lost.
    let mut late = world();
    let first_late = records(&mut late, &mut Radios { delay: 1, ..Radios::PERFECT }, 1);
    let mut deaf = world();
    let first_deaf = records(&mut deaf, &mut Radios { lose_estimate: |k, _, _| k == 0, ..Radios::PERFECT }, 1);
    assert_eq!(first_late, first_deaf);
    assert_eq!(
        late.sent_estimates.as_ref().map(EstimateHistory::len),
        Some(1),
        "one step of estimates kept for a one-step delay"
    );
    let on_time = records(&mut world(), &mut PerfectLinks, 30);
    let delayed = records(&mut world(), &mut Radios { delay: 2, ..Radios::PERFECT }, 30);
    assert_ne!(delayed, on_time);
}
