//! herding-runtime: a domain-agnostic real-time runtime on iceoryx2.
pub mod clock;
pub mod node;
pub mod shutdown;
pub mod topic;
pub use iceoryx2::prelude::ZeroCopySend;
