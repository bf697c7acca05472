//! Semantic region labels of the hair surface (paper §"Surface Partition").

/// The semantic class of a hair-surface vertex or surface sample.
///
/// A hairstyle may contain several gathering and constrained regions; `group` ties a gathering
/// region to the constrained region (ponytail, bun) it converges into, so that Stage II of the
/// diffusion can orient gathering hair *toward* their shared interface and constrained hair *away*
/// from it.
#[derive(
    Clone, Copy, Debug, Default, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize,
)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Region {
    /// Hair that flows freely (oriented along gravity in Stage II).
    #[default]
    Loose,
    /// The part of Ω's boundary lying on the scalp (roots; Stage III anchors it to the outward
    /// scalp normal; excluded from Stage II).
    Scalp,
    /// Hair converging toward the tie of constrained region `group`.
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
