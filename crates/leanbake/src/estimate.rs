//! The memory a bake is estimated to need, checked against `--max-memory` before anything
//! is allocated for the input.

use lean_core::input;
use lean_core::layout::Layout;
use lean_core::mip::Precision;
use lean_format::Container;

use crate::layout;
use crate::options::BakeOptions;

/// The default of [`BakeOptions::memory_budget`]: 4 GiB, over the estimate of a 16384^2
/// 8-bit RGB map baked to DDS (1.5 GiB) and to EXR (2.5 GiB).
pub const DEFAULT_MEMORY_BUDGET: u64 = 4 << 30;

/// An upper estimate of a bake's peak memory for an image of `dims` baked to `containers`:
/// the decoded image, the MIP chain's stored levels (8 moments a texel; level 1 not at all
/// where the pass hands it over: to the files, or to a scratch file until its turn), a
/// height map's normals, and 96 MiB of buffers and allocator slack (a 4096^2 DDS bake
/// peaked at 141-142 MiB against an estimate of 187). Measured peaks stay below it
/// (docs/FORMATS.md). The layout adds what its bake holds beside the chain
/// (`crate::layout::LayoutBake::peak_beyond_chain`).
pub fn estimated_peak(
    dims: input::Dimensions,
    opts: &BakeOptions,
    containers: &[Container],
) -> u64 {
    let texels = dims.width as u64 * dims.height as u64;
    let moment = match opts.precision {
        Precision::F32 => 32,
        Precision::F64 => 64,
    };
    let mut bytes = texels * dims.bytes_per_texel as u64;
    if opts.decode_srgb {
        bytes += texels * 8; // the 16-bit copy
    }
    if opts.from_height.is_some() {
        bytes += texels * 12 * 2; // the normals and their gradients
    }
    // Whether the pass hands level 1 over at this size (else the chain keeps it). The other
    // layouts take it whatever the format (they count what they keep of it themselves); the
    // pair's pass packs it where the format packs early (`crate::layout::lean`'s plan).
    let format = opts.storage_format();
    let handed =
        opts.from_height.is_none() && lean_core::pass::hands_level_one(dims.width, dims.height);
    let early = handed && format.packs_early(opts.scale);
    let level_one = match containers {
        _ if opts.layout != Layout::Lean => {
            if handed {
                0
            } else {
                moment
            }
        }
        // A DDS pair and an uncompressed KTX2 pair are written from the pass (`FromPass`);
        // an EXR or a zstd KTX2 pair's level 1 waits in a scratch file (`LevelOneStore`), and
        // a DDS or KTX2 pair whose codes need the map's scale keeps level 1's moments in one
        // (`LevelOneMomentsStore`).
        [Container::Exr, Container::Exr] if early => 0,
        [Container::Dds, Container::Dds] | [Container::Ktx2, Container::Ktx2] if handed => 0,
        _ => moment,
    };
    // Pairs of one container stream; a mixed pair is packed whole before it is written, and
    // zstd's output is held beside it. The other layouts count what they hold themselves.
    let streamed = opts.layout != Layout::Lean
        || matches!(
            containers,
            [Container::Dds, Container::Dds]
                | [Container::Exr, Container::Exr]
                | [Container::Ktx2, Container::Ktx2]
        );
    let texture = texels * 4 / 3 * format.bytes_per_texel() as u64;
    let mut packed = if streamed {
        0
    } else {
        texture * containers.len() as u64
    };
    if opts.zstd.is_some() {
        packed *= 2;
    }
    // A texture written whole to EXR goes through the exr crate, which holds its own copy of
    // the levels as it compresses them (a DDS + EXR pair at 4096^2 peaked at 742 MiB against
    // 655 without this term).
    if !streamed && containers.contains(&Container::Exr) {
        packed += texture;
    }
    let chain = bytes + texels / 4 * level_one + texels / 12 * moment + packed + (96 << 20);
    chain + layout::of(opts.layout).peak_beyond_chain(opts, dims, moment, containers)
}
