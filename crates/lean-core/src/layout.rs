//! Which textures a bake writes: the thesis pair, or a normal map plus a roughness map for
//! engines that shade those (docs/FORMATS.md, "Layouts"). The core computes every layout
//! from the same exact moments; the containers and the baker choose by this name.

/// The textures a bake writes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Hash)]
pub enum Layout {
    /// The thesis pair, `(N, M.xy)` and `(B, M.xx, M.yy)` (SPEC section 3).
    #[default]
    Lean,
    /// A normal texture and a perceptual roughness texture per MIP level (SPEC section 8).
    Roughness,
}

crate::named!(Layout, "layout", [Layout::Lean => "lean", Layout::Roughness => "roughness"]);

impl Layout {
    pub const ALL: [Layout; 2] = [Layout::Lean, Layout::Roughness];

    /// What each output of the layout holds, in the order the outputs are given: every
    /// combination a bake can write, the usual one first (the roughness layout's second set
    /// has an occlusion-roughness-metallic texture, written where the base came from one).
    pub fn role_sets(self) -> &'static [&'static [&'static str]] {
        match self {
            Layout::Lean => &[&["lean1", "lean2"]],
            Layout::Roughness => &[&["normal", "roughness"], &["normal", "orm"]],
        }
    }

    /// The usual roles ([`Layout::role_sets`]' first).
    pub fn roles(self) -> &'static [&'static str] {
        self.role_sets()[0]
    }
}
