//! Which textures a bake writes: the thesis pair, CLEAN's one texture, or a normal map plus a
//! roughness map for engines that shade those (docs/FORMATS.md, "Layouts"). The core
//! computes every layout from the same exact moments; the containers and the baker choose
//! by this name.

/// The textures a bake writes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Hash)]
pub enum Layout {
    /// The thesis pair, `(N, M.xy)` and `(B, M.xx, M.yy)` (SPEC section 3).
    #[default]
    Lean,
    /// A normal texture and a perceptual roughness texture per MIP level (SPEC section 8).
    Roughness,
    /// Olano & Baker's isotropic variant, one texture `(B.x, B.y, m, 1)` ([`crate::clean`]).
    Clean,
}

crate::named!(Layout, "layout", [
    Layout::Lean => "lean",
    Layout::Roughness => "roughness",
    Layout::Clean => "clean",
]);

impl Layout {
    pub const ALL: [Layout; 3] = [Layout::Lean, Layout::Roughness, Layout::Clean];

    /// What each output of the layout holds, in the order the outputs are given: every
    /// combination a bake can write, the usual one first (the roughness layout's second set
    /// has an occlusion-roughness-metallic texture, written where the base came from one).
    pub fn role_sets(self) -> &'static [&'static [&'static str]] {
        match self {
            Layout::Lean => &[&["lean1", "lean2"]],
            Layout::Roughness => &[&["normal", "roughness"], &["normal", "orm"]],
            Layout::Clean => &[&["clean"]],
        }
    }

    /// The usual roles ([`Layout::role_sets`]' first).
    pub fn roles(self) -> &'static [&'static str] {
        self.role_sets()[0]
    }
}
