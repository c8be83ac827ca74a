//! The multiresolution geometry caches (paper section 5.3) and the tessellations they hold.
//!
//! * [`levels`]: the five multiresolution levels of a patch (section 5.2) as nested vertex
//!   subsets of its finest (REYES-rate, at most 16x16 quads) tessellation.
//! * [`tess`]: a cached tessellation — a grid of points, plus boxes for groups of 4x4 quads on
//!   the fine levels (section 6.1), four boxes to a SIMD block.
//! * [`lru`]: a byte-budgeted least-recently-used cache with exact byte accounting and the
//!   statistics the paper's results are made of.
//! * [`caches`]: the three caches of a thread — coarse (4 vertices), medium (at most 25) and fine
//!   (at most 289) — and the rule that builds the two intermediate levels from the next finer
//!   cached level by picking about a quarter of its vertices.
//!
//! Caches are per thread (no locks): each rendering thread owns one [`GeomCaches`].

pub mod caches;
pub mod levels;
pub mod lru;
pub mod tess;

pub use caches::{finish_report, CacheKind, GeomCaches, LevelSource, TessKey, DEFAULT_CACHE_KB};
pub use levels::{Levels, LEVELS, MAX_RATE};
pub use lru::{CacheStats, Lru, Weigh};
pub use tess::Tess;
