//! The region of a sample node, as Stages II and III use it.

/// What a node is, for the diffusion: the semantic class of the hair-surface vertex it was
/// sampled from (the facade maps hair-semantics' partition onto it; volume nodes are `Loose`).
///
/// `group` ties a gathering region to the constrained structure (ponytail, bun) it converges
/// into: Stage II orients gathering hair toward their shared interface and constrained hair
/// away from it.
#[derive(
    Clone, Copy, Debug, Default, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize,
)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Region {
    /// Hair that flows freely (oriented along gravity in Stage II).
    #[default]
    Loose,
    /// On the scalp (roots; Stage III anchors it to the outward scalp normal; excluded from
    /// Stage II).
    Scalp,
    /// Hair converging toward the tie of constrained structure `group`.
    Gathering {
        /// Index of the constrained structure this region feeds.
        group: u32,
    },
    /// Hair held in a compact form (ponytail, bun) beyond the tie.
    Constrained {
        /// Index of the constrained structure.
        group: u32,
    },
}

impl Region {
    /// The group of a gathering or constrained region, `None` for loose and scalp.
    pub fn group(&self) -> Option<u32> {
        match *self {
            Region::Gathering { group } | Region::Constrained { group } => Some(group),
            Region::Loose | Region::Scalp => None,
        }
    }
}
