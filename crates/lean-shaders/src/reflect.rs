//! Reflection from naga: what a module binds, and how its structs are laid out. Engines use
//! this to build bind group layouts; the tests use it to check the Rust uniform mirrors.

use naga::{AddressSpace, Module, TypeInner};

/// What a binding holds.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum BindingKind {
    /// A uniform buffer of the named struct.
    Uniform(String),
    /// A sampled texture.
    Texture,
    /// A write-only storage texture.
    StorageTexture,
    Sampler,
    Other,
}

/// One resource binding of a module.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Binding {
    pub group: u32,
    pub binding: u32,
    pub name: String,
    pub kind: BindingKind,
}

/// Every resource binding of `module`, sorted by (group, binding).
pub fn bindings(module: &Module) -> Vec<Binding> {
    let mut out: Vec<Binding> = module
        .global_variables
        .iter()
        .filter_map(|(_, g)| {
            let rb = g.binding.as_ref()?;
            let ty = &module.types[g.ty];
            let kind = match (&ty.inner, g.space) {
                (_, AddressSpace::Uniform) => {
                    BindingKind::Uniform(ty.name.clone().unwrap_or_default())
                }
                (
                    TypeInner::Image {
                        class: naga::ImageClass::Storage { .. },
                        ..
                    },
                    _,
                ) => BindingKind::StorageTexture,
                (TypeInner::Image { .. }, _) => BindingKind::Texture,
                (TypeInner::Sampler { .. }, _) => BindingKind::Sampler,
                _ => BindingKind::Other,
            };
            Some(Binding {
                group: rb.group,
                binding: rb.binding,
                name: g.name.clone().unwrap_or_default(),
                kind,
            })
        })
        .collect();
    out.sort_by_key(|b| (b.group, b.binding));
    out
}

/// Size and member offsets of a named struct, as WGSL lays it out (naga's layouter).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct StructLayout {
    pub size: u32,
    pub members: Vec<(String, u32)>,
}

/// The layout of struct `name` in `module`, if it exists.
pub fn struct_layout(module: &Module, name: &str) -> Option<StructLayout> {
    let mut layouter = naga::proc::Layouter::default();
    layouter.update(module.to_ctx()).ok()?;
    let (handle, ty) = module
        .types
        .iter()
        .find(|(_, t)| t.name.as_deref() == Some(name))?;
    match &ty.inner {
        TypeInner::Struct { members, .. } => Some(StructLayout {
            size: layouter[handle].size,
            members: members
                .iter()
                .map(|m| (m.name.clone().unwrap_or_default(), m.offset))
                .collect(),
        }),
        _ => None,
    }
}
