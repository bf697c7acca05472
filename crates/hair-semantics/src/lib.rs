//! Semantic partition of the hair surface (paper §"Semantic Partition", barriers of
//! §"Data Structure"): parting lines, constrained (ponytail, bun) and gathering regions, scalp,
//! loose hair, and the barrier surfaces hair must not cross.
//!
//! Pipeline of [`partition`]:
//! 1. [`overlay`]: red/blue overlays → cleaned label masks per view (implausible views dropped);
//! 2. [`project`]: masks → outer-surface parting points and per-vertex constrained votes;
//! 3. [`parting`]: points → ordered polylines, projected to the scalp, merged;
//! 4. [`barrier`]: quad strips between outer and scalp curves, [`BarrierSet::crosses`];
//! 5. [`regions`]: constrained groups, gathering flood, interfaces, hole filling;
//! 6. [`fallback`]: without overlays, hint partings and a geometric ponytail/bun detector.
//!
//! Part of the hairgen workspace; see `docs/ARCHITECTURE.md`.
#![warn(missing_docs)]

pub mod barrier;
pub mod error;
pub mod fallback;
pub mod options;
pub mod overlay;
pub mod parting;
pub mod project;
pub mod region;
pub mod regions;
pub mod stage;

pub use barrier::BarrierSet;
pub use error::{Diagnostic, DiagnosticCode, SemanticsError};
pub use fallback::{Detection, PartingHint};
pub use options::SemanticsOptions;
pub use parting::{Parting, PartingSource};
pub use project::ViewInput;
pub use region::Region;
pub use stage::{ConstrainedFallback, SemanticsInput, SurfacePartition, partition};
