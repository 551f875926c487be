//! # herding-tools
//!
//! The `herd` command line is this crate's binary. Its library holds what other front ends
//! draw with too: [`figures`], every figure `herd` writes (the Python package renders its
//! trajectory figure with it).

pub mod figures;
