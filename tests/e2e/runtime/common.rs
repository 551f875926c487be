//! Helpers shared by the runtime's integration tests.
#![allow(dead_code)]

use std::path::PathBuf;
use std::time::Duration;

use herding_runtime::ZeroCopySend;
use herding_runtime::node::RunPrefix;
use herding_runtime::supervisor::RunFootprint;

/// The runtime's test node binary (`runtime/src/bin/testnode.rs`).
pub fn testnode() -> PathBuf {
    crate::support::programs().join("herd-runtime-testnode")
}

/// Must match `Probe` in src/bin/testnode.rs (same type name, size, alignment).
#[repr(C)]
#[derive(Debug, Clone, Copy, ZeroCopySend)]
#[type_name("herd::test::Probe")]
pub struct Probe {
    pub value: u64,
    pub bulk: [f64; 32],
}

impl Probe {
    pub fn new(value: u64) -> Self {
        Self { value, bulk: [value as f64; 32] }
    }
}

/// Polls `condition` every 10 ms up to `timeout`.
pub fn eventually(timeout: Duration, mut condition: impl FnMut() -> bool) -> bool {
    let end = std::time::Instant::now() + timeout;
    while std::time::Instant::now() < end {
        if condition() {
            return true;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    condition()
}

/// Asserts that none of the files a run had (footprint taken while it ran) remain.
pub fn assert_no_files_left(footprint: &RunFootprint, prefix: &RunPrefix) {
    assert!(!footprint.is_empty(), "footprint of {prefix} was taken too late: it is empty");
    let left: Vec<PathBuf> = footprint.files();
    assert!(left.is_empty(), "files of {prefix} left behind: {left:#?}");
    let now = RunFootprint::collect(prefix);
    assert!(now.files().is_empty(), "run {prefix} still has nodes or services: {:#?}", now.files());
}
